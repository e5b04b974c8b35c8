"""Whole-or-nothing file output.

Every writer of the project goes through :func:`write_atomic`, so that a
reader never sees a half-written drawing, overlay or DXF file: the data go to
a temporary file in the destination's own folder (``os.replace`` is atomic
only within one file system), are flushed to disk, and then replace the
destination in one step. On any error the temporary file is removed and the
destination is left as it was.

A command that writes several files (a result, its overlay, a DXF) writes them
inside :func:`write_together`: each ``write_atomic`` then only stages its
temporary file, and when the block ends without an error every destination is
replaced, one after the other, with nothing slower left between them than a
rename; an error (or an interrupt) anywhere in the block replaces none and
removes every temporary file.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path

__all__ = ["write_atomic", "write_together"]

# The temporary files staged by write_atomic inside write_together, with their destinations.
_STAGED: ContextVar[list[tuple[str, Path]] | None] = ContextVar("hephaestos_atomic_staged", default=None)

# The file-creation mask can only be read by setting it, which is not safe
# while other threads create files: read it once, at import.
_UMASK = os.umask(0)
os.umask(_UMASK)


def write_atomic(path: str | os.PathLike[str], data: bytes | str, *, encoding: str = "utf-8") -> None:
    """Write ``data`` to ``path`` whole or not at all.

    Parameters
    ----------
    path : path-like
        Destination file. Its folder must exist.
    data : bytes or str
        The complete contents; text is encoded with ``encoding``.
    encoding : str, optional
        Encoding of text data (default UTF-8).

    Raises
    ------
    OSError
        When the folder does not exist or is not writable; the message names
        the destination. The destination is unchanged.
    TypeError
        When ``data`` is neither bytes nor str.
    """
    if isinstance(data, str):
        data = data.encode(encoding)
    elif not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError(f"write_atomic({os.fspath(path)!r}): data must be bytes or str, not {type(data).__name__}")
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise OSError(exc.errno, f"cannot write {target}: {exc.strerror}") from exc
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        # mkstemp creates the file 0600; give it the permissions a plain open() would.
        os.chmod(tmp, 0o666 & ~_UMASK)
        staged = _STAGED.get()
        if staged is not None:
            staged.append((tmp, target))
            return
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


@contextmanager
def write_together() -> Iterator[None]:
    """Make every :func:`write_atomic` inside the block take effect together at its end, or none.

    Inside a block already open, the files join that block.

    Raises
    ------
    OSError
        When a destination cannot be replaced at the end; those before it are replaced already
        (a rename fails only for a destination that changed meanwhile), the others are not, and
        no temporary file is left.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> try:
    ...     with write_together():
    ...         write_atomic(folder / "a.txt", "a")
    ...         raise ValueError("the second output cannot be made")
    ... except ValueError:
    ...     pass
    >>> sorted(p.name for p in folder.iterdir())
    []
    """
    if _STAGED.get() is not None:
        yield
        return
    staged: list[tuple[str, Path]] = []
    token = _STAGED.set(staged)
    try:
        yield
    except BaseException:
        _STAGED.reset(token)
        _remove(tmp for tmp, _ in staged)
        raise
    _STAGED.reset(token)
    done = 0
    try:
        for tmp, target in staged:
            os.replace(tmp, target)
            done += 1
    except BaseException:
        _remove(tmp for tmp, _ in staged[done:])
        raise


def _remove(paths) -> None:
    for path in paths:
        try:
            os.unlink(path)
        except FileNotFoundError:
            pass
