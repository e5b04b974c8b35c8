"""YAML fixtures of the domain database: read with locations, written canonically.

A fixture file is a mapping with the keys of :class:`~.models.Fixture`
(``version``, ``workpieces``, ``cameras``, ``poses``, ``lighting``,
``pothole_models``, ``rule_parameter_sets``, ``trajectories``). Every mistake in one is
reported as ``file:line:col: field path: message``, all of them at once,
sorted by line.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import ValidationError
from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.error import YAMLError

from hephaestos.atomic import write_atomic
from hephaestos.domain_db.models import Fixture
from hephaestos.formats.yaml_limits import (
    YamlProblem,
    check_yaml,
    error_position,
    file_too_large,
    located_yaml,
    reader_message,
)

__all__ = [
    "FixtureError",
    "Problem",
    "load_fixture",
    "loads_fixture",
    "dumps_fixture",
    "save_fixture",
    "bundled_fixture",
    "merge_fixtures",
    "BUNDLED_DIR",
    "MAX_FIXTURE_BYTES",
]

MAX_FIXTURE_BYTES = 16 * 2**20
"""Largest fixture file read (bytes); the bundled ones are a few kB, a whole exported database rarely 1 MB."""

BUNDLED_DIR = Path(__file__).with_name("fixtures")
"""Folder of the fixtures shipped with the package."""


@dataclass(frozen=True, order=True)
class Problem:
    """One mistake in a fixture: where it is and what is wrong."""

    file: str
    line: int  # 1-based; 0 when the whole file is meant
    column: int  # 1-based
    field: str
    message: str

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}:{self.column}" if self.line else self.file
        return f"{where}: {self.field}: {self.message}" if self.field else f"{where}: {self.message}"


class FixtureError(ValueError):
    """A fixture could not be read; ``problems`` lists every mistake found."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = sorted(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


def load_fixture(path: str | os.PathLike[str]) -> Fixture:
    """Read and validate the fixture file ``path``.

    Raises
    ------
    FixtureError
        On a YAML syntax error or invalid records; names file, line and field.
    OSError
        When the file cannot be read.
    """
    path = Path(path)
    too_large = file_too_large(path, MAX_FIXTURE_BYTES)
    if too_large is not None:
        raise FixtureError([_limit_problem(str(path), too_large)])
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        problem = Problem(str(path), 0, 0, "", f"not a UTF-8 text file ({exc.reason} at byte {exc.start})")
        raise FixtureError([problem]) from None
    return loads_fixture(text, source=str(path))


def _limit_problem(source: str, problem: YamlProblem) -> Problem:
    return Problem(source, problem.line, problem.column, "", f"YAML: {problem.message}")


def loads_fixture(text: str, *, source: str = "<string>", max_bytes: int = MAX_FIXTURE_BYTES) -> Fixture:
    """Parse and validate fixture YAML ``text``; ``source`` names it in errors.

    A text over ``max_bytes``, nested more than 64 deep, or with anchors, aliases, explicit
    tags, complex or merge keys is refused before anything is built from it
    (:func:`hephaestos.formats.yaml_limits.check_yaml`).
    """
    limit = check_yaml(text, max_bytes=max_bytes)
    if limit is not None:
        raise FixtureError([_limit_problem(source, limit)])
    try:
        tree = located_yaml().load(text)
    except YAMLError as exc:  # syntax, a duplicate key, a bad value, a character YAML does not allow (NUL)
        line, col = error_position(exc, text)
        raise FixtureError([Problem(source, line, col, "", f"YAML: {reader_message(exc)}")]) from None
    if tree is None:
        tree = CommentedMap()
    if not isinstance(tree, CommentedMap):
        message = "a fixture must be a mapping (version, workpieces, cameras, ...)"
        raise FixtureError([Problem(source, 1, 1, "", message)])
    try:
        return Fixture.model_validate(_plain(tree))
    except ValidationError as exc:
        raise FixtureError([_problem(source, tree, err) for err in exc.errors()]) from None


