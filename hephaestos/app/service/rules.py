"""``/rules``: the rule bases the service offers, and lint of a rule base text."""

from __future__ import annotations

import json
from typing import Annotated

from fastapi import APIRouter, Depends, Query, Request
from pydantic import ValidationError

from hephaestos.engine.language import check_diagnostics
from hephaestos.engine.language.loader import attach_sources, parse_rule_base
from hephaestos.app.service.catalogue import RuleCatalogue
from hephaestos.app.service.deps import get_catalogue
from hephaestos.app.service.errors import ServiceError, diagnostic_model
from hephaestos.app.service.images import read_body
from hephaestos.app.service.limits import run_limited
from hephaestos.app.service.schemas import ErrorResponse, LintRequest, LintResult, RuleBaseInfo

__all__ = ["router", "lint_text", "text_request", "TEXT_BODY"]

router = APIRouter(prefix="/rules", tags=["rules"])

_ERRORS = {404: {"model": ErrorResponse}, 422: {"model": ErrorResponse}}
#: OpenAPI request body of a route that takes a rule base text (lint, upload).
TEXT_BODY = {
    "requestBody": {
        "required": True,
        "description": "The YAML text of a rule base file (text/yaml, text/plain), or a LintRequest as JSON.",
        "content": {
            "application/json": {"schema": LintRequest.model_json_schema()},
            "text/yaml": {"schema": {"type": "string"}},
            "text/plain": {"schema": {"type": "string"}},
        },
    }
}


def lint_text(text: str, file: str) -> LintResult:
    """Every load-time error of a rule base text, sorted, with source lines (as ``hephaestos lint``)."""
    tree, diags = parse_rule_base(text, file)
    if tree is not None:
        diags = sorted(set(diags + check_diagnostics(tree)[1]))
    found = [diagnostic_model(d) for d in attach_sources(sorted(diags), texts={file: text})]
    return LintResult(file=file, ok=not found, diagnostics=found)


@router.get("", response_model=list[RuleBaseInfo])
def list_rule_bases(catalogue: Annotated[RuleCatalogue, Depends(get_catalogue)]) -> list[RuleBaseInfo]:
    """The rule bases available: name, version, description, stages, parameters (defaults, units, docs)."""
    return catalogue.infos()


@router.get("/{name}", response_model=RuleBaseInfo, responses=_ERRORS)
def rule_base(name: str, catalogue: Annotated[RuleCatalogue, Depends(get_catalogue)]) -> RuleBaseInfo:
    """One rule base."""
    return catalogue.info(name, field="path.name")


def text_request(data: bytes, content_type: str, file: str) -> LintRequest:
    """A rule base text sent as YAML (any content type but JSON) or as a LintRequest in JSON; S100 otherwise."""
    try:
        if content_type.startswith("application/json"):
            return LintRequest.model_validate(json.loads(data))
        return LintRequest(text=data.decode("utf-8"), file=file)
    except UnicodeDecodeError as exc:
        raise ServiceError.at_field(422, "S100", f"the body is not UTF-8 text: {exc}", "body") from None
    except json.JSONDecodeError as exc:
        message = f"the body is not JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        raise ServiceError.at_field(422, "S100", message, "body") from None
    except ValidationError as exc:
        first = exc.errors()[0]
        field = ".".join(["body", *map(str, first["loc"])])
        raise ServiceError.at_field(422, "S100", first["msg"], field) from None


@router.post("/lint", response_model=LintResult, openapi_extra=TEXT_BODY,
             responses={413: {"model": ErrorResponse}, 422: {"model": ErrorResponse}})
async def lint(
    request: Request,
    file: Annotated[str, Query(description="Name of the file in the diagnostics (raw text bodies).")] = "rules.yaml",
) -> LintResult:
    """Check a rule base text; its diagnostics (code, file, line, col, rule id, message) are the answer.

    A text with errors is still a 200: the errors are the result, ``ok`` says whether there are any.
    """
    body = text_request(await read_body(request), request.headers.get("content-type", ""), file)
    return await run_limited(request, lint_text, body.text, body.file)  # off the event loop, within the time limit
