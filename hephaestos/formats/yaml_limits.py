"""YAML that people write, read within limits: size, nesting, and none of YAML's costly corners.

Rule bases and domain-database fixtures are YAML written by people and, through
the service, sent by anyone. ruamel.yaml reads the whole of YAML, some of whose
features cost time and memory out of all proportion to the text: a 700-byte
"billion laughs" of anchors and aliases expands to gigabytes, a few dozen
nested complex keys (``? ? ? ...``) take seconds each, a list nested 2,000 deep
ends in Python's recursion limit, and explicit tags (``!!int x``, ``!!set``,
``!custom``) and merge keys (``<<:``) construct values the schemas never
expect. None of these has a use in a rule base or a fixture, so
:func:`check_yaml` refuses them from the parser's events, before anything is
built, each with its line and column; :func:`located_yaml` is a round-trip
reader whose construction errors (a date like ``2001-13-45``, an integer of
5,000 digits) carry the place of the value instead of escaping as a plain
``ValueError``.

The consumers turn a :class:`YamlProblem` into their own errors (the rule
language's E-codes, a fixture's ``Problem``).

Examples
--------
>>> check_yaml("a: &x [1, 2]\\nb: *x\\n", max_bytes=1000)
YamlProblem(kind='alias', line=1, column=4, message='anchors and aliases (&x, *x) are not allowed: write the value out')
>>> check_yaml("[" * 100 + "]" * 100, max_bytes=1000).kind
'depth'
>>> check_yaml("name: plain\\nlist: [1, 2]\\n", max_bytes=1000) is None
True
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.constructor import ConstructorError, RoundTripConstructor
from ruamel.yaml.error import MarkedYAMLError, YAMLError
from ruamel.yaml.events import (
    AliasEvent,
    CollectionEndEvent,
    MappingStartEvent,
    NodeEvent,
    ScalarEvent,
    SequenceStartEvent,
)

__all__ = ["MAX_DEPTH", "YamlProblem", "check_yaml", "file_too_large", "located_yaml", "error_position", "reader_message"]

#: Deepest nesting of lists and mappings accepted; the bundled files nest 6 deep at most.
MAX_DEPTH = 64


@dataclass(frozen=True)
class YamlProblem:
    """A limit a YAML text passes: ``kind`` (size, depth, alias, tag, complex-key, merge-key), where, and why."""

    kind: str
    line: int  # 1-based
    column: int  # 1-based
    message: str


def file_too_large(path: str | os.PathLike[str], max_bytes: int) -> YamlProblem | None:
    """A size problem when the file at ``path`` is larger than ``max_bytes`` (so it is not read at all)."""
    try:
        size = os.stat(path).st_size
    except OSError:
        return None  # reading it will say why
    return _size_problem(size, max_bytes)


def _size_problem(size: int, max_bytes: int) -> YamlProblem | None:
    if size <= max_bytes:
        return None
    return YamlProblem("size", 1, 1, f"the file is {size} bytes, more than the {max_bytes} bytes accepted")


# A quoted scalar or a comment on one line (skipped whole), or a bracket of a flow collection.
_FLOW_TOKEN = re.compile(r"\"(?:[^\"\\\n]|\\.)*\"|'[^'\n]*'|(?:^|(?<=\s))#[^\n]*|[\[\]{}]", re.M)


def _flow_depth_problem(text: str, max_depth: int) -> YamlProblem | None:
    """Flow brackets nested deeper than ``max_depth``, found without the parser.

    ruamel's scanner looks up to 1,024 characters ahead over unclosed brackets at a cost that
    grows with their number (seconds for a line of ``[``), so deep flow nesting is refused from
    the text first; the event check of :func:`check_yaml` stays the exact one.
    """
    if "[" not in text and "{" not in text:
        return None
    depth = 0
    for match in _FLOW_TOKEN.finditer(text):
        bracket = match.group()
        if bracket in "[{":
            depth += 1
            if depth > max_depth:
                return _depth_problem(text, match.start(), max_depth)
        elif bracket in "]}":
            depth = max(0, depth - 1)
    return None


def _depth_problem(text: str, index: int, max_depth: int) -> YamlProblem:
    line, column = _line_column(text, index)
    return YamlProblem("depth", line, column, f"lists and mappings nested more than {max_depth} deep")


def _line_column(text: str, index: int) -> tuple[int, int]:
    """1-based line and column of character ``index`` of ``text``."""
    line = text.count("\n", 0, index) + 1
    return line, index - (text.rfind("\n", 0, index) + 1) + 1


def check_yaml(text: str, *, max_bytes: int, max_depth: int = MAX_DEPTH) -> YamlProblem | None:
    """The first limit ``text`` passes, or None.

    Parameters
    ----------
    text : str
        The YAML text.
    max_bytes : int
        Largest text accepted (its UTF-8 size).
    max_depth : int, optional
        Deepest nesting of lists and mappings accepted.

    Returns
    -------
    YamlProblem or None
        Refused: a text over ``max_bytes``; nesting deeper than ``max_depth``; an anchor or an
        alias; an explicit tag; a list, mapping or null used as a mapping key; a merge key ``<<``.
        A syntax error is not a problem here: the reader reports it, with its own words.
    """
    size = len(text) if len(text) > max_bytes else len(text.encode("utf-8", "surrogatepass"))
    problem = _size_problem(size, max_bytes) or _flow_depth_problem(text, max_depth)
    if problem is not None:
        return problem
    try:
        return _event_problem(YAML(typ="rt").parse(text), max_depth)
    except YAMLError:
        return None


def _event_problem(events, max_depth: int) -> YamlProblem | None:
    # One entry per open collection: for a mapping, whether its next node is a key.
    stack: list[list[bool] | None] = []
    for event in events:
        if isinstance(event, CollectionEndEvent):
            stack.pop()
            continue
        if not isinstance(event, NodeEvent):
            continue
        line, column = event.start_mark.line + 1, event.start_mark.column + 1
        is_key = bool(stack) and stack[-1] is not None and stack[-1][0]
        if stack and stack[-1] is not None:
            stack[-1][0] = not stack[-1][0]
        if isinstance(event, AliasEvent) or event.anchor is not None:
            name = event.anchor
            message = f"anchors and aliases (&{name}, *{name}) are not allowed: write the value out"
            return YamlProblem("alias", line, column, message)
        tag = getattr(event, "tag", None)
        if tag is not None:
            return YamlProblem("tag", line, column, f"explicit tags ({_short_tag(tag)}) are not allowed: "
                                                    "write a plain value (quote text)")
        if is_key and isinstance(event, (MappingStartEvent, SequenceStartEvent)):
            return YamlProblem("complex-key", line, column,
                               "a list or mapping as a mapping key is not allowed: keys are names")
        if is_key and isinstance(event, ScalarEvent) and event.value == "<<" and event.style is None:
            return YamlProblem("merge-key", line, column, "merge keys (<<) are not allowed: write the keys out")
        if is_key and isinstance(event, ScalarEvent) and event.style is None and event.value in _NULLS:
            return YamlProblem("complex-key", line, column, "an empty (null) mapping key is not allowed: keys are names")
        if isinstance(event, (MappingStartEvent, SequenceStartEvent)):
            stack.append([True] if isinstance(event, MappingStartEvent) else None)
            if len(stack) > max_depth:
                return YamlProblem("depth", line, column, f"lists and mappings nested more than {max_depth} deep")
    return None


# The plain scalars YAML reads as null.
_NULLS = frozenset({"", "~", "null", "Null", "NULL"})


def _short_tag(tag: Any) -> str:
    text = str(getattr(tag, "value", tag))
    return "!!" + text[len("tag:yaml.org,2002:"):] if text.startswith("tag:yaml.org,2002:") else text


class _LocatedConstructor(RoundTripConstructor):
    """The round-trip constructor, its errors on a value (ValueError, IndexError, ...) raised with the value's place."""

    def construct_object(self, node: Any, deep: bool = False) -> Any:
        try:
            return super().construct_object(node, deep)
        except YAMLError:
            raise
        except (ArithmeticError, LookupError, TypeError, ValueError) as exc:
            raise ConstructorError(None, None, f"cannot read the value {node.value!r}: {exc}"
                                   if isinstance(node.value, str) else f"cannot read the value: {exc}",
                                   node.start_mark) from None


def located_yaml() -> YAML:
    """A round-trip reader (line and column of every node) whose construction errors are located.

    Examples
    --------
    >>> try:
    ...     located_yaml().load("a: 1\\nb: 2001-13-45\\n")
    ... except MarkedYAMLError as err:
    ...     print(err.problem_mark.line + 1, err.problem)
    2 cannot read the value '2001-13-45': month must be in 1..12
    """
    yaml = YAML(typ="rt")
    yaml.Constructor = _LocatedConstructor
    return yaml


def error_position(exc: YAMLError, text: str) -> tuple[int, int]:
    """1-based (line, column) of a ruamel error; (1, 1) when it has none.

    A ``MarkedYAMLError`` has marks; a ``ReaderError`` (a character YAML does not allow, such
    as NUL) has the character's index in the text.
    """
    if isinstance(exc, MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        return (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
    position = getattr(exc, "position", None)
    if isinstance(position, int) and 0 <= position <= len(text):
        return _line_column(text, position)
    return 1, 1


def reader_message(exc: YAMLError) -> str:
    """A ruamel error without its ``in "<unicode string>", position N`` trailer, on one line."""
    if isinstance(exc, MarkedYAMLError):
        return (exc.problem or exc.context or "invalid YAML").replace("\n", " ")
    reason = getattr(exc, "reason", None)
    character = getattr(exc, "character", None)
    if reason is not None and isinstance(character, int):
        return f"character #x{character:04x} is not allowed in YAML ({reason})"
    return str(exc).split("\n")[0]
