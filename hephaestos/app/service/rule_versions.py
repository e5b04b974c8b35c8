"""Rule bases changed while the service runs: upload, versions, restore (issue 12, item 2).

``PUT /rules/{name}`` checks a rule base text as ``POST /rules/lint`` does and,
only when it has no error, makes it the active version of ``name`` under the
next version number; ``GET /rules/{name}/versions`` lists the versions,
``GET /rules/{name}/text`` gives one's text, and ``POST /rules/{name}/restore``
activates an earlier one. Every answer that ran a rule base names the version
in the header :data:`~hephaestos.app.service.live_rules.VERSION_HEADER` and in
the result's ``rule_base_activation``. The writing routes are on
:data:`write_router` (they need the token, :mod:`~.auth`), the reading ones on
:data:`read_router`.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import JSONResponse, PlainTextResponse
from pydantic import BaseModel, Field
from starlette.concurrency import run_in_threadpool

from hephaestos.app.service.auth import UNAUTHORISED
from hephaestos.app.service.catalogue import Activation, RuleCatalogue
from hephaestos.app.service.deps import get_catalogue
from hephaestos.app.service.errors import ServiceError
from hephaestos.app.service.images import read_body
from hephaestos.app.service.live_rules import VERSION_HEADER, RuleVersion
from hephaestos.app.service.rules import TEXT_BODY, text_request
from hephaestos.app.service.schemas import ErrorResponse

__all__ = ["read_router", "write_router", "RuleVersionInfo", "RuleActivation"]

read_router = APIRouter(prefix="/rules", tags=["rules"])
write_router = APIRouter(prefix="/rules", tags=["rules"])

_ERRORS = {404: {"model": ErrorResponse, "description": "Unknown rule base or version."}}
_WRITE_ERRORS = {
    **UNAUTHORISED,
    409: {"model": ErrorResponse, "description": "No earlier version to restore (S110)."},
    413: {"model": ErrorResponse, "description": "Body too large."},
    422: {"model": ErrorResponse, "description": "The text does not check (every diagnostic, E###), names another "
                                                 "rule base (S108), is of another kind (S107) or does not compile "
                                                 "(S300): the active version stays."},
    503: {"model": ErrorResponse, "description": "The store could not be written (S111): nothing was activated."},
}
#: Names the routes of ``/rules`` take for themselves.
_RESERVED = {"lint"}


class RuleVersionInfo(BaseModel):
    """One version of a rule base the service keeps (``GET /rules/{name}/versions``)."""

    name: str
    version: int = Field(..., description="The service's number: 1, 2, ... per name, never reused.")
    rule_base_version: str = Field(..., description="The `version:` the text itself declares.")
    source: str = Field(..., description="The start file's name, or <name>/v<k>.yaml in the service's store.")
    origin: str = Field(..., description='"file" (given at start) or "upload" (PUT /rules/{name}).')
    created: str = Field(..., description="When the service first kept it (ISO 8601, UTC).")
    digest: str = Field(..., description="SHA-256 of the text.")
    active: bool = Field(..., description="Whether requests run on it now.")

    @classmethod
    def of(cls, version: RuleVersion, active: int | None) -> "RuleVersionInfo":
        return cls(active=version.version == active, **version.record())


class RuleActivation(BaseModel):
    """The answer of ``PUT /rules/{name}`` and ``POST /rules/{name}/restore``: the version now active."""

    name: str
    version: int = Field(..., description="The active version's number: what every result names from now on.")
    previous: int | None = Field(None, description="The version active before (null: the name is new).")
    kind: str = Field(..., description="lines, seams or potholes.")
    rule_base_version: str = Field(..., description="The `version:` the text declares.")
    source: str
    digest: str
    created: bool = Field(..., description="Whether the text got a new version number (else it was kept already).")
    unchanged: bool = Field(..., description="Whether that version was active already (nothing changed).")


def _answer(done: Activation, status: int = 200) -> JSONResponse:
    v = done.version
    body = RuleActivation(name=v.name, version=v.version, previous=done.previous, kind=done.kind,
                          rule_base_version=v.rule_base_version, source=v.source, digest=v.digest,
                          created=done.created, unchanged=done.unchanged)
    return JSONResponse(body.model_dump(mode="json"), status_code=status, headers={VERSION_HEADER: v.label})


@read_router.get("/{name}/versions", response_model=list[RuleVersionInfo], responses=_ERRORS)
def versions(name: str, catalogue: Annotated[RuleCatalogue, Depends(get_catalogue)]) -> list[RuleVersionInfo]:
    """Every version of a rule base the service keeps, oldest first, and which one is active."""
    kept, active = catalogue.versions(name)
    return [RuleVersionInfo.of(v, active) for v in kept]


@read_router.get("/{name}/text", response_class=PlainTextResponse, responses=_ERRORS)
def text(name: str, catalogue: Annotated[RuleCatalogue, Depends(get_catalogue)],
         version: Annotated[int | None, Query(description="A version number (default: the active one).")] = None):
    """The YAML text of a version of a rule base (default: the active version), as ``text/yaml``."""
    kept, active = catalogue.versions(name)
    wanted = version if version is not None else active
    found = next((v for v in kept if v.version == wanted), None)
    if found is None:
        raise ServiceError.at_field(404, "S110", f"rule base '{name}' has no version {wanted}", "query.version")
    return PlainTextResponse(found.text, media_type="text/yaml", headers={VERSION_HEADER: found.label})


@write_router.put("/{name}", response_model=RuleActivation, responses={201: {"model": RuleActivation},
                                                                       **_WRITE_ERRORS},
                  openapi_extra=TEXT_BODY)
async def upload(name: str, request: Request, catalogue: Annotated[RuleCatalogue, Depends(get_catalogue)]):
    """Check a rule base text and make it the active version of ``name`` (201: a new rule base).

    The text is checked as ``POST /rules/lint`` checks it; with any error the active version stays
    and the answer (422) carries every diagnostic. Requests already running finish on the version
    they started with; every later one runs on the new version.
    """
    if name in _RESERVED:
        raise ServiceError.at_field(422, "S100", f"'{name}' is the name of a route of /rules, not of a rule base",
                                    "path.name")
    body = text_request(await read_body(request), request.headers.get("content-type", ""), f"{name}.yaml")
    new = name not in catalogue
    done = await run_in_threadpool(catalogue.replace, name, body.text)
    return _answer(done, 201 if new else 200)


@write_router.post("/{name}/restore", response_model=RuleActivation, responses=_WRITE_ERRORS)
async def restore(name: str, catalogue: Annotated[RuleCatalogue, Depends(get_catalogue)],
                  version: Annotated[int | None, Query(description="The version to activate (default: the one "
                                                                   "active before the current one).")] = None):
    """Activate an earlier version of a rule base again (default: the one active before the current one)."""
    return _answer(await run_in_threadpool(catalogue.restore, name, version))
