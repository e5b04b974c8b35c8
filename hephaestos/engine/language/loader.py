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

import math
import re
from pathlib import Path
from typing import Any

from pydantic import ValidationError
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.constructor import DuplicateKeyError
from ruamel.yaml.error import MarkedYAMLError, YAMLError

from hephaestos.engine.language.ast import (
    Action,
    Binary,
    Bool,
    Expr,
    HypothesisArgument,
    Location,
    Number,
    Parameter,
    RULE_BASE_KINDS,
    Rule,
    RuleBase,
    Stage,
    Unary,
    walk,
)
from hephaestos.engine.language.conditions import Condition, ConditionExpander
from hephaestos.engine.language.errors import Diagnostic
from hephaestos.engine.language.expressions import ExpressionSyntaxError, parse_expression
from hephaestos.engine.language.spec import (
    AddEvidenceSpec,
    AssertHypothesisSpec,
    ConditionSpec,
    ConfirmSpec,
    ParameterSpec,
    RejectSpec,
    RelationsSpec,
    RuleBaseSpec,
    RuleSpec,
    SetProbabilitySpec,
)

from hephaestos.engine.language._yaml_errors import _RULE_KEYS, _Source, _action_ok, _plain, _schema_diagnostics
from hephaestos.formats.yaml_limits import (
    YamlProblem,
    check_yaml,
    error_position,
    file_too_large,
    located_yaml,
    reader_message,
)

__all__ = ["read_rule_base", "parse_rule_base", "attach_sources", "MAX_RULE_BASE_BYTES", "MAX_STAGE_PATHS"]

#: Largest rule base file read (bytes): the bundled ones are about 11 kB; a rule base this size
#: compiles to thousands of rules.
MAX_RULE_BASE_BYTES = 2**20

#: Most durable_rules paths in one stage (:func:`_durable_paths`): a stage is one durable_rules
#: ruleset, and durable_rules 2.0.28 hangs building or running one of more than about 512 (512
#: rules; 128 rules whose conditions are an 'or' of four).
MAX_STAGE_PATHS = 256

#: The diagnostic code of each limit of :func:`hephaestos.formats.yaml_limits.check_yaml`.
_LIMIT_CODES = {"size": "E103", "alias": "E104", "depth": "E105", "tag": "E106", "complex-key": "E107",
                "merge-key": "E108"}


# ------------------------------------------------------------ building the tree
class _Builder:
    """Builds the syntax tree from the parts of the document that validate, collecting errors."""

    def __init__(self, doc: CommentedMap, source: _Source):
        self.doc = doc
        self.source = source
        self.diags: list[Diagnostic] = []
        self.order = 0
        self.expander: ConditionExpander | None = None  # set by conditions(): the expressions after it use them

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
            number = float(value) if abs(value) < 1e308 else math.inf  # a YAML int of 400 digits, .inf
            if not math.isfinite(number):
                written = re.match(r"[^\s,}\]#]+", self.source.text[self.source.index(*pos):])
                message = f"{written.group() if written else value} is not a finite number (at most about 1.8e308)"
                self.diags.append(Diagnostic.at(self.source.at(pos), "E201", message, rule_id=rule_id))
                number = 0.0
            return Number(number, unit, loc=self.source.at(pos))
        try:
            parsed = parse_expression(str(value), self.source.locator(pos, str(value)))
            return self.expander.expand(parsed, rule_id) if self.expander else parsed
        except ExpressionSyntaxError as err:
            self.diags.append(Diagnostic.at(err.loc, err.code, err.message, rule_id=rule_id, length=err.length))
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

    def conditions(self, parameters: set[str]) -> None:
        """Parse the named conditions; from here on, the expressions built use them (:mod:`.conditions`)."""
        raw = self.doc.get("conditions")
        found = []
        for name, node in (raw.items() if isinstance(raw, CommentedMap) else ()):
            if not isinstance(node, CommentedMap) or not isinstance(node.get("when"), str):
                continue  # reported by the whole-document validation
            try:
                ConditionSpec.model_validate({k: v for k, v in _plain(node).items() if k in ConditionSpec.model_fields})
            except ValidationError:
                continue
            when = self.expr(node, "when", condition=True)
            found.append(Condition(str(name), when, self.source.at(raw.lc.key(name))))
        self.expander = ConditionExpander(found, parameters, self.diags.append)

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
        paths = sum(_durable_paths(rule.when) for rule in rules)
        if paths > MAX_STAGE_PATHS:
            message = (f"stage '{name}' has {len(rules)} rules making {paths} durable_rules paths (one per rule, "
                       f"k for an 'or' of k), more than the {MAX_STAGE_PATHS} a stage may have: split it into stages")
            self.diags.append(Diagnostic.at(loc, "E103", message))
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


