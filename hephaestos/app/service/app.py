"""The FastAPI application: :func:`create_app` (the mission's third way in, beside the API and the CLI)."""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, Depends, FastAPI

from hephaestos.engine import RULES_DIR
from hephaestos.app.service import auth, cameras, detect, enhance, hypotheses, reconstruct, rule_versions, rules, ui
from hephaestos.app.service.catalogue import RuleCatalogue
from hephaestos.app.service.deps import JSON_BODY_MODELS, get_catalogue, get_database_path
from hephaestos.app.service.engine_processes import EngineProcesses
from hephaestos.app.service.errors import install_handlers
from hephaestos.app.service.limits import BodyLimit, Limits
from hephaestos.app.service.schemas import Health

__all__ = ["create_app"]

_DESCRIPTION = """\
Knowledge-based survey of low-contrast line drawings (seed 000): detect the straight lines of a
grey image, judge them with a rule base, and explain every decision. Requests and answers are
the data contract of `hephaestos.models`; every error is an `ErrorResponse` whose diagnostics
say where (file:line:col and rule id, or the request field).
"""

health_router = APIRouter(tags=["service"])


@functools.cache  # importlib.metadata searches sys.path for the distribution each time
def _version() -> str:
    try:
        return version("hephaestos")
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown"


@health_router.get("/health", response_model=Health)
def health(catalogue: Annotated[RuleCatalogue, Depends(get_catalogue)],
           db_path: Annotated[Path | None, Depends(get_database_path)]) -> Health:
    """The service is up: its version, the rule bases it can run, its domain database."""
    database = db_path.name if db_path is not None and db_path.is_file() else None  # no server path in answers
    return Health(version=_version(), rule_bases=catalogue.names(), database=database)


@contextlib.asynccontextmanager
async def _engine_processes(app: FastAPI, count: int):
    """The app's engine processes (none: ``count`` 0) for as long as it runs."""
    app.state.engine_processes = EngineProcesses(count) if count else None
    try:
        yield
    finally:
        if app.state.engine_processes is not None:
            app.state.engine_processes.close()
            app.state.engine_processes = None


def create_app(*, rules_dir: str | Path | Sequence[str | Path] = RULES_DIR,
               db_path: str | Path | None = None, rules_store: str | Path | None = None,
               token: str | None = None, protect_reads: bool = False, limits: Limits | None = None,
               engine_processes: int = 0) -> FastAPI:
    """The HTTP service over the rule bases of ``rules_dir``.

    Parameters
    ----------
    rules_dir : path or sequence of paths, optional
        A folder (its ``*.yaml`` files) or rule base files; default the repository's ``rules/``.
        Every file is read and checked now; each engine is compiled at its first request and kept.
    db_path : path, optional
        The domain database (rule-parameter sets); default ``$HEPHAESTOS_DB``, else
        ``~/.local/share/hephaestos/domain.sqlite``, as the command line. It is only read, except by
        ``POST /cameras/calibrate``, which stores the camera it calibrates.
    rules_store : path, optional
        The folder that keeps the rule base versions uploaded (``PUT /rules/{name}``) across restarts;
        default ``rule-bases/`` beside the domain database. Created by the first upload.
    token : str, optional
        The bearer token of the routes that write (:mod:`~hephaestos.app.service.auth`); default
        ``$HEPHAESTOS_TOKEN``. Without one the service takes no writes.
    protect_reads : bool, optional
        Whether the routes that only read need the token too.
    limits : Limits, optional
        What one request may cost (body, lines of a drawing, pixels of an image, time):
        :class:`~hephaestos.app.service.limits.Limits`, by default with ``$HEPHAESTOS_MAX_LINES``
        and ``$HEPHAESTOS_TIME_LIMIT`` where set.
    engine_processes : int, optional
        How many engine processes run the routes' work
        (:mod:`~hephaestos.app.service.engine_processes`), started with the app (its lifespan) and
        stopped with it; 0 (the default): worker threads of this process.

    Returns
    -------
    FastAPI
        Routes ``/health``, ``/rules``, ``/rules/{name}`` (GET, PUT), ``/rules/{name}/versions``,
        ``/rules/{name}/text``, ``/rules/{name}/restore``, ``/rules/lint``, ``/detect``, ``/enhance``,
        ``/enhance/image``, ``/hypotheses``, ``/hypotheses/image``, ``/reconstruct`` and
        ``/cameras/calibrate``; the page at ``/`` (``/ui/``) and the API documentation at ``/docs``.

    Raises
    ------
    ValueError
        A rules source is missing or holds no file, two files give the same rule base name, the
        store cannot be read, or a token is too short (or ``protect_reads`` without one).
    """
    from hephaestos.domain_db import default_db_path

    # /docs is served from the bundled Swagger UI (ui.py): FastAPI's own loads it from a CDN.
    if engine_processes < 0:
        raise ValueError(f"engine processes: {engine_processes}; 0 (threads) or more")
    app = FastAPI(title="Hephaestos", version=_version(), description=_DESCRIPTION, docs_url=None, redoc_url=None,
                  lifespan=functools.partial(_engine_processes, count=engine_processes))
    app.state.db_path = Path(db_path) if db_path is not None else default_db_path()
    store = Path(rules_store) if rules_store is not None else app.state.db_path.parent / "rule-bases"
    app.state.catalogue = RuleCatalogue(rules_dir, store=store)
    app.state.access = auth.Access(token if token is not None else auth.environment_token(), protect_reads)
    if protect_reads and app.state.access.token is None:
        raise ValueError(f"protecting reads needs a token (--token-file FILE or {auth.TOKEN_ENV})")
    app.state.limits = limits if limits is not None else Limits.from_environment()
    install_handlers(app)
    app.add_middleware(BodyLimit)
    for router in (health_router, rules.router, rule_versions.read_router, detect.router, enhance.router,
                   hypotheses.router, reconstruct.router):
        app.include_router(router, dependencies=auth.READ)
    for router in (rule_versions.write_router, cameras.router):
        app.include_router(router, dependencies=auth.WRITE)
    ui.install(app)
    app.openapi = functools.partial(_openapi_with_body_models, app, app.openapi)
    return app


def _openapi_with_body_models(app: FastAPI, openapi) -> dict:
    """FastAPI's schema, with the models of the :func:`~hephaestos.app.service.deps.json_body` bodies."""
    if app.openapi_schema is None:
        schema = openapi()
        components = schema.setdefault("components", {}).setdefault("schemas", {})
        for model in JSON_BODY_MODELS:
            own = model.model_json_schema(ref_template="#/components/schemas/{model}")
            for name, definition in own.pop("$defs", {}).items():
                components.setdefault(name, definition)
            components.setdefault(model.__name__, own)
    return app.openapi_schema
