"""The rule bases a service offers: read and checked at start, replaced live, compiled once per version.

A :class:`RuleCatalogue` maps rule base names (the ``name:`` of each file) to
their active version's checked tree. The files given at start are version 1 of
their name (or the number the store already gave that text); :meth:`replace`
and :meth:`restore` activate another version (:mod:`~.live_rules`). A request
takes a :class:`Lease` at its start, the active version and its
:class:`~hephaestos.engine.api.Engine`, and runs on it to the end. Each
version's engine is compiled the first time it is leased and kept, because
durable_rules can never drop a ruleset it registered (docs/engine.md, "How
durable_rules is used"): an engine built per request would grow the process
without end. A file with load-time errors is listed with its diagnostics and
cannot be run. No answer names an absolute path: a file is named by its name.
"""

from __future__ import annotations

import contextlib
import copy
import logging
import math
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from ruamel.yaml import YAML, YAMLError

from hephaestos.engine import Engine
from hephaestos.engine.kinds import KindError, check_kind, rule_base_kind
from hephaestos.engine.language import CheckedRuleBase, Diagnostic, EvaluationError, check_diagnostics, evaluate
from hephaestos.engine.language.errors import did_you_mean
from hephaestos.engine.language.loader import attach_sources, parse_rule_base
from hephaestos.app.service.errors import ServiceError, diagnostic_model
from hephaestos.app.service.live_rules import (
    NAME_PATTERN, RuleStore, RuleVersion, StoreError, VersionHistory, checked_text, engine_for, text_digest,
)
from hephaestos.app.service.schemas import ParameterInfo, RuleBaseInfo
from hephaestos.models import SceneContext

__all__ = ["RuleCatalogue", "Lease", "Activation", "rule_files"]

_log = logging.getLogger("hephaestos.service")


def rule_files(sources: str | Path | Sequence[str | Path]) -> list[Path]:
    """The rule base files of ``sources``: files as given, a directory standing for its ``*.yaml``.

    Raises
    ------
    ValueError
        A source does not exist, or the sources hold no rule base file.
    """
    items = [sources] if isinstance(sources, (str, Path)) else list(sources)
    files: list[Path] = []
    for item in map(Path, items):
        if item.is_dir():
            files.extend(sorted(item.glob("*.yaml")))
        elif item.is_file():
            files.append(item)
        else:
            raise ValueError(f"{item}: no such rule base file or folder")
    if not files:
        raise ValueError(f"{', '.join(map(str, items)) or 'rules'}: no rule base (*.yaml) files")
    return files


@dataclass(frozen=True)
class _Entry:
    info: RuleBaseInfo
    checked: CheckedRuleBase | None
    version: RuleVersion | None = None


@dataclass(frozen=True)
class Lease:
    """The version of a rule base one request runs on: taken at the request's start.

    Its engine is compiled where it is first used, in this process or in an engine process
    (:mod:`~hephaestos.app.service.engine_processes`), which is sent the version alone.
    """

    version: RuleVersion
    checked: CheckedRuleBase | None = None

    @property
    def engine(self) -> Engine:
        """The version's engine in this process (compiled the first time and kept)."""
        return engine_for(self.version, self.checked)

    def __reduce__(self):  # the checked tree stays behind: the text is checked again where it is needed
        return Lease, (self.version,)


@dataclass(frozen=True)
class Activation:
    """What :meth:`RuleCatalogue.replace` or :meth:`RuleCatalogue.restore` did.

    ``previous`` is the version that was active before (None: the name is new); ``created``
    whether a new version number was given; ``unchanged`` whether the version was active already.
    """

    version: RuleVersion
    kind: str
    previous: int | None
    created: bool
    unchanged: bool


def _written_defaults(text: str) -> dict[str, object]:
    """Each parameter's ``default`` exactly as the text writes it (the tree keeps parsed expressions)."""
    try:
        doc = YAML(typ="safe").load(text)
    except YAMLError:
        return {}
    parameters = doc.get("parameters") if isinstance(doc, dict) else None
    if not isinstance(parameters, dict):
        return {}
    return {name: spec.get("default") for name, spec in parameters.items() if isinstance(spec, dict)}


def _empty_scene_values(checked: CheckedRuleBase) -> dict[str, float | None]:
    """Each default's value with no scene known; None where it reads the scene (or a parameter that does)."""
    env: dict[str, object] = {f"scene.{k}": v for k, v in SceneContext().model_dump().items()}
    values: dict[str, float | None] = {}
    for name in checked.parameter_order:
        try:
            value = float(evaluate(checked.rule_base.parameter(name).default, {**env, **values}))
        except (EvaluationError, TypeError, ValueError):
            value = math.nan
        values[name] = value
    return {k: (None if math.isnan(v) else v) for k, v in values.items()}


