"""``hephaestos serve``: the service in one process, or in several worker processes on one socket.

durable_rules runs under one lock per process (:mod:`hephaestos.engine.runtime.host`),
so the threads of one process judge one drawing at a time: only more processes use
more cores. With ``workers`` > 1 uvicorn starts that many processes on one listening
socket, each building its app with :func:`app_from_environment` from the settings
:func:`serve` put in the environment, and starts a new one when one dies (a crash of
the rule engine takes down only the requests in flight in that process). The
processes share the rule base store (:mod:`~hephaestos.app.service.live_rules`): a
version uploaded to one is active in all from their next request.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path

from fastapi import FastAPI

from hephaestos.app.service.app import create_app
from hephaestos.app.service.auth import read_token_file

__all__ = ["CONFIG_ENV", "app_from_environment", "serve"]

#: Environment variable that carries the settings of :func:`serve` to the worker processes (JSON).
CONFIG_ENV = "HEPHAESTOS_SERVE_CONFIG"


def _app(config: dict) -> FastAPI:
    config = dict(config)
    token_file = config.pop("token_file", None)
    return create_app(token=read_token_file(token_file) if token_file else None, **config)


def app_from_environment() -> FastAPI:
    """The app of one worker process, from the settings in :data:`CONFIG_ENV` (uvicorn's factory)."""
    return _app(json.loads(os.environ[CONFIG_ENV]))


def serve(*, host: str, port: int, workers: int = 1, rules_dir: Sequence[str | Path],
          db_path: str | Path | None = None, rules_store: str | Path | None = None,
          token_file: str | Path | None = None, protect_reads: bool = False) -> None:
    """Run the service until it is stopped, in ``workers`` processes.

    The settings are checked by building the app once here, so that a bad rule base folder,
    store or token fails before any worker starts.

    Raises
    ------
    ValueError
        As :func:`~hephaestos.app.service.create_app`, or a token file that cannot be read.
    """
    import uvicorn

    config = {"rules_dir": [str(p) for p in rules_dir], "db_path": str(db_path) if db_path is not None else None,
              "rules_store": str(rules_store) if rules_store is not None else None,
              "token_file": str(token_file) if token_file is not None else None, "protect_reads": protect_reads}
    app = _app(config)
    if workers == 1:
        uvicorn.run(app, host=host, port=port)
        return
    os.environ[CONFIG_ENV] = json.dumps(config)
    uvicorn.run(f"{__name__}:app_from_environment", factory=True, host=host, port=port, workers=workers)
