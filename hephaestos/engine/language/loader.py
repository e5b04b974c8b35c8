"""Read a rule base file: YAML with positions -> validated structure -> syntax tree.

ruamel.yaml's round-trip loader keeps the line and column of every key and
value; pydantic (:mod:`hephaestos.engine.language.spec`) validates the
structure and each of its errors is mapped back to the offending key or value;
expressions are parsed with their offsets mapped into the file, so a syntax
error in ``when: 20 <= length <= `` points at the column in the file. Every
error found is collected: the loader reads on past a bad rule so that one run
reports them all.
"""

from __future__ import annotations

import bisect
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pydantic import BaseModel, TypeAdapter, ValidationError
from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.constructor import DuplicateKeyError
from ruamel.yaml.error import MarkedYAMLError, YAMLError

from hephaestos.engine.language.ast import (
    Action,
    Bool,
    Expr,
    HypothesisArgument,
    Location,
    Number,
    Parameter,
    Rule,
    RuleBase,
    Stage,
)
from hephaestos.engine.language.errors import Diagnostic, did_you_mean
from hephaestos.engine.language.expressions import ExpressionSyntaxError, parse_expression
from hephaestos.engine.language.spec import (
    ActionSpec,
    AddEvidenceSpec,
    AssertHypothesisSpec,
    ConfirmSpec,
    ParameterSpec,
    RejectSpec,
    RelationsSpec,
    RuleBaseSpec,
    RuleSpec,
    SetProbabilitySpec,
    StageSpec,
)

__all__ = ["read_rule_base", "parse_rule_base", "attach_sources"]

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
    """The longest prefix of a pydantic error location that exists in the document."""
    node, path = doc, []
    for key in loc:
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


