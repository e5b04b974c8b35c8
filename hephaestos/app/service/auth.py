"""Who may change the service: a bearer token for every route that writes (issue 12, item 3).

Routes that write (rule base uploads and restores, camera calibrations) need
``Authorization: Bearer <token>``; the token is the content of the file given
to ``hephaestos serve --token-file`` or the environment variable
``HEPHAESTOS_TOKEN``. A service started without a token takes no writes at all
(403): nothing it runs can be changed by whoever reaches its port. The routes
that only read (health, rule bases, lint, detect, enhance, hypotheses) are
open, or need the token too when the service is started with
``--protect-reads``; the page, its assets and the API documentation stay open,
since they hold no data and the page asks for the token. Tokens are compared
in constant time (:func:`hmac.compare_digest`).

Examples
--------
>>> access = Access(token="s3cret-token-of-16+", protect_reads=False)
>>> access.allows("Bearer s3cret-token-of-16+"), access.allows("Bearer guess"), access.allows(None)
(True, False, False)
"""

from __future__ import annotations

import hmac
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPBearer

from hephaestos.app.service.errors import ServiceError
from hephaestos.app.service.schemas import ErrorResponse

__all__ = ["TOKEN_ENV", "MIN_TOKEN_LENGTH", "Access", "read_token_file", "environment_token", "read_access",
           "write_access", "READ", "WRITE", "UNAUTHORISED"]

#: The environment variable that holds the token when no token file is given.
TOKEN_ENV = "HEPHAESTOS_TOKEN"
#: Shortest token accepted: 16 characters of a random token are beyond guessing over a network.
MIN_TOKEN_LENGTH = 16

#: OpenAPI answers of a route that needs the token.
UNAUTHORISED = {401: {"model": ErrorResponse, "description": "No bearer token, or a wrong one (S109)."},
                403: {"model": ErrorResponse, "description": "The service was started without a token (S109)."}}


def _checked(token: str, where: str) -> str:
    token = token.strip()
    if len(token) < MIN_TOKEN_LENGTH or any(c.isspace() for c in token):
        raise ValueError(f"{where}: a token is at least {MIN_TOKEN_LENGTH} characters without spaces "
                         "(e.g. `python -c 'import secrets; print(secrets.token_urlsafe(32))'`)")
    return token


def read_token_file(path: str | Path) -> str:
    """The token in the file at ``path`` (surrounding whitespace removed).

    Raises
    ------
    ValueError
        The file cannot be read, or the token is shorter than :data:`MIN_TOKEN_LENGTH` or has spaces.
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"--token-file {path}: {exc}") from None
    return _checked(text, f"--token-file {path}")


def environment_token() -> str | None:
    """The token of :data:`TOKEN_ENV`, None when it is unset or empty; ValueError when it is too short."""
    value = os.environ.get(TOKEN_ENV, "").strip()
    return _checked(value, TOKEN_ENV) if value else None


@dataclass(frozen=True)
class Access:
    """The service's token (None: it takes no writes) and whether reading needs it too."""

    token: str | None
    protect_reads: bool = False

    def allows(self, authorization: str | None) -> bool:
        """Whether an ``Authorization`` header value carries this token (constant time in its length)."""
        if self.token is None or not authorization:
            return False
        scheme, _, given = authorization.partition(" ")
        # compare_digest also when the scheme is wrong, so that the time says nothing about which part failed
        same = hmac.compare_digest(given.strip().encode("utf-8"), self.token.encode("utf-8"))
        return same and scheme.lower() == "bearer"


def _refuse(access: Access, request: Request) -> None:
    what = f"{request.method} {request.url.path}"
    if access.token is None:
        message = (f"{what} changes the service, and this service was started without a token: start it with "
                   f"--token-file FILE or {TOKEN_ENV} to allow changes")
        raise ServiceError.at_field(403, "S109", message, "header.authorization")
    message = f"{what} needs the service's token: send the header 'Authorization: Bearer <token>'"
    error = ServiceError.at_field(401, "S109", message, "header.authorization")
    error.headers["WWW-Authenticate"] = 'Bearer realm="hephaestos"'
    raise error


def _access(request: Request) -> Access:
    return request.app.state.access


# Declares the scheme in the OpenAPI schema, so that /docs offers "Authorize" for the routes that write;
# the header is read and judged below (auto_error=False: our own answer, an ErrorResponse).
_bearer = HTTPBearer(auto_error=False, scheme_name="token",
                     description="The service's token (hephaestos serve --token-file, or $HEPHAESTOS_TOKEN).")


async def write_access(request: Request, _: Annotated[object, Depends(_bearer)] = None) -> None:
    """Refuse a request without the service's token: 401, or 403 when the service has none (S109)."""
    access = _access(request)
    if not access.allows(request.headers.get("authorization")):
        _refuse(access, request)


async def read_access(request: Request) -> None:
    """Refuse a request without the token when the service protects reads (401, S109); else let it in."""
    access = _access(request)
    if access.protect_reads and not access.allows(request.headers.get("authorization")):
        error = ServiceError.at_field(401, "S109", f"{request.method} {request.url.path} needs the service's token "
                                      "(it was started with --protect-reads): send 'Authorization: Bearer <token>'",
                                      "header.authorization")
        error.headers["WWW-Authenticate"] = 'Bearer realm="hephaestos"'
        raise error


#: ``include_router(..., dependencies=...)`` of the routers that read and of those that write.
READ = [Depends(read_access)]
WRITE = [Depends(write_access)]

