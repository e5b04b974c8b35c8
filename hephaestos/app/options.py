"""Options the command groups share: the domain database file and how it is opened; the outputs' checks."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path

import click

__all__ = ["db_option", "db_path_of", "open_db", "check_outputs", "handle_termination"]

_DB_OPTION_HELP = "Domain database file (default: $HEPHAESTOS_DB, else ~/.local/share/hephaestos/domain.sqlite)."


def db_option(func):
    """Add ``--db FILE`` (the domain database) to a command."""
    return click.option("--db", "db_path", type=click.Path(dir_okay=False), help=_DB_OPTION_HELP)(func)


def db_path_of(ctx: click.Context, db_path: str | None) -> Path:
    """The database file named on the command, else on the group, else the default."""
    from hephaestos.domain_db import default_db_path

    path = db_path or (ctx.obj or {}).get("db_path")
    return Path(path) if path else default_db_path()


def open_db(ctx: click.Context, db_path: str | None, *, read_only: bool = False):
    """Open the database named on the command or on the group; errors become one message.

    ``read_only``: the command only reads it, so a file that is not there is an error with a hint
    to run ``hephaestos db init``, and nothing is created (no folder, no empty database).
    """
    import sqlite3

    from hephaestos.domain_db import DomainDB

    path = db_path_of(ctx, db_path)
    if read_only and not path.is_file():
        what = "is a folder, not a domain database" if path.is_dir() else "no such domain database"
        raise click.ClickException(f"{path}: {what}; create it with `hephaestos db init --db {path}`, "
                                   "or give --db the database file")
    try:
        return DomainDB(path)
    except (sqlite3.Error, RuntimeError, OSError) as exc:
        raise click.ClickException(f"{path}: {exc}") from None


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)  # also through hard links
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def check_outputs(inputs: Iterable[str | os.PathLike[str] | None], outputs: Mapping[str, str | None]) -> None:
    """Refuse, before anything is read or written, outputs that would overwrite an input or each other.

    Parameters
    ----------
    inputs : iterable of path-like or None
        The files the command reads (None: not given).
    outputs : mapping of str to path or None
        Each output option (``"--out"``) to its path (None: not asked for).

    Raises
    ------
    click.BadParameter
        Naming the option: an output that is one of ``inputs`` (by any path to it), two outputs that
        are one file, an output that is a folder, or one whose folder is missing or not writable.
    """
    read = [os.fspath(p) for p in inputs if p is not None]
    seen: dict[str, str] = {}
    for option, path in outputs.items():
        if path is None:
            continue
        for source in read:
            if _same_file(path, source):
                raise click.BadParameter(f"{path}: is an input of the command; write the output to another file",
                                         param_hint=option)
        for other, other_path in seen.items():
            if _same_file(path, other_path):
                raise click.BadParameter(f"{path}: is also the {other} file; give each output its own file",
                                         param_hint=option)
        if os.path.isdir(path):
            raise click.BadParameter(f"{path}: is a folder; name the file to write", param_hint=option)
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise click.BadParameter(f"{path}: the folder {folder} does not exist", param_hint=option)
        if not os.access(folder, os.W_OK | os.X_OK):
            raise click.BadParameter(f"{path}: the folder {folder} cannot be written to", param_hint=option)
        seen[option] = path


def _terminate(signum, frame) -> None:
    raise SystemExit(128 + signum)


def handle_termination() -> None:
    """Make SIGTERM and SIGHUP end the command as Ctrl-C does: by an exception, so that files being
    written are removed (:mod:`hephaestos.atomic`) instead of left as ``.NAME.XXXX.tmp``.

    Only a signal that cannot be caught (SIGKILL) still leaves a temporary file behind. Nothing
    is changed outside the main thread, where Python cannot set handlers.
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return
    for name in ("SIGTERM", "SIGHUP"):
        number = getattr(signal, name, None)
        if number is not None and signal.getsignal(number) in (signal.SIG_DFL, None):
            signal.signal(number, _terminate)
