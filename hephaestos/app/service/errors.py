"""Errors as values: every failure a user can cause answers 4xx with an :class:`ErrorResponse`.

The handlers turn the library's exceptions into answers with locations:
rule base and override errors (:class:`RuleBaseError`, its diagnostics with
file:line:col and rule id), request validation (the field's dotted path),
refused images (the measured numbers), engine errors (the rule and file
position in the message). Anything else is a bug of ours: 500, logged, and
still an ``ErrorResponse``.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import ValidationError
from starlette.exceptions import HTTPException

from hephaestos.engine.language import Diagnostic as LanguageDiagnostic
from hephaestos.engine.language import RuleBaseError
from hephaestos.engine.language.parameters import OVERRIDE_FILE
from hephaestos.engine.runtime import EngineError
from hephaestos.app.service.schemas import Diagnostic, ErrorResponse, ImageRefusal

__all__ = ["ServiceError", "diagnostic_model", "rule_base_error", "engine_errors", "set_places", "install_handlers",
           "invalid_body"]

_log = logging.getLogger("hephaestos.service")


def diagnostic_model(d: LanguageDiagnostic, *, field: str | None = None) -> Diagnostic:
    """The rule language's diagnostic as the service's model."""
    return Diagnostic(code=d.code, message=d.message, file=d.file, line=d.line, col=d.col, rule_id=d.rule_id,
                      field=field, source_line=d.source_line)


class ServiceError(Exception):
    """An answer other than 200: the HTTP status and the :class:`ErrorResponse` body."""

    def __init__(self, status: int, body: ErrorResponse, headers: dict[str, str] | None = None):
        super().__init__(body.message)
        self.status = status
        self.body = body
        self.headers = dict(headers or {})

    def __reduce__(self):  # raised in an engine process, answered by the HTTP process
        return ServiceError, (self.status, self.body, self.headers)

    @classmethod
    def at_field(cls, status: int, code: str, message: str, field: str | None) -> "ServiceError":
        """One service error (``SERVICE_CODES``) located at a request field."""
        diagnostic = Diagnostic(code=code, message=message, file="request", field=field)
        return cls(status, ErrorResponse(error=code, message=message, diagnostics=[diagnostic]))

    @classmethod
    def of_diagnostics(cls, status: int, message: str, diagnostics: Sequence[Diagnostic]) -> "ServiceError":
        """An error made of diagnostics; its ``error`` is the first one's code."""
        code = diagnostics[0].code if diagnostics else "S100"
        return cls(status, ErrorResponse(error=code, message=message, diagnostics=list(diagnostics)))

    @classmethod
    def refused(cls, exc) -> "ServiceError":
        """422 for an :class:`~hephaestos.vision.preprocess.ImageRefused`, with what was measured."""
        refusal = ImageRefusal(reason=exc.reason, mean=exc.mean, grey_range=exc.grey_range)
        diagnostic = Diagnostic(code="S201", message=str(exc), file="request", field="body")
        return cls(422, ErrorResponse(error="S201", message=str(exc), diagnostics=[diagnostic], refusal=refusal))


def rule_base_error(exc: RuleBaseError, fields: Mapping[tuple[str, int], str] | None = None) -> ServiceError:
    """422 with every diagnostic of ``exc``.

    ``fields`` maps an override's place in the diagnostics, (``"parameters"`` or ``"--set"``, its
    1-based position), to the request field it came from, so that an override error names what
    the client sent.
    """
    fields = fields or {}
    out = [_override_model(d, fields.get((d.file, d.line))) for d in exc.diagnostics]
    first = out[0] if out else None
    message = "error in the rule base or its overrides" if first is None else (
        f"{first.field}: {first.code} {first.message}" if first.file == "request" else str(exc.diagnostics[0]))
    if len(out) > 1:
        message += f" (and {len(out) - 1} more)"
    return ServiceError.of_diagnostics(422, message, out)


def _override_model(d: LanguageDiagnostic, field: str | None) -> Diagnostic:
    """A diagnostic of a query override (the language's ``--set``, the command line's word) as one of the request."""
    model = diagnostic_model(d, field=field)
    if field is not None and d.file == OVERRIDE_FILE:
        model.file = "request"
    return model


def set_places(count: int) -> dict[tuple[str, int], str]:
    """Where the diagnostics put each of ``count`` query items ``set=NAME=VALUE`` -> its request field."""
    return {("--set", i): f"query.set.{i - 1}" for i in range(1, count + 1)}


@contextmanager
def engine_errors(places: Mapping[tuple[str, int], str], field: str) -> Iterator[None]:
    """Rule base errors inside as 422 naming the request field of each override (``places``, as
    :func:`rule_base_error`), an engine error as 422 S300 at ``field``."""
    try:
        yield
    except RuleBaseError as exc:
        raise rule_base_error(exc, places) from None
    except EngineError as exc:
        raise ServiceError.at_field(422, "S300", str(exc), field) from None


def _field(loc: Iterable[object]) -> str:
    return ".".join(str(part) for part in loc)


def invalid_body(exc: ValidationError) -> ServiceError:
    """422 S100 for a JSON body that failed validation where its work runs, as FastAPI's own are answered."""
    return ServiceError(422, _validation_response([{**e, "loc": ("body", *e["loc"])}
                                                   for e in exc.errors(include_url=False)]))


def _validation_response(errors: Sequence[Mapping]) -> ErrorResponse:
    diagnostics = [
        Diagnostic(code="S100", message=f"{err.get('msg', 'invalid')} ({err.get('type', 'error')})", file="request",
                   field=_field(err.get("loc", ())))
        for err in errors
    ]
    first = diagnostics[0] if diagnostics else None
    message = f"{first.field}: {first.message}" if first else "invalid request"
    if len(diagnostics) > 1:
        message += f" (and {len(diagnostics) - 1} more)"
    return ErrorResponse(error="S100", message=message, diagnostics=diagnostics)


def _answer(status: int, body: ErrorResponse) -> JSONResponse:
    return JSONResponse(status_code=status, content=body.model_dump(mode="json"))


def install_handlers(app: FastAPI) -> None:
    """Answer every exception with an :class:`ErrorResponse`."""

    @app.exception_handler(ServiceError)
    async def _service(request: Request, exc: ServiceError) -> JSONResponse:
        answer = _answer(exc.status, exc.body)
        answer.headers.update(exc.headers)
        return answer

    @app.exception_handler(RuleBaseError)
    async def _rules(request: Request, exc: RuleBaseError) -> JSONResponse:
        error = rule_base_error(exc)
        return _answer(error.status, error.body)

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        return _answer(422, _validation_response(exc.errors()))

    @app.exception_handler(HTTPException)
    async def _http(request: Request, exc: HTTPException) -> JSONResponse:  # unknown path, wrong method
        message = f"{request.method} {request.url.path}: {exc.detail}"
        body = ErrorResponse(error="S100", message=message,
                             diagnostics=[Diagnostic(code="S100", message=message, file="request", field="path")])
        return JSONResponse(status_code=exc.status_code, content=body.model_dump(mode="json"), headers=exc.headers)

    @app.exception_handler(Exception)
    async def _internal(request: Request, exc: Exception) -> JSONResponse:
        _log.exception("internal error on %s %s", request.method, request.url.path)
        message = f"internal error ({type(exc).__name__}); the service log has the traceback"
        return _answer(500, ErrorResponse(error="S500", message=message))
