"""``hephaestos serve``: the service in one HTTP process and ``workers`` engine processes.

durable_rules runs under one lock per process (:mod:`hephaestos.engine.runtime.host`), so
only more processes use more cores. The HTTP process parses and checks each request and
answers it; the work (detect, enhance, hypotheses, lint, ...) goes to the first engine process
free (:mod:`~hephaestos.app.service.engine_processes`), whatever connection the request came
on. An engine process that dies is started again and fails only the request it ran; the rule
engine does not run in the HTTP process except to compile an uploaded rule base once, so a
crash of it in a request cannot take the service down. The engine processes are sent each
request's rule base version and compile it at its first use.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from hephaestos.app.service.app import create_app
from hephaestos.app.service.auth import read_token_file

__all__ = ["serve"]


def serve(*, host: str, port: int, workers: int = 1, rules_dir: Sequence[str | Path],
          db_path: str | Path | None = None, rules_store: str | Path | None = None,
          token_file: str | Path | None = None, protect_reads: bool = False) -> None:
    """Run the service until it is stopped, with ``workers`` engine processes.

    The settings are checked by building the app here, so that a bad rule base folder, store or
    token fails before anything listens.

    Raises
    ------
    ValueError
        As :func:`~hephaestos.app.service.create_app`, or a token file that cannot be read.
    """
    import uvicorn

    app = create_app(rules_dir=rules_dir, db_path=db_path, rules_store=rules_store,
                     token=read_token_file(token_file) if token_file else None, protect_reads=protect_reads,
                     engine_processes=workers)
    uvicorn.run(app, host=host, port=port)