# ------------------------------------------------------------ building the tree
class _Builder:
    """Builds the syntax tree from the parts of the document that validate, collecting errors."""

    def __init__(self, doc: CommentedMap, source: _Source):
        self.doc = doc
        self.source = source
        self.diags: list[Diagnostic] = []
        self.order = 0

    def expr(
        self, node: CommentedMap, key: str, unit: str | None = None, rule_id: str | None = None, condition: bool = False
    ) -> Expr:
        """The expression at ``node[key]``: a YAML number or boolean, or a parsed string.

        After a syntax error, a stand-in of the expected kind (``condition``: true, else 0)
        is returned, so that checking the rest goes on without a cascade of errors.
        """
        value = node[key]
        pos = node.lc.value(key)
        if isinstance(value, bool):
            return Bool(value, loc=self.source.at(pos))
        if isinstance(value, (int, float)):
            return Number(float(value), unit, loc=self.source.at(pos))
        try:
            return parse_expression(str(value), self.source.locator(pos, str(value)))
        except ExpressionSyntaxError as err:
            self.diags.append(Diagnostic.at(err.loc, "E200", err.message, rule_id=rule_id, length=err.length))
            stand_in = Bool(True, loc=self.source.at(pos)) if condition else Number(0.0, unit, loc=self.source.at(pos))
            return stand_in

    def parameters(self) -> tuple[Parameter, ...]:
        raw = self.doc.get("parameters")
        if not isinstance(raw, CommentedMap):
            return ()
        out = []
        for name, node in raw.items():
            loc = self.source.at(raw.lc.key(name))
            try:
                # unknown keys are reported by the whole-document validation; check the rest.
                known = {k: v for k, v in _plain(node).items() if k in ParameterSpec.model_fields} if isinstance(node, dict) else node
                spec = ParameterSpec.model_validate(known)
            except ValidationError:
                out.append(Parameter(str(name), Number(0.0), None, "", loc=loc))
                continue
            out.append(Parameter(str(name), self.expr(node, "default", spec.unit), spec.unit, spec.doc, loc=loc))
        return tuple(out)

    def relations_radius(self, key: str) -> Expr | None:
        """The expression of ``relations.<key>`` (``radius`` or ``expected_radius``, px), if given and valid."""
        raw = self.doc.get("relations")
        if not isinstance(raw, CommentedMap) or key not in raw:
            return None
        try:
            RelationsSpec.model_validate(_plain(raw))
        except ValidationError:
            return None
        return self.expr(raw, key, "px")

    def stages(self) -> tuple[Stage, ...]:
        raw = self.doc.get("stages")
        if not isinstance(raw, CommentedSeq):
            return ()
        self.duplicate_ids(raw)
        return tuple(self.stage(raw, i) for i in range(len(raw)))

    def duplicate_ids(self, stages: CommentedSeq) -> None:
        """Duplicate rule ids, also among rules that fail validation (the checker sees valid ones only)."""
        first: dict[str, Location] = {}
        for stage in stages:
            rules = stage.get("rules") if isinstance(stage, CommentedMap) else None
            for j, rule in enumerate(rules if isinstance(rules, CommentedSeq) else []):
                rule_id = rule.get("id") if isinstance(rule, CommentedMap) else None
                if not isinstance(rule_id, str):
                    continue
                loc = self.source.at(rules.lc.item(j))
                if rule_id in first:
                    message = f"duplicate rule id '{rule_id}' (first at line {first[rule_id].line})"
                    self.diags.append(Diagnostic.at(loc, "E500", message, rule_id=rule_id))
                first.setdefault(rule_id, loc)

    def stage(self, seq: CommentedSeq, i: int) -> Stage:
        node = seq[i]
        loc = self.source.at(seq.lc.item(i))
        if not isinstance(node, CommentedMap):
            return Stage(f"<stage {i + 1}>", "", (), 1, loc=loc)
        name = node.get("name") if isinstance(node.get("name"), str) else f"<stage {i + 1}>"
        description = node.get("description") if isinstance(node.get("description"), str) else ""
        repeat = node.get("repeat", 1)
        repeat = repeat if isinstance(repeat, int) and not isinstance(repeat, bool) and repeat >= 1 else 1
        rules_node = node.get("rules")
        rules: list[Rule] = []
        if isinstance(rules_node, CommentedSeq):
            for j in range(len(rules_node)):
                rule = self.rule(rules_node, j)
                if rule is not None:
                    rules.append(rule)
        return Stage(name, description, tuple(rules), int(repeat), loc=loc)

    def rule(self, seq: CommentedSeq, j: int) -> Rule | None:
        node = seq[j]
        order = self.order
        self.order += 1
        if not isinstance(node, CommentedMap):
            return None  # reported by the whole-document validation
        spec, kept = self.salvage(_plain(node))
        if spec is None:
            if isinstance(node.get("when"), str):  # a syntax error in it is still worth reporting
                rule_id = node.get("id") if isinstance(node.get("id"), str) else None
                self.expr(node, "when", rule_id=rule_id, condition=True)
            return None
        when = None if spec.when is None else self.expr(node, "when", rule_id=spec.id, condition=True)
        then = tuple(self.action(node["then"], k, item, spec.id) for k, item in zip(kept, spec.then))
        loc = self.source.at(seq.lc.item(j))
        return Rule(spec.id, spec.description, spec.salience, order, spec.target, when, then, loc=loc)

    @staticmethod
    def salvage(data: dict) -> tuple[RuleSpec | None, list[int]]:
        """The rule, or what validates of it: bad keys and bad actions dropped, so that the rest is checked.

        Returns the spec and the indices of the ``then`` items it kept. A rule with bad parts is
        never returned to the user (its errors are reported); this only lets the checker see
        its condition and good actions in the same run.
        """
        items = data.get("then") if isinstance(data.get("then"), list) else []
        kept = [k for k, item in enumerate(items) if _action_ok(item)]
        fixed = {k: v for k, v in data.items() if k in _RULE_KEYS}
        # a stand-in keeps `then` valid when no action is; only the kept items become actions.
        fixed["then"] = [items[k] for k in kept] or ["reject"]
        for _ in range(len(_RULE_KEYS)):
            try:
                return RuleSpec.model_validate(fixed), kept
            except ValidationError as err:
                bad = {e["loc"][0] for e in err.errors() if e["loc"]}
                if not bad or bad & {"for", "id", "then"}:
                    return None, []
                for key in bad:
                    fixed.pop(key, None)
        return None, []

    def action(self, seq: CommentedSeq, k: int, item: Any, rule_id: str) -> Action:
        loc = self.source.at(seq.lc.item(k))
        if isinstance(item, str):
            return Action(item, None, loc=loc)
        if isinstance(item, RejectSpec):
            return Action("reject", item.reject, loc=loc)
        if isinstance(item, AssertHypothesisSpec):
            node = seq[k]["assert_hypothesis"]
            spec = item.assert_hypothesis
            confidence = self.expr(node, "confidence", rule_id=rule_id)
            argument = HypothesisArgument(spec.kind, confidence, spec.refers_to or "", loc=loc)
            return Action("assert_hypothesis", argument, loc=loc)
        if isinstance(item, ConfirmSpec):
            return Action("confirm", self.expr(seq[k], "confirm", rule_id=rule_id), loc=loc)
        kind = "set_probability" if isinstance(item, SetProbabilitySpec) else "add_evidence"
        assert isinstance(item, (SetProbabilitySpec, AddEvidenceSpec))
        return Action(kind, self.expr(seq[k], kind, rule_id=rule_id), loc=loc)


