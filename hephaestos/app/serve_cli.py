"""The ``hephaestos serve`` command: the HTTP service, its page and its API documentation (issues 3 and 12).

A thin shell over :func:`hephaestos.app.service.workers.serve`; the service is imported when the
command runs.
"""

from __future__ import annotations

import click

from hephaestos.app.options import db_option

__all__ = ["serve"]


@click.command()
@click.option("--host", default="127.0.0.1", show_default=True, help="Interface to listen on.")
@click.option("--port", default=8000, show_default=True, type=click.IntRange(0, 65535), help="TCP port.")
@click.option("--rules", "rules", multiple=True, type=click.Path(exists=True),
              help="Rule base file, or folder of *.yaml (repeatable; default: the repository's rules/).")
@db_option
@click.option("--rules-store", type=click.Path(file_okay=False),
              help="Folder that keeps uploaded rule base versions (default: rule-bases/ beside the database).")
@click.option("--token-file", type=click.Path(exists=True, dir_okay=False),
              help="File holding the bearer token that routes which write need (default: $HEPHAESTOS_TOKEN; "
                   "without one the service takes no writes).")
@click.option("--protect-reads", is_flag=True, help="Routes that only read need the token too.")
@click.option("--workers", default=1, show_default=True, type=click.IntRange(1, 64),
              help="Engine processes that run the requests' work (one per core: the rule engine uses one core per "
                   "process), behind one HTTP process.")
def serve(host, port, rules, db_path, rules_store, token_file, protect_reads, workers) -> None:
    """Run the HTTP service and its page (/): GET /health, /rules; PUT /rules/NAME; POST /rules/lint, /detect,
    /enhance, /enhance/image, /hypotheses, /hypotheses/image, /cameras/calibrate; docs at /docs."""
    from hephaestos.engine import RULES_DIR
    from hephaestos.app.service.workers import serve as run_service

    try:
        run_service(host=host, port=port, workers=workers, rules_dir=list(rules) or [RULES_DIR], db_path=db_path,
                    rules_store=rules_store, token_file=token_file, protect_reads=protect_reads)
    except ValueError as exc:
        raise click.ClickException(str(exc)) from None
