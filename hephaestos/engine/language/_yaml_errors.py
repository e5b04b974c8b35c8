"""Where a rule base file's YAML nodes are, and what its structure errors say (for the loader).

:class:`_Source` holds a file's text and maps offsets to line and column;
:func:`_schema_diagnostics` turns pydantic's errors on the validated structure
(:mod:`hephaestos.engine.language.spec`) into diagnostics that point at the
offending key or value, with what was expected and "did you mean".
"""

from __future__ import annotations

import bisect
import re

from collections.abc import Callable
from typing import Any

from pydantic import BaseModel, TypeAdapter, ValidationError
from ruamel.yaml.comments import CommentedMap, CommentedSeq

from hephaestos.engine.language.ast import Location
from hephaestos.engine.language.errors import Diagnostic, did_you_mean
from hephaestos.engine.language.spec import (
    ActionSpec,
    ParameterSpec,
    RelationsSpec,
    RuleBaseSpec,
    RuleSpec,
    StageSpec,
)

_ACTION_WORDS = ("reject", "join", "connect", "confirm")
_RULE_KEYS = tuple(info.alias or name for name, info in RuleSpec.model_fields.items())
_ACTION = TypeAdapter(ActionSpec)


def _action_ok(item: Any) -> bool:
    try:
        _ACTION.validate_python(item)
    except ValidationError:
        return False
    return True
_ACTION_KEYS = ("set_probability", "add_evidence", "reject", "assert_hypothesis", "confirm")
#: What the value of each action key must be, for messages.
_ACTION_VALUES = {"reject": "a reason string", "assert_hypothesis": "a mapping {kind, confidence, refers_to}"}


class _Source:
    """The text of a rule base file, mapping character indices to 1-based locations."""

    def __init__(self, file: str, text: str):
        self.file = file
        self.text = text
        self.starts = [0] + [i + 1 for i, ch in enumerate(text) if ch == "\n"]

    def index(self, line0: int, col0: int) -> int:
        return self.starts[min(line0, len(self.starts) - 1)] + col0

    def loc(self, index: int) -> Location:
        line0 = bisect.bisect_right(self.starts, index) - 1
        return Location(self.file, line0 + 1, index - self.starts[line0] + 1)

    def at(self, pos: tuple[int, int]) -> Location:
        return Location(self.file, pos[0] + 1, pos[1] + 1)

    def locator(self, pos: tuple[int, int], value: str) -> Callable[[int], Location]:
        """Map offsets in the scalar ``value`` (starting at 0-based ``pos``) to file locations.

        The scalar's characters are aligned with the source in lockstep, skipping the
        quote, block indicator, line folds, indentation and escapes the YAML text has and
        the value lacks; so plain, quoted and block scalars all map exactly.
        """
        src, p = self.text, self.index(*pos)
        if p < len(src) and src[p] in "\"'":
            p += 1
        elif p < len(src) and src[p] in "|>":
            p = src.find("\n", p) + 1 or len(src)
        positions = []
        for ch in value:
            q = p
            while q < len(src) and src[q] != ch and (src[q].isspace() or src[q] in "\\\"'"):
                q += 1
            if q < len(src) and src[q] == ch:
                p = q + 1
                positions.append(q)
            else:
                positions.append(p)
        end = (positions[-1] + 1) if positions else p
        return lambda offset: self.loc(positions[offset] if offset < len(positions) else end)