# ------------------------------------------------------------ entry points
def _load_yaml(text: str, source: _Source) -> tuple[Any, list[Diagnostic]]:
    yaml = YAML(typ="rt")
    try:
        return yaml.load(text), []
    except MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        code = "E101" if isinstance(err, DuplicateKeyError) else "E100"
        problem = err.problem or "invalid YAML"
        if err.context and code == "E100":
            started = err.context_mark
            where = f" started at line {started.line + 1}, column {started.column + 1}" if started else ""
            problem = f"{problem} ({err.context}{where})"
        loc = source.at((mark.line, mark.column)) if mark else Location(source.file, 1, 1)
        return None, [Diagnostic.at(loc, code, problem.replace("\n", " "))]
    except YAMLError as err:
        return None, [Diagnostic.at(Location(source.file, 1, 1), "E100", str(err).replace("\n", " "))]


def parse_rule_base(text: str, file: str) -> tuple[RuleBase | None, list[Diagnostic]]:
    """Parse the text of a rule base file; the tree (None when unusable) and the errors found.

    The tree is built from every part that validates, so that the checker can find
    further errors in the same run; it is only trustworthy when there are no errors.
    """
    source = _Source(file, text)
    doc, diags = _load_yaml(text, source)
    if diags:
        return None, diags
    if not isinstance(doc, CommentedMap):
        message = "a rule base file is a YAML mapping with name, version and stages"
        return None, [Diagnostic.at(Location(file, 1, 1), "E112", message)]
    data = _plain(doc)
    try:
        RuleBaseSpec.model_validate(data)
    except ValidationError as err:
        diags.extend(_schema_diagnostics(doc, data, err.errors(), source))
    builder = _Builder(doc, source)
    name = doc.get("name") if isinstance(doc.get("name"), str) else ""
    version = doc.get("version") if isinstance(doc.get("version"), str) else ""
    description = doc.get("description") if isinstance(doc.get("description"), str) else ""
    tree = RuleBase(
        name,
        version,
        description,
        builder.parameters(),
        builder.relations_radius("radius"),
        builder.stages(),
        file,
        expected_radius=builder.relations_radius("expected_radius"),
        loc=Location(file, 1, 1),
    )
    return tree, diags + builder.diags


def read_rule_base(path: str | Path) -> tuple[RuleBase | None, list[Diagnostic]]:
    """Read and parse the rule base file at ``path`` (not yet checked); see :func:`parse_rule_base`."""
    file = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        return None, [Diagnostic(file, 1, 1, "E102", f"cannot read the rule base file: {err}")]
    return parse_rule_base(text, file)


def attach_sources(diags: list[Diagnostic], texts: dict[str, str] | None = None) -> list[Diagnostic]:
    """The diagnostics with their source lines filled in (files read once each, when readable)."""
    texts = dict(texts or {})
    out = []
    for diag in diags:
        if diag.file not in texts:
            try:
                texts[diag.file] = Path(diag.file).read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError):
                texts[diag.file] = ""
        lines = texts[diag.file].splitlines()
        line = lines[diag.line - 1] if 1 <= diag.line <= len(lines) else None
        out.append(Diagnostic(diag.file, diag.line, diag.col, diag.code, diag.message, diag.rule_id, line, diag.length))
    return out
