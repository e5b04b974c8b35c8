"""The engines of the surveys: each rule base loaded and compiled once per process, reloaded when its file changes."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

from hephaestos.engine import Engine, resolve_rules
from hephaestos.engine.kinds import check_kind

__all__ = ["engine_for"]

# The kind of rule base each default stands for, and what runs it (for KindError).
_KINDS = {"default": ("lines", "enhancing the lines"), "seams": ("seams", "a seam survey"),
          "potholes": ("potholes", "a pothole survey")}

_ENGINES: dict[tuple[str, int], Any] = {}  # (rule base file, its mtime) -> Engine: compiled once per process
_ENGINES_LOCK = threading.Lock()


def engine_for(rules, default: str) -> Engine:
    """The engine of a rule base (an ``Engine``, or a file or the name of a bundled rule base, loaded once per process).

    The rule base must be of the kind of ``default`` (``default``: lines, ``seams``, ``potholes``):
    KindError (:mod:`hephaestos.engine.kinds`) otherwise.
    """
    if isinstance(rules, Engine):
        engine = rules
    else:
        path = resolve_rules(rules if rules is not None else default)
        key = (str(Path(path).resolve()), Path(path).stat().st_mtime_ns)  # an edited file is loaded again
        with _ENGINES_LOCK:
            if key not in _ENGINES:
                _ENGINES[key] = Engine.load(path)
            engine = _ENGINES[key]
    kind, where = _KINDS[default]
    check_kind(engine.rule_base, kind, where=where)
    return engine