def _plain(node: Any) -> Any:
    """ruamel's round-trip containers and scalar subclasses as plain Python values."""
    if isinstance(node, dict):
        return {str(k) if not isinstance(k, (int, float, bool)) else k: _plain(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_plain(v) for v in node]
    if isinstance(node, bool) or node is None:
        return node
    for kind in (int, float, str):
        if isinstance(node, kind):
            return kind(node)
    return node


# ------------------------------------------------------------ positions
def _child(node: Any, key: Any) -> Any:
    if isinstance(node, dict) and key in node:
        return node[key]
    if isinstance(node, list) and isinstance(key, int) and 0 <= key < len(node):
        return node[key]
    raise KeyError(key)


def _data_path(doc: Any, loc: tuple) -> tuple:
    """The longest prefix of a pydantic error location that exists in the document, as the document's keys.

    pydantic names a key that is not a string (``0.0:``, ``true:``) by its text: such a key is
    found by its text.
    """
    node, path = doc, []
    for key in loc:
        if isinstance(node, dict) and key not in node:
            key = next((k for k in node if str(k) == str(key) and not isinstance(k, str)), key)
        try:
            node = _child(node, key)
        except KeyError:
            break
        path.append(key)
    return tuple(path)


def _pos(doc: Any, path: tuple, at_key: bool) -> tuple[int, int]:
    """0-based (line, col) of the key (``at_key``) or value of ``path``; the document start for ()."""
    node, pos = doc, (0, 0)
    for i, key in enumerate(path):
        last = i == len(path) - 1
        if isinstance(node, CommentedMap):
            pos = node.lc.key(key) if (at_key or not last) else node.lc.value(key)
        elif isinstance(node, CommentedSeq):
            pos = node.lc.item(key)
        node = node[key]
    return pos


# ------------------------------------------------------------ schema errors
def _context(doc: Any, path: tuple) -> tuple[str, type[BaseModel] | None, str | None]:
    """What the mapping at ``path`` is (for messages), its spec model, and the rule id inside it."""
    rule_id = None
    if len(path) >= 4 and path[0] == "stages" and path[2] == "rules":
        raw = _child(_child(_child(doc, "stages"), path[1]), "rules")[path[3]]
        rule_id = raw.get("id") if isinstance(raw, dict) and isinstance(raw.get("id"), str) else None
    if path == ():
        return "the rule base", RuleBaseSpec, None
    if len(path) == 2 and path[0] == "parameters":
        return f"parameter '{path[1]}'", ParameterSpec, None
    if path == ("relations",):
        return "relations", RelationsSpec, None
    if len(path) == 2 and path[0] == "stages":
        stage = _child(_child(doc, "stages"), path[1])
        name = stage.get("name") if isinstance(stage, dict) else None
        return (f"stage '{name}'" if isinstance(name, str) else f"stage {path[1] + 1}"), StageSpec, None
    if len(path) == 4 and path[2] == "rules":
        return ("the rule" if rule_id else f"rule {path[3] + 1} of stage {path[1] + 1}"), RuleSpec, rule_id
    return "'" + ".".join(map(str, path)) + "'", None, rule_id


def _keys(model: type[BaseModel]) -> list[str]:
    return [info.alias or name for name, info in model.model_fields.items()]


def _describe_value(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return f"the number {value}"
    if isinstance(value, str):
        return f"the string '{value}'"
    if isinstance(value, list):
        return "a list" if value else "an empty list"
    return "a mapping"


_EXPECTED = {
    "float_type": "a number",
    "float_parsing": "a number",
    "string_type": "a string",
    "int_type": "an integer",
    "int_parsing": "an integer",
    "int_from_float": "an integer",
    "bool_type": "true or false",
    "bool_parsing": "true or false",
    "list_type": "a list",
    "dict_type": "a mapping",
    "model_type": "a mapping",
    "model_attributes_type": "a mapping",
    "string_too_short": "a non-empty string",
}


def _expected(error: dict) -> str:
    kind = error["type"]
    if kind in _EXPECTED:
        return _EXPECTED[kind]
    if kind == "literal_error":
        return "one of " + error["ctx"]["expected"]
    bounds = {"greater_than_equal": ("ge", ">="), "greater_than": ("gt", ">"), "less_than_equal": ("le", "<="), "less_than": ("lt", "<")}
    if kind in bounds:
        key, op = bounds[kind]
        return f"a number {op} {error['ctx'][key]}"
    if kind == "too_short":
        return f"a list of at least {error['ctx']['min_length']} item(s)"
    return error["msg"].removeprefix("Value error, ")


def _action_problem(item: Any) -> tuple[str, str, bool]:
    """(code, message, at_key) for a ``then`` item that is not a valid action."""
    words = ", ".join(_ACTION_WORDS)
    keys = ", ".join(f"{{{k}: ...}}" for k in _ACTION_KEYS)
    if isinstance(item, str):
        if item in _ACTION_KEYS and item not in _ACTION_WORDS:
            return "E112", f"action '{item}' needs a value: write {{{item}: ...}}", False
        return "E303", f"unknown action '{item}': expected {words} or {keys}{did_you_mean(item, _ACTION_WORDS + _ACTION_KEYS)}", False
    if isinstance(item, dict) and len(item) == 1:
        key, value = next(iter(item.items()))
        if key not in _ACTION_KEYS:
            return "E303", f"unknown action '{key}': expected {words} or {keys}{did_you_mean(str(key), _ACTION_KEYS + _ACTION_WORDS)}", True
        wanted = _ACTION_VALUES.get(key, "a number or an expression string")
        return "E112", f"action '{key}' expects {wanted}, found {_describe_value(value)}", False
    if isinstance(item, dict):
        return "E112", "an action is one key (one action per list item), found " + ", ".join(map(str, item)), False
    return "E112", f"expected an action ({words} or {keys}), found {_describe_value(item)}", False


def _schema_diagnostics(doc: Any, data: Any, errors: list[dict], source: _Source) -> list[Diagnostic]:
    """One diagnostic per offending key or value; union alternatives are merged into one."""
    diags: list[Diagnostic] = []
    groups: dict[tuple, list[dict]] = {}
    for error in errors:
        loc = tuple(error["loc"])
        path = _data_path(data, loc)
        in_then = len(path) >= 6 and path[0] == "stages" and path[4] == "then"
        if in_then and len(loc) > 6:
            groups.setdefault(("action", path[:6]), []).append(error)
        elif error["type"] == "missing":
            groups.setdefault(("missing", path, loc[len(path)]), []).append(error)
        elif error["type"] == "extra_forbidden":
            groups.setdefault(("extra", path), []).append(error)
        elif error["type"] == "invalid_key" or not path:
            groups.setdefault(("badkey", path), []).append(error)
        elif "[key]" in loc:
            groups.setdefault(("key", path), []).append(error)
        else:
            groups.setdefault(("value", path), []).append(error)
    for group, errs in groups.items():
        diags.append(_group_diagnostic(group, errs, doc, data, source))
    return diags


def _group_diagnostic(group: tuple, errs: list[dict], doc: Any, data: Any, source: _Source) -> Diagnostic:
    kind, path = group[0], group[1]
    if kind == "action":
        code, message, at_key = _action_problem(_child_path(data, path))
        what, _, rule_id = _context(data, path[:4])
        if at_key:
            key = next(iter(_child_path(data, path)))
            return Diagnostic.at(source.at(_pos(doc, path + (key,), True)), code, message, rule_id=rule_id)
        return Diagnostic.at(source.at(_pos(doc, path, False)), code, message, rule_id=rule_id)
    if kind == "missing":
        what, _, rule_id = _context(data, path)
        return Diagnostic.at(source.at(_pos(doc, path, True)), "E110", f"missing key '{group[2]}' in {what}", rule_id=rule_id)
    if kind == "extra":
        what, model, rule_id = _context(data, path[:-1])
        allowed = _keys(model) if model else []
        key = str(path[-1])
        expected = f": expected one of {', '.join(allowed)}" if allowed else ""
        message = f"unknown key '{key}' in {what}{expected}{did_you_mean(key, allowed)}"
        if " " in key and _child_path(data, path) is None:
            message += "; a comma ends a value inside {...}: quote text that has a comma"
        return Diagnostic.at(source.at(_pos(doc, path, True)), "E111", message, rule_id=rule_id, length=len(key))
    if kind == "badkey":
        if not path:
            return Diagnostic.at(source.at((0, 0)), "E112", f"the rule base: {errs[0]['msg']}")
        what, _, rule_id = _context(data, path[:-1])
        message = f"key {path[-1]!r} of {what} is not a name: keys are words (quote a key that looks like a number)"
        return Diagnostic.at(source.at(_pos(doc, path, True)), "E112", message, rule_id=rule_id)
    if kind == "key":
        message = f"parameter name '{path[-1]}' is not a name: use letters, digits and _, not starting with a digit"
        return Diagnostic.at(source.at(_pos(doc, path, True)), "E112", message, length=len(str(path[-1])))
    what, _, rule_id = _context(data, path[:-1])
    expected = " or ".join(dict.fromkeys(_expected(e) for e in errs))
    if path[-1] in ("default", "radius", "expected_radius", "confidence", "confirm"):
        expected = expected.replace("a string", "an expression string")
    value = _child_path(data, path)
    message = f"'{path[-1]}' of {what}: expected {expected}, found {_describe_value(value)}"
    if expected == "a string" and isinstance(value, (int, float)) and not isinstance(value, bool):
        # YAML reads 1.0 as a number (and 1.10 as 1.1): quote what was written.
        written = re.match(r"[^\s,}\]#]+", source.text[source.index(*_pos(doc, path, False)):])
        message += f' (quote it: "{written.group() if written else value}")'
    return Diagnostic.at(source.at(_pos(doc, path, False)), "E112", message, rule_id=rule_id)


def _child_path(node: Any, path: tuple) -> Any:
    for key in path:
        node = _child(node, key)
    return node