def _info(text: str, checked: CheckedRuleBase, version: RuleVersion | None) -> RuleBaseInfo:
    rb = checked.rule_base
    written = _written_defaults(text)
    values = _empty_scene_values(checked)
    parameters = [
        ParameterInfo(name=p.name, default=written.get(p.name, ""), value=values[p.name], unit=p.unit, doc=p.doc)
        for p in rb.parameters
    ]
    return RuleBaseInfo(name=rb.name, version=rb.version, description=rb.description, source=rb.source,
                        stages=[s.name for s in rb.stages], parameters=parameters, kind=rule_base_kind(rb),
                        active_version=version.version if version is not None else None)


def _entry(text: str | None, source: str, stem: str, version: RuleVersion | None = None,
           unreadable: str = "") -> _Entry:
    """Check one text (the steps of ``hephaestos lint``), keeping every diagnostic."""
    if text is None:
        tree, diags = None, [Diagnostic(source, 1, 1, "E102", f"cannot read the rule base file: {unreadable}")]
    else:
        tree, diags = parse_rule_base(text, source)
    checked = None
    if tree is not None:
        checked, more = check_diagnostics(tree)
        diags = sorted(set(diags + more))
    if tree is not None and checked is not None and not diags:
        return _Entry(_info(text, checked, version), checked, version)
    info = RuleBaseInfo(
        name=(tree.name if tree is not None else "") or stem, version=tree.version if tree is not None else "",
        source=source, description=tree.description if tree is not None else "",
        diagnostics=[diagnostic_model(d) for d in attach_sources(diags, texts={source: text or ""})],
    )
    return _Entry(info, None)


