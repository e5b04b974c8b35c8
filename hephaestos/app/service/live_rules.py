"""Rule bases managed live: numbered versions, the folder that keeps them, each version's engine.

Experts change rule bases while the robot works (issue 12, item 2). Every text
the service accepts for a name becomes a :class:`RuleVersion` with the next
number of that name (1, 2, ...: never reused), and one version per name is
active. A request takes the active version at its start (a
:class:`~hephaestos.app.service.catalogue.Lease`) and runs on it to the end,
whatever is activated meanwhile; the answer names the version.

The versions persist in a folder the service owns (:class:`RuleStore`), one
subfolder per name::

    <store>/<name>/v1.yaml, v2.yaml, ...   the texts, as accepted
    <store>/<name>/state.json              the versions, the active one, the activations before it

each file written whole or not at all (:func:`hephaestos.atomic.write_atomic`),
the text before the state that names it, so a restart finds every version the
state lists. The folder is created by the first write; a service that only
reads never creates it. The store is also what the worker processes of one
service (``hephaestos serve --workers N``) share: a writer holds the store's
lock (:meth:`RuleStore.locked`), and every process notices a new state at its
next lease (:meth:`RuleStore.signature`) and activates what it says.

durable_rules can never drop a ruleset it registered (docs/engine.md, "How
durable_rules is used"), so each version is compiled at most once per process
(:func:`engine_for`) and kept: a version activated again reuses its engine.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import re
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Literal

from starlette.responses import Response

from hephaestos.atomic import write_atomic
from hephaestos.engine import Engine
from hephaestos.engine.language import CheckedRuleBase, Diagnostic, check_diagnostics
from hephaestos.engine.language.loader import attach_sources, parse_rule_base
from hephaestos.models import EnhancementResult

__all__ = [
    "NAME_PATTERN", "VERSION_HEADER", "RuleVersion", "stamp", "answer_json", "answer", "VersionHistory", "RuleStore", "StoreError", "checked_text", "engine_for",
    "text_digest",
]

#: What a rule base name the service stores may look like (it names a folder of the store).
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")  # used with fullmatch: "$" would let "a\n" by

_STATE = "state.json"

#: The answer header that names the rule base versions a request ran on: ``name=version[, name=version]``.
VERSION_HEADER = "X-Rule-Base-Version"


def text_digest(text: str) -> str:
    """SHA-256 of a rule base text (hex): two uploads of one text are one version."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


@dataclass(frozen=True)
class RuleVersion:
    """One accepted text of a rule base name.

    ``source`` is what results and diagnostics call it: the start file's name, or
    ``<name>/v<k>.yaml`` in the store for an upload; never an absolute path.
    """

    name: str
    version: int
    text: str = field(repr=False)
    source: str
    origin: Literal["file", "upload"]
    created: str
    digest: str
    rule_base_version: str = ""

    def record(self) -> dict:
        """The version as the store's state lists it (without its text)."""
        return {k: v for k, v in asdict(self).items() if k != "text"}

    @property
    def label(self) -> str:
        """``name=version``, as the answers' ``X-Rule-Base-Version`` header gives it."""
        return f"{self.name}={self.version}"


@dataclass
class VersionHistory:
    """The versions of one name, the active one, and the activations before it (for restore)."""

    name: str
    versions: dict[int, RuleVersion] = field(default_factory=dict)
    active: int | None = None
    previous: list[int] = field(default_factory=list)

    def next_number(self) -> int:
        return max(self.versions, default=0) + 1

    def with_digest(self, digest: str) -> RuleVersion | None:
        """The version whose text has ``digest``, if any."""
        return next((v for v in self.versions.values() if v.digest == digest), None)

    def add(self, text: str, origin: Literal["file", "upload"], rule_base_version: str,
            source: str | None = None) -> RuleVersion:
        """A new version of ``text`` with the next number (not yet active); ``source`` default ``<name>/v<k>.yaml``."""
        number = self.next_number()
        version = RuleVersion(self.name, number, text, source or f"{self.name}/v{number}.yaml", origin, _now(),
                              text_digest(text), rule_base_version)
        self.versions[number] = version
        return version

    def activate(self, number: int) -> None:
        """Make version ``number`` the active one; the one it replaces goes on the restore list."""
        if number == self.active:
            return
        if self.active is not None:
            self.previous = [k for k in self.previous if k != self.active] + [self.active]
        self.previous = [k for k in self.previous if k != number]
        self.active = number

    def restore_target(self) -> int | None:
        """The version active before the current one (what ``restore`` goes back to), if any."""
        return self.previous[-1] if self.previous else None

    def state(self) -> dict:
        return {"name": self.name, "active": self.active, "previous": self.previous,
                "versions": [self.versions[k].record() for k in sorted(self.versions)]}


class StoreError(Exception):
    """The store folder could not be read or written; the message names the file inside the store."""