def _durable_paths(when: Expr | None) -> int:
    """What a rule's condition costs in its durable_rules ruleset, counted to err on the safe side.

    durable_rules makes one path per rule, and one per operand of an 'or' in its condition (a
    'not' of an 'and' is an 'or' once the negation is pushed inside): the widest such 'or' in
    the condition is taken.
    """
    widest = 1
    for node in walk(when) if when is not None else ():  # the parser bounds the depth
        for op in ("or", "and"):
            inner = node.operand if op == "and" and isinstance(node, Unary) and node.op == "not" else node
            if isinstance(inner, Binary) and inner.op == op:
                width, chain = 0, [inner]
                while chain:
                    part = chain.pop()
                    if isinstance(part, Binary) and part.op == op:
                        chain += [part.left, part.right]
                    else:
                        width += 1
                widest = max(widest, width)
    return widest


# ------------------------------------------------------------ entry points
def _limit_diagnostic(problem: YamlProblem, file: str) -> Diagnostic:
    return Diagnostic(file, problem.line, problem.column, _LIMIT_CODES[problem.kind], problem.message)


def _load_yaml(text: str, source: _Source, max_bytes: int) -> tuple[Any, list[Diagnostic]]:
    problem = check_yaml(text, max_bytes=max_bytes)
    if problem is not None:
        return None, [_limit_diagnostic(problem, source.file)]
    try:
        return located_yaml().load(text), []
    except MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        code = "E101" if isinstance(err, DuplicateKeyError) else "E100"
        problem_text = err.problem or "invalid YAML"
        if err.context and code == "E100":
            started = err.context_mark
            where = f" started at line {started.line + 1}, column {started.column + 1}" if started else ""
            problem_text = f"{problem_text} ({err.context}{where})"
        loc = source.at((mark.line, mark.column)) if mark else Location(source.file, 1, 1)
        return None, [Diagnostic.at(loc, code, problem_text.replace("\n", " "))]
    except YAMLError as err:  # a character YAML does not allow (NUL, ...): located by its index
        line, col = error_position(err, text)
        return None, [Diagnostic(source.file, line, col, "E100", reader_message(err))]


def parse_rule_base(
    text: str, file: str, *, max_bytes: int = MAX_RULE_BASE_BYTES
) -> tuple[RuleBase | None, list[Diagnostic]]:
    """Parse the text of a rule base file; the tree (None when unusable) and the errors found.

    The tree is built from every part that validates, so that the checker can find
    further errors in the same run; it is only trustworthy when there are no errors.
    A text over ``max_bytes`` (E103), or one using a YAML feature a rule base has no use for
    (anchors and aliases E104, nesting deeper than 64 E105, explicit tags E106, complex keys
    E107, merge keys E108), is refused before anything is built from it.
    """
    source = _Source(file, text)
    doc, diags = _load_yaml(text, source, max_bytes)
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
    parameters = builder.parameters()
    builder.conditions({p.name for p in parameters})
    tree = RuleBase(
        name,
        version,
        description,
        parameters,
        builder.relations_radius("radius"),
        builder.stages(),
        file,
        expected_radius=builder.relations_radius("expected_radius"),
        loc=Location(file, 1, 1),
        declared_kind=doc.get("kind") if doc.get("kind") in RULE_BASE_KINDS else None,
    )
    builder.expander.report_unused()
    return tree, diags + builder.diags


def read_rule_base(path: str | Path) -> tuple[RuleBase | None, list[Diagnostic]]:
    """Read and parse the rule base file at ``path`` (not yet checked); see :func:`parse_rule_base`."""
    file = str(path)
    problem = file_too_large(path, MAX_RULE_BASE_BYTES)
    if problem is not None:
        return None, [_limit_diagnostic(problem, file)]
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