def _plain(node: Any) -> Any:
    # ruamel's round-trip types keep line numbers; pydantic wants plain containers.
    if isinstance(node, dict):
        return {k: _plain(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_plain(v) for v in node]
    return node


def _problem(source: str, tree: CommentedMap, err: dict[str, Any]) -> Problem:
    line, col, path = _locate(tree, err["loc"])
    message = err["msg"]
    if err["type"] == "extra_forbidden":
        message = "unknown field"
    elif err["type"] == "missing":
        message = "required field is missing"
    return Problem(source, line, col, path, message)


def _locate(tree: CommentedMap, loc: tuple[Any, ...]) -> tuple[int, int, str]:
    """Line and column (1-based) of the deepest node of ``loc`` present in ``tree``, and the field path."""
    node: Any = tree
    line, col = 1, 1
    parts: list[str] = []
    for key in loc:
        if isinstance(node, CommentedMap) and key in node:
            line, col = node.lc.key(key)
            line, col = line + 1, col + 1
            parts.append(f".{key}" if parts else str(key))
            node = node[key]
        elif isinstance(node, CommentedSeq) and isinstance(key, int) and 0 <= key < len(node):
            line, col = node.lc.item(key)
            line, col = line + 1, col + 1
            parts.append(f"[{key}]")
            node = node[key]
        elif isinstance(node, CommentedMap) and isinstance(key, str) and not _is_tag(key):
            # A missing or misspelled field: name it, point at its mapping.
            parts.append(f".{key}" if parts else key)
            break
        # Otherwise a pydantic union tag ('PinholeIntrinsics', 'float'): not a field.
    return line, col, "".join(parts)


def _is_tag(key: str) -> bool:
    # pydantic names union members in loc: type names and 'function-after[...]' wrappers.
    return key[:1].isupper() or "[" in key or key in {"bool", "int", "float", "str", "list", "tuple", "dict"}


def dumps_fixture(fixture: Fixture) -> str:
    """The canonical YAML text of ``fixture``: defaults left out, points in flow style."""
    data = fixture.model_dump(mode="json", exclude_defaults=True)
    data = {"version": fixture.version, **data}
    buf = io.StringIO()
    yaml = YAML(typ="rt")
    yaml.width = 120
    yaml.indent(mapping=2, sequence=4, offset=2)
    yaml.dump(_styled(data), buf)
    return buf.getvalue()


def _flat(value: Any) -> bool:
    """A scalar, or a list of scalars (a point): fits on one line."""
    if isinstance(value, list):
        return all(not isinstance(v, (dict, list)) for v in value)
    return not isinstance(value, dict) and not (isinstance(value, str) and len(value) > 40)


def _styled(node: Any) -> Any:
    # Points, polygons, boxes and short records read best on one line each.
    if isinstance(node, dict):
        out = CommentedMap()
        for k, v in node.items():
            out[k] = _styled(v)
        if all(_flat(v) for v in node.values()) and any(isinstance(v, list) for v in node.values()):
            out.fa.set_flow_style()
        return out
    if isinstance(node, list):
        seq = CommentedSeq([_styled(v) for v in node])
        if all(_flat(v) for v in node) and len(node) <= 16:
            seq.fa.set_flow_style()
        return seq
    return node


def save_fixture(fixture: Fixture, path: str | os.PathLike[str]) -> None:
    """Write ``fixture`` to ``path`` whole or not at all."""
    write_atomic(path, dumps_fixture(fixture))


def merge_fixtures(fixtures: list[Fixture]) -> Fixture:
    """One fixture holding the records of all of ``fixtures`` (names must stay unique)."""
    fields = [f for f in Fixture.model_fields if f != "version"]
    return Fixture(**{f: [r for fx in fixtures for r in getattr(fx, f)] for f in fields})


def bundled_fixture() -> Fixture:
    """All fixtures shipped in :data:`BUNDLED_DIR`, merged."""
    files = sorted(BUNDLED_DIR.glob("*.yaml"))
    problems: list[Problem] = []
    fixtures = []
    for f in files:
        try:
            fixtures.append(load_fixture(f))
        except FixtureError as exc:
            problems.extend(exc.problems)
    if problems:
        raise FixtureError(problems)
    return merge_fixtures(fixtures)