class RuleStore:
    """The folder of the rule base versions the service accepted (see the module docstring).

    Parameters
    ----------
    root : path
        The folder; created, with a subfolder per name, by the first write.
    """

    def __init__(self, root: str | Path):
        self.root = Path(root)

    def names(self) -> list[str]:
        """The names the store holds a state for, sorted."""
        if not self.root.is_dir():
            return []
        return sorted(p.parent.name for p in self.root.glob(f"*/{_STATE}") if NAME_PATTERN.fullmatch(p.parent.name))

    def _state(self, name: str) -> Path:
        """The state file of ``name``; OSError for a name the store cannot hold (a path, a NUL byte).

        Every path the store builds from a request's name goes through here, so that no name leads
        outside the store's folder.
        """
        if not NAME_PATTERN.fullmatch(name):
            raise FileNotFoundError(f"no rule base named {name!r} can be in the store")
        return self.root / name / _STATE

    def holds(self, name: str) -> bool:
        """Whether the store keeps versions of ``name``."""
        return self._state(name).is_file()

    def signature(self, name: str) -> tuple[int, int, int] | None:
        """What changes whenever the state of ``name`` is written (by any process); None: no state."""
        try:
            st = self._state(name).stat()
        except OSError:
            return None
        return (st.st_ino, st.st_mtime_ns, st.st_size)

    @contextmanager
    def locked(self) -> Iterator[None]:
        """Hold the store's lock (an ``flock`` on ``<store>/.lock``): one writer at a time over all processes.

        Raises
        ------
        StoreError
            The folder cannot be created or the lock file opened.
        """
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            handle = open(self.root / ".lock", "a")
        except OSError as exc:
            raise StoreError(f"rule base store: {exc.strerror or exc}") from None
        with handle:
            fcntl.flock(handle, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)

    def history(self, name: str) -> VersionHistory:
        """The versions of ``name`` the store keeps (an empty history when it keeps none).

        Raises
        ------
        StoreError
            A state or version file that cannot be read or does not parse.
        """
        try:
            path = self._state(name)
        except FileNotFoundError:  # no such name can be stored: nothing kept
            return VersionHistory(name)
        if not path.is_file():
            return VersionHistory(name)
        try:
            state = json.loads(path.read_text(encoding="utf-8"))
            versions = {}
            for record in state["versions"]:
                text = (self.root / name / f"v{record['version']}.yaml").read_text(encoding="utf-8")
                versions[record["version"]] = RuleVersion(text=text, **record)
            return VersionHistory(name, versions, state["active"], list(state["previous"]))
        except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as exc:
            raise StoreError(f"rule base store, {name}/{_STATE}: {type(exc).__name__}: {exc}") from None

    def save(self, history: VersionHistory) -> None:
        """Write the texts of the versions of ``history`` not yet in the store, then its state.

        A version's text never changes, so one on disk is not written again; the first save of a
        name also keeps the start file's version, so that it can be restored whatever the file
        holds later.

        Raises
        ------
        StoreError
            The folder cannot be created or a file cannot be written; what was there is unchanged.
        """
        folder = self.root / history.name
        try:
            folder.mkdir(parents=True, exist_ok=True)
            for number, version in sorted(history.versions.items()):
                path = folder / f"v{number}.yaml"
                if not path.is_file():
                    write_atomic(path, version.text)
            write_atomic(folder / _STATE, json.dumps(history.state(), indent=2) + "\n")
        except OSError as exc:
            raise StoreError(f"rule base store, {history.name}: {exc.strerror or exc}") from None


def checked_text(text: str, file: str) -> tuple[CheckedRuleBase | None, list[Diagnostic]]:
    """Parse and check a rule base text (the steps of ``hephaestos lint``).

    Returns the checked tree (None when there is any error) and every diagnostic, sorted,
    with its source line.
    """
    tree, diags = parse_rule_base(text, file)
    checked = None
    if tree is not None:
        checked, more = check_diagnostics(tree)
        diags = sorted(set(diags + more))
    found = attach_sources(sorted(diags), texts={file: text})
    return (checked if not found else None), found


_engines: dict[tuple[str, int, str], Engine] = {}
_engines_lock = threading.Lock()


def engine_for(version: RuleVersion, checked: CheckedRuleBase | None = None) -> Engine:
    """The engine of ``version`` in this process, compiled the first time and kept.

    ``checked`` is the version's checked tree when the caller has it; without it the text
    is checked here (a worker process given only the version).

    Raises
    ------
    ValueError
        The text does not check (it did when it was accepted: the language changed since).
    """
    key = (version.name, version.version, version.digest)
    with _engines_lock:  # one compile per version, even when two first requests race
        engine = _engines.get(key)
        if engine is None:
            if checked is None:
                checked, diags = checked_text(version.text, version.source)
                if checked is None:
                    raise ValueError("\n".join(d.format() for d in diags))
            engine = _engines[key] = Engine(checked)
        return engine


def stamp(result: EnhancementResult | None, version: RuleVersion) -> EnhancementResult | None:
    """``result`` naming the service's ``version`` it ran on (``rule_base_activation``); None stays None."""
    if result is None:
        return None
    return result.model_copy(update={"rule_base_activation": version.version})


def answer_json(result: EnhancementResult, version: RuleVersion) -> str:
    """The JSON of ``result`` naming ``version`` (:func:`stamp`), in one pass of pydantic.

    The route's own ``response_model`` path would validate the result again and encode it
    twice.
    """
    return stamp(result, version).model_dump_json()


def answer(text: str, version: RuleVersion) -> Response:
    """The answer of a result's JSON (:func:`answer_json`), naming ``version`` in :data:`VERSION_HEADER` too."""
    return Response(text, media_type="application/json", headers={VERSION_HEADER: version.label})