def _read(path: Path) -> tuple[_Entry, str | None]:
    """The entry of a start file (named by its file name in every answer) and its text."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        return _entry(None, path.name, path.stem, unreadable=str(err)), None
    return _entry(text, path.name, path.stem), text


class RuleCatalogue:
    """The rule bases of some files and of a store, by name; the active version of each; one engine per version.

    Parameters
    ----------
    sources : path or sequence of paths
        Rule base files, or folders standing for their ``*.yaml`` files.
    store : path, optional
        The folder that keeps the versions accepted by :meth:`replace` (:class:`~.live_rules.RuleStore`)
        across restarts and between the worker processes of one service; read now if it exists,
        created by the first write. None: versions live in this process's memory only.

    Raises
    ------
    ValueError
        A source is missing, there is no file, two files give the same ``name``, or the store
        cannot be read.
    """

    def __init__(self, sources: str | Path | Sequence[str | Path], *, store: str | Path | None = None):
        self._store = RuleStore(store) if store is not None else None
        self._entries: dict[str, _Entry] = {}
        self._histories: dict[str, VersionHistory] = {}
        self._seen: dict[str, tuple | None] = {}  # the store state of each name this process acts on
        self._write = threading.Lock()  # one change of versions at a time; leases never wait for it
        paths: dict[str, Path] = {}
        for path in rule_files(sources):
            entry, text = _read(path)
            name = entry.info.name
            if name in self._entries:
                raise ValueError(f"{path}: rule base name '{name}' is taken by {paths[name]}")
            self._entries[name], paths[name] = entry, path
            if entry.checked is not None:
                self._start(name, text, entry)
        for name in self._store.names() if self._store is not None else []:
            if name not in self._histories:
                self._start(name, None, None)

    def _locked(self):
        """The store's lock across processes (nothing to hold without a store)."""
        return self._store.locked() if self._store is not None else contextlib.nullcontext()

    def _start(self, name: str, text: str | None, entry: _Entry | None) -> None:
        """The history of ``name``: the store's, with the start file's text as one of its versions."""
        stored = self._store is not None and self._store.holds(name)
        try:
            with self._locked() if stored else contextlib.nullcontext():
                history = self._store.history(name) if stored else VersionHistory(name)
                file_version = None
                if text is not None:
                    file_version = history.with_digest(text_digest(text))
                    if file_version is None:  # a new file under a stored name is kept as a version too
                        file_version = history.add(text, "file", entry.info.version, source=entry.info.source)
                        if stored:
                            self._store.save(history)
                    if history.active is None:
                        history.activate(file_version.version)
                    self._entries[name] = _Entry(_info(text, entry.checked, file_version), entry.checked,
                                                 file_version)
        except StoreError as exc:
            raise ValueError(str(exc)) from None
        self._seen[name] = self._store.signature(name) if stored else None
        active = self._active_entry(history)
        if active is not None:
            self._entries[name] = active
        elif file_version is not None:  # the stored active version no longer checks: the file's runs
            history.activate(file_version.version)
        self._histories[name] = history

    def _active_entry(self, history: VersionHistory) -> _Entry | None:
        """The entry of the active version of ``history`` (the current one when it is that version already)."""
        active = history.versions.get(history.active) if history.active is not None else None
        current = self._entries.get(history.name)
        if active is None or (current is not None and current.version == active):
            return current if active is not None else None
        entry = _entry(active.text, active.source, history.name, active)
        if entry.checked is None:  # it checked when it was accepted: the language changed since
            _log.warning("rule base %s version %d no longer checks; it is not activated", history.name,
                         active.version)
            return None
        return entry

    def _sync(self, name: str) -> None:
        """Activate what the store says is active for ``name`` when another process changed it."""
        if self._store is None:
            return
        seen = self._store.signature(name)
        if seen is None or seen == self._seen.get(name):
            return
        with self._write:
            if seen == self._seen.get(name):
                return
            try:
                history = self._store.history(name)
            except StoreError as exc:
                _log.warning("%s; the versions this process has stay", exc)
                return
            entry = self._active_entry(history)
            if entry is not None:
                self._histories[name], self._entries[name] = history, entry
            self._seen[name] = seen

    def _sync_all(self) -> None:
        for name in set(self._store.names() if self._store is not None else ()) | set(self._entries):
            self._sync(name)

    def names(self) -> list[str]:
        """Names of the rule bases that loaded without error, sorted."""
        self._sync_all()
        return sorted(n for n, e in self._entries.items() if e.checked is not None)

    def infos(self) -> list[RuleBaseInfo]:
        """Every rule base, those with errors included, sorted by name."""
        self._sync_all()
        return [self._entries[n].info for n in sorted(self._entries)]

    def info(self, name: str, *, field: str = "path.name") -> RuleBaseInfo:
        """The rule base ``name``; ServiceError S101 (404) naming ``field`` when there is none."""
        return self._entry(name, field).info

    def lease(self, name: str, *, field: str = "body.rules", kind: str | tuple[str, ...] | None = None,
              where: str = "this route") -> Lease:
        """The active version of rule base ``name`` and its engine (compiled on first use and kept).

        ``kind``: the kind (or kinds) of rule base the caller runs (:mod:`hephaestos.engine.kinds`).

        Raises
        ------
        ServiceError
            S101 (404) for an unknown name; 422 with the file's diagnostics for a rule base with
            errors; S107 (422) for a rule base of another kind than ``kind``.
        """
        entry = self._entry(name, field)  # one read of the map: a replacement later does not change it
        if entry.checked is None:
            raise ServiceError.of_diagnostics(
                422, f"rule base '{name}' ({entry.info.source}) has errors and cannot be run", entry.info.diagnostics
            )
        if kind is not None:
            try:
                check_kind(entry.checked.rule_base, kind, where=where)
            except KindError as exc:
                raise ServiceError.at_field(422, "S107", str(exc), field) from None
        return Lease(entry.version, entry.checked)

    def engine(self, name: str, *, field: str = "body.rules") -> Engine:
        """The engine of the active version of rule base ``name`` (:meth:`lease`)."""
        return self.lease(name, field=field).engine

    def versions(self, name: str, *, field: str = "path.name") -> tuple[list[RuleVersion], int | None]:
        """Every version of ``name``, oldest first, and the active one's number; S101 (404) for an unknown name."""
        self._entry(name, field)
        history = self._histories.get(name, VersionHistory(name))
        return [history.versions[k] for k in sorted(history.versions)], history.active

    def replace(self, name: str, text: str) -> Activation:
        """Check ``text`` and make it the active version of ``name`` (a new name is added).

        A text that does not check never replaces the active version. A text equal to a kept
        version activates that version again.

        Raises
        ------
        ServiceError
            S100 for a name the store cannot hold; 422 with every diagnostic of a text that does not
            check; S108 when the text's ``name:`` is another; S107 when it is of another kind than the
            active version; S300 when it does not compile; S111 when the store cannot be written.
        """
        if not NAME_PATTERN.fullmatch(name):
            raise ServiceError.at_field(422, "S100", f"rule base name '{name}' is not 1-64 letters, digits, "
                                        "'_', '.' or '-' (starting with a letter or digit)", "path.name")
        file = f"{name}.yaml"
        checked, diags = checked_text(text, file)
        self._sync(name)
        current = self._entries.get(name)
        kept = (f"; version {current.version.version} stays active" if current is not None and current.version
                else "")
        if checked is None:
            message = f"{diags[0]}" + (f" (and {len(diags) - 1} more)" if len(diags) > 1 else "") + kept
            raise ServiceError.of_diagnostics(422, message, [diagnostic_model(d) for d in diags])
        if checked.rule_base.name != name:
            message = f"{file}: the text names rule base '{checked.rule_base.name}', not '{name}'{kept}"
            raise ServiceError.at_field(422, "S108", message, "path.name")
        if current is not None and current.checked is not None:
            try:
                check_kind(checked.rule_base, rule_base_kind(current.checked.rule_base), where=f"'{name}'")
            except KindError as exc:
                raise ServiceError.at_field(422, "S107", f"{exc}{kept}", "body") from None
        with self._changing(name) as history:
            version = history.with_digest(text_digest(text))
            created = version is None
            if created:
                version = history.add(text, "upload", checked.rule_base.version)
            return self._activate(history, version, created=created)

    def restore(self, name: str, number: int | None = None) -> Activation:
        """Activate version ``number`` of ``name`` again; None: the version active before the current one.

        Raises
        ------
        ServiceError
            S101 (404) for an unknown name; S110 (404) for an unknown version, (409) when there is no
            earlier version; 422 when the version no longer checks; S111 when the store cannot be written.
        """
        self._entry(name, "path.name")
        with self._changing(name) as history:
            target = number if number is not None else history.restore_target()
            if target is None:
                raise ServiceError.at_field(409, "S110", f"rule base '{name}' has no earlier version to restore",
                                            "query.version")
            if target not in history.versions:
                known = ", ".join(map(str, sorted(history.versions))) or "none"
                raise ServiceError.at_field(404, "S110", f"rule base '{name}' has no version {target} (known: {known})",
                                            "query.version")
            return self._activate(history, history.versions[target], created=False)

    @contextlib.contextmanager
    def _changing(self, name: str) -> Iterator[VersionHistory]:
        """A copy of the versions of ``name`` as the store has them now, to change while holding both locks."""
        try:
            with self._write, self._locked():
                if self._store is not None and self._store.holds(name):
                    history = self._store.history(name)  # another worker process may have added versions
                else:
                    history = copy.deepcopy(self._histories.get(name, VersionHistory(name)))
                yield history
        except StoreError as exc:
            raise ServiceError.at_field(503, "S111", f"{exc}; nothing was activated", "body") from None

    def _activate(self, history: VersionHistory, version: RuleVersion, *, created: bool) -> Activation:
        """Compile ``version``, keep it in the store, then make it active (the caller holds the locks)."""
        name, previous = history.name, history.active
        current = self._entries.get(name)
        if previous == version.version and current is not None and current.version == version:
            return Activation(version, current.info.kind or "", previous, False, True)
        entry = _entry(version.text, version.source, name, version)
        if entry.checked is None:
            raise ServiceError.of_diagnostics(422, f"version {version.version} of rule base '{name}' no longer "
                                              "checks", entry.info.diagnostics)
        try:
            engine_for(version, entry.checked)
        except Exception as exc:  # durable_rules refused to build the rulesets
            raise ServiceError.at_field(422, "S300", f"rule base '{name}' does not compile: {exc}", "body") from None
        history.activate(version.version)
        if self._store is not None:
            self._store.save(history)
            self._seen[name] = self._store.signature(name)
        self._histories[name] = history
        self._entries[name] = entry  # one assignment: a lease sees the old entry or the new one, whole
        return Activation(version, entry.info.kind or "", previous, created, False)

    def _entry(self, name: str, field: str) -> _Entry:
        self._sync(name)
        entries = self._entries
        if name not in entries:
            hint = did_you_mean(name, entries)
            known = ", ".join(sorted(entries))
            raise ServiceError.at_field(404, "S101", f"unknown rule base '{name}'{hint} (known: {known})", field)
        return entries[name]

    def __iter__(self) -> Iterator[str]:
        return iter(sorted(self._entries))

    def __contains__(self, name: object) -> bool:
        return name in self._entries
