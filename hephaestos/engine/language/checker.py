"""The checker: names, kinds, types, units, actions, duplicates and parameter cycles (issue 3, item 2).

Every expression of a rule base is checked against what it may read where it
stands, when the rule base is loaded, not when it runs:

- a parameter default or ``relations.radius`` reads parameters and ``scene.*``;
- a line rule reads the line's names (:data:`~hephaestos.engine.language.names.LINE_NAMES`),
  parameters and ``scene.*``, and inside ``any``/``none``/``count`` also the
  relation fields and ``other.<name>``;
- a pair rule reads the relation fields, ``a.<name>``, ``b.<name>``,
  parameters and ``scene.*``, and has no quantifiers;
- a rule for an item target (``expected``, ``hypothesis``, ``blob``) reads the
  names and prefixes of its entry in the one table of targets
  (:data:`~hephaestos.engine.language.targets.TARGETS`), parameters and
  ``scene.*``, and takes the actions that entry allows.

What a name means where it stands is resolved by
:class:`~hephaestos.engine.language.scopes.NameResolver`, which the checker
mixes in. The result, :class:`CheckedRuleBase`, gives the compiler and the
runtime the type of every name and expression and the order in which to
evaluate the parameters.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

from hephaestos.engine.language.ast import (
    ARITHMETIC_OPS, FUNCTIONS, PAIR_ACTIONS, QUANTIFIERS, Action, Binary, Bool, Call, Compare, Expr,
    HypothesisArgument, Location, Name, Number, Parameter, Rule, RuleBase, String, Unary, walk,
)
from hephaestos.engine.language.conditions import reserved_names
from hephaestos.engine.language.errors import Diagnostic, RuleBaseError, did_you_mean
from hephaestos.engine.language.scopes import BOOL, STRING, NameInfo, NameResolver, ScopeKind, Type
from hephaestos.engine.language.targets import ITEM_TARGETS, TARGETS
from hephaestos.engine.language.units import DIMENSIONLESS, PX, Unit, unit_name, unit_of

__all__ = ["Type", "NameInfo", "RuleInfo", "CheckedRuleBase", "check", "check_diagnostics", "parameter_dependencies"]

# Actions only rules of item targets take (a line or pair rule taking one is told which targets may).
_ITEM_ACTIONS = frozenset(a for k in ITEM_TARGETS for a in TARGETS[k].actions) - {
    a for t in TARGETS.values() if not t.is_item for a in t.actions
}


@dataclass(frozen=True, slots=True)
class RuleInfo:
    """A checked rule: its stage, the names it reads (first use first), its quantifier calls."""

    rule: Rule
    stage: str
    names: tuple[NameInfo, ...]
    quantifiers: tuple[Call, ...]


@dataclass(frozen=True)
class CheckedRuleBase:
    """A rule base that passed the checker, with the types the compiler and runtime need.

    ``types`` maps every checked expression node to its :class:`Type` (nodes compare
    by structure, and a structure has one type wherever it may stand).
    ``parameter_order`` lists parameters so that each comes after those its
    default reads.
    """

    rule_base: RuleBase
    rules: dict[str, RuleInfo]
    parameters: dict[str, Type]
    parameter_order: tuple[str, ...]
    names: dict[str, NameInfo]
    types: Mapping[Expr, Type] = field(repr=False)

    def type_of(self, expr: Expr) -> Type:
        """The type of a checked expression node."""
        return self.types[expr]


def parameter_dependencies(parameters: tuple[Parameter, ...] | list[Parameter]) -> dict[str, list[str]]:
    """For each parameter, the parameters its default reads (in order of appearance)."""
    names = {p.name for p in parameters}
    deps: dict[str, list[str]] = {}
    for p in parameters:
        used = [n.parts[0] for n in walk(p.default) if isinstance(n, Name) and len(n.parts) == 1 and n.parts[0] in names]
        deps[p.name] = list(dict.fromkeys(used))
    return deps


def _order_and_cycles(parameters: tuple[Parameter, ...]) -> tuple[list[str], list[list[str]]]:
    """Dependency order (depth first, file order) and the cycles found on the way."""
    deps = parameter_dependencies(parameters)
    state: dict[str, int] = {}  # 1: on the path, 2: done
    order: list[str] = []
    cycles: list[list[str]] = []

    def visit(name: str, path: list[str]) -> None:
        if state.get(name) == 2:
            return
        if state.get(name) == 1:
            cycles.append(path[path.index(name):] + [name])
            return
        state[name] = 1
        for dep in deps[name]:
            visit(dep, path + [name])
        state[name] = 2
        order.append(name)

    for p in parameters:
        visit(p.name, [])
    return order, cycles


class _Checker(NameResolver):
    """Walks a rule base once, recording types and collecting diagnostics."""

    def __init__(self, rule_base: RuleBase):
        self.rb = rule_base
        self.diags: list[Diagnostic] = []
        self.types: dict[Expr, Type] = {}
        self.params: dict[str, Type] = {}
        self.rule_id: str | None = None
        self.used: list[NameInfo] = []
        self.quantifiers: list[Call] = []
        self.resolved: dict[int, NameInfo] = {}  # by id(): a Name node's meaning
        self.current: str | None = None  # the parameter whose default is being checked
        self.in_action = False

    # ------------------------------------------------------------ reporting
    def error(self, loc: Location, code: str, message: str, length: int = 1) -> None:
        self.diags.append(Diagnostic.at(loc, code, message, rule_id=self.rule_id, length=length))

    # ------------------------------------------------------------ parameters
    def check_parameters(self) -> list[str]:
        reserved = reserved_names()
        for p in self.rb.parameters:
            if p.name in reserved:
                self.error(p.loc, "E503", f"parameter name '{p.name}' is taken by a built-in name: choose another", len(p.name))
        order, cycles = _order_and_cycles(self.rb.parameters)
        in_cycle = {name for cycle in cycles for name in cycle}
        for cycle in cycles:
            first = min(cycle[:-1], key=lambda n: self.rb.parameter(n).loc.line)
            self.error(self.rb.parameter(first).loc, "E502", "parameter cycle: " + " -> ".join(cycle), len(first))
        for name in order:
            p = self.rb.parameter(name)
            if name in in_cycle:
                self.params[name] = Type("number", unit_of(p.unit))
                continue
            self.params[name] = self.check_parameter(p)
        return order

    def check_parameter(self, p: Parameter) -> Type:
        declared = unit_of(p.unit)
        self.current = p.name
        got = self.expr(p.default, "parameter")
        self.current = None
        if got is None:
            return Type("number", declared)
        if got.kind != "number":
            self.error(start(p.default), "E400", f"parameter '{p.name}' must be a number, found {got}")
            return Type("number", declared)
        if declared is not None and got.unit is not None and got.unit != declared:
            self.error(start(p.default), "E401", f"parameter '{p.name}' is declared in {p.unit} but its default is in {unit_name(got.unit)}")
        return Type("number", declared if declared is not None else got.unit)

    def check_radius(self) -> None:
        radii = [("radius", self.rb.relations_radius)]
        radii += [(t.radius, getattr(self.rb, t.radius)) for t in TARGETS.values() if t.radius is not None]
        for key, radius in radii:
            if radius is None:
                continue
            got = self.expr(radius, "parameter")
            if got is not None and got.kind != "number":
                self.error(start(radius), "E400", f"relations.{key} must be a number (px), found {got}")
            elif got is not None and got.unit not in (None, PX):
                self.error(start(radius), "E401", f"relations.{key} is a distance in px, found {unit_name(got.unit)}")

    # ------------------------------------------------------------ rules
    def check_rules(self) -> dict[str, RuleInfo]:
        infos: dict[str, RuleInfo] = {}
        seen_rules: dict[str, Rule] = {}
        seen_stages: dict[str, Location] = {}
        for stage in self.rb.stages:
            if stage.name in seen_stages:
                self.rule_id = None
                self.error(stage.loc, "E501", f"duplicate stage name '{stage.name}' (first at line {seen_stages[stage.name].line})")
            seen_stages.setdefault(stage.name, stage.loc)
            for rule in stage.rules:
                self.rule_id = rule.id
                if rule.id in seen_rules:
                    first = seen_rules[rule.id].loc
                    self.error(rule.loc, "E500", f"duplicate rule id '{rule.id}' (first at line {first.line})")
                    self.check_rule(rule, stage.name)  # its other errors, in the same run
                    continue
                seen_rules[rule.id] = rule
                infos[rule.id] = self.check_rule(rule, stage.name)
        self.rule_id = None
        return infos

    def check_rule(self, rule: Rule, stage: str) -> RuleInfo:
        self.used, self.quantifiers = [], []
        scope: ScopeKind = rule.target
        if rule.when is not None:
            got = self.expr(rule.when, scope)
            if got is not None and got.kind != "bool":
                self.error(start(rule.when), "E400", f"'when' must be a condition (true/false), found {got}")
        for action in rule.then:
            self.check_action(action, rule)
        if (rule.target == "pair" or self.quantifiers) and self.rb.relations_radius is None:
            what = "a pair rule" if rule.target == "pair" else f"{self.quantifiers[0].func}(...)"
            self.error(rule.loc, "E110", f"{what} needs related lines: add 'relations: {{radius: ...}}' to the rule base")
        target = TARGETS[rule.target]
        if target.radius is not None and getattr(self.rb, target.radius) is None:
            self.error(rule.loc, "E110", f"{target.rule_name} needs {target.radius_need}: add 'relations: {{{target.radius}: ...}}' to the rule base")
        names = tuple({info.name: info for info in self.used}.values())
        return RuleInfo(rule, stage, names, tuple(self.quantifiers))

    def check_action(self, action: Action, rule: Rule) -> None:
        if TARGETS[rule.target].is_item or action.kind in _ITEM_ACTIONS:
            self.check_target_action(action, rule)
            return
        if action.kind in PAIR_ACTIONS and rule.target != "pair":
            self.error(action.loc, "E312", f"'{action.kind}' needs a pair rule: add 'for: pair' to the rule")
            return
        if action.kind not in PAIR_ACTIONS and rule.target == "pair":
            self.error(
                action.loc,
                "E312",
                f"'{action.kind}' is for line rules; a pair rule may only join or connect "
                "(judge a line by its neighbours with any(...) in a line rule)",
            )
            return
        if not isinstance(action.argument, (Number, Bool, String, Name, Unary, Binary, Compare, Call)):
            return
        self.check_value(action.kind, action.argument, "line")

    def check_target_action(self, action: Action, rule: Rule) -> None:
        """Actions of rules for: expected, hypothesis, blob (and the hypothesis actions anywhere)."""
        allowed = TARGETS[rule.target].actions
        if action.kind not in allowed:
            users = [key for key, t in TARGETS.items() if action.kind in t.actions]
            self.error(
                action.loc,
                "E312",
                f"'{action.kind}' is for rules for: {' or '.join(users)}; a rule for: {rule.target} may only "
                + ", ".join(allowed),
            )
            return
        argument = action.argument
        if isinstance(argument, HypothesisArgument):
            wanted = TARGETS[rule.target].references
            if argument.refers_to and argument.refers_to not in wanted:
                self.error(argument.loc, "E112", f"assert_hypothesis in a rule for: {rule.target} refers_to "
                           f"{' or '.join(wanted)}, found '{argument.refers_to}'")
            self.check_value("assert_hypothesis", argument.confidence, rule.target, "confidence")
        elif argument is not None and not isinstance(argument, str):
            self.check_value(action.kind, argument, rule.target)

    def check_value(self, kind: str, argument: Expr, scope: ScopeKind, what: str | None = None) -> None:
        """An action's value: a dimensionless number (a probability or confidence in [0, 1] when constant)."""
        label = kind if what is None else f"{kind} {what}"
        self.in_action = True  # the runtime evaluates action values without relations
        got = self.expr(argument, scope)
        self.in_action = False
        if got is None:
            return
        action = _Named(label, argument)
        self.value_type(action, got)

    def value_type(self, action: "_Named", got: Type) -> None:
        if got.kind != "number":
            self.error(start(action.argument), "E400", f"'{action.kind}' needs a number, found {got}")
        elif got.unit not in (None, DIMENSIONLESS):
            self.error(start(action.argument), "E401", f"'{action.kind}' needs a dimensionless number, found {unit_name(got.unit)}")
        constant = _constant(action.argument)
        if action.kind != "add_evidence" and constant is not None and not 0.0 <= constant <= 1.0:
            self.error(action.argument.loc, "E112", f"{action.kind} must be in [0, 1], found {constant:g}")

    # ------------------------------------------------------------ expressions
    def expr(self, e: Expr, scope: ScopeKind) -> Type | None:
        """The type of ``e`` in ``scope``; None after an error was reported (to avoid cascades)."""
        got = self._expr(e, scope)
        if got is not None:
            self.types[e] = got
        return got

    def _expr(self, e: Expr, scope: ScopeKind) -> Type | None:
        if isinstance(e, Number):
            return Type("number", unit_of(e.unit))
        if isinstance(e, Bool):
            return BOOL
        if isinstance(e, String):
            return STRING
        if isinstance(e, Name):
            info = self.resolve(e, scope)
            if info is None:
                return None
            self.resolved[id(e)] = info
            self.used.append(info)
            return info.type
        if isinstance(e, Unary):
            return self.unary(e, scope)
        if isinstance(e, Binary):
            return self.binary(e, scope)
        if isinstance(e, Compare):
            return self.compare(e, scope)
        return self.call(e, scope)

    def need(self, e: Expr, got: Type | None, kind: str, what: str) -> bool:
        if got is None:
            return False
        if got.kind != kind:
            wanted = "a number" if kind == "number" else "a condition (true/false)"
            self.error(start(e), "E400", f"{what} needs {wanted}, found {got}")
            return False
        return True

    def unary(self, e: Unary, scope: ScopeKind) -> Type | None:
        got = self.expr(e.operand, scope)
        kind = "number" if e.op == "-" else "bool"
        return got if self.need(e.operand, got, kind, f"'{e.op}'") else None

    def binary(self, e: Binary, scope: ScopeKind) -> Type | None:
        left, right = self.expr(e.left, scope), self.expr(e.right, scope)
        kind = "number" if e.op in ARITHMETIC_OPS else "bool"
        ok_left = self.need(e.left, left, kind, f"'{e.op}'")
        ok_right = self.need(e.right, right, kind, f"'{e.op}'")
        if not (ok_left and ok_right):
            return None
        if kind == "bool":
            return BOOL
        unit = _combine(e.op, left.unit, right.unit)  # type: ignore[union-attr]
        if unit is False:
            self.error(e.loc, "E401", f"unit mismatch: cannot {_VERB[e.op]} {unit_name(left.unit)} and {unit_name(right.unit)}")  # type: ignore[union-attr]
            return None
        return Type("number", unit)  # type: ignore[arg-type]

    def compare(self, e: Compare, scope: ScopeKind) -> Type | None:
        types = [self.expr(operand, scope) for operand in e.operands]
        ok = True
        for i, op in enumerate(e.ops):
            ok = self.compare_pair(e, op, e.operands[i], types[i], e.operands[i + 1], types[i + 1]) and ok
        return BOOL if ok else None

    def compare_pair(self, e: Compare, op: str, lhs: Expr, left: Type | None, rhs: Expr, right: Type | None) -> bool:
        if left is None or right is None:
            return False
        if op not in ("==", "!="):
            return self.need(lhs, left, "number", f"'{op}'") & self.need(rhs, right, "number", f"'{op}'") and self.units_agree(e, op, left, right)
        if left.kind != right.kind:
            self.error(e.loc, "E400", f"'{op}' compares {left} with {right}")
            return False
        if left.kind == "string":
            return self.string_values(lhs, rhs) and self.string_values(rhs, lhs)
        return left.kind != "number" or self.units_agree(e, op, left, right)

    def units_agree(self, e: Compare, op: str, left: Type, right: Type) -> bool:
        if left.unit is None or right.unit is None or left.unit == right.unit:
            return True
        self.error(e.loc, "E401", f"unit mismatch: '{op}' compares {unit_name(left.unit)} with {unit_name(right.unit)}")
        return False

    def string_values(self, literal: Expr, name: Expr) -> bool:
        """A string literal compared with a name of known values (status) must be one of them."""
        if not (isinstance(literal, String) and isinstance(name, Name)):
            return True
        info = self.resolved.get(id(name))
        values = info.spec.values if info and info.spec else ()
        if values and literal.value not in values:
            hint = did_you_mean(literal.value, values)
            self.error(literal.loc, "E403", f"'{name.dotted}' is never \"{literal.value}\": expected one of {', '.join(values)}{hint}", len(literal.value) + 2)
            return False
        return True

    def call(self, e: Call, scope: ScopeKind) -> Type | None:
        if e.func in QUANTIFIERS:
            return self.quantifier(e, scope)
        if e.func not in FUNCTIONS:
            hint = did_you_mean(e.func, FUNCTIONS + QUANTIFIERS)
            self.error(e.loc, "E302", f"unknown function '{e.func}': expected one of {', '.join(FUNCTIONS + QUANTIFIERS)}{hint}", len(e.func))
            for arg in e.args:
                self.expr(arg, scope)
            return None
        wanted = "exactly one" if e.func in ("abs", "sqrt") else "at least one"
        if (e.func in ("abs", "sqrt") and len(e.args) != 1) or not e.args:
            self.error(e.loc, "E402", f"'{e.func}' takes {wanted} number, found {len(e.args)} argument(s)", len(e.func))
            return None
        types = [self.expr(arg, scope) for arg in e.args]
        if not all([self.need(arg, t, "number", f"'{e.func}'") for arg, t in zip(e.args, types)]):
            return None
        if e.func == "sqrt":
            unit = types[0].unit  # type: ignore[union-attr]
            return Type("number", None if unit is None else unit.root())
        unit: Unit | None = None
        for t in types:
            if t.unit is not None and unit is not None and t.unit != unit:  # type: ignore[union-attr]
                self.error(e.loc, "E401", f"unit mismatch: '{e.func}' of {unit_name(unit)} and {unit_name(t.unit)}", len(e.func))  # type: ignore[union-attr]
                return None
            unit = unit if t.unit is None else t.unit  # type: ignore[union-attr]
        return Type("number", unit)

    def quantifier(self, e: Call, scope: ScopeKind) -> Type | None:
        if self.in_action:
            self.error(e.loc, "E311", f"'{e.func}(...)' is for conditions; an action's value reads the line's own names", len(e.func))
            return None
        if scope != "line":
            where = {"quantifier": "another quantifier (they do not nest)", "parameter": "a parameter expression"}.get(scope)
            if where is None:
                where = TARGETS[scope].rule_name + TARGETS[scope].quantifier_note
            self.error(e.loc, "E311", f"'{e.func}(...)' is for line rules and cannot stand in {where}", len(e.func))
            return None
        if len(e.args) != 1:
            self.error(e.loc, "E402", f"'{e.func}' takes one condition, found {len(e.args)} argument(s)", len(e.func))
            return None
        self.quantifiers.append(e)
        got = self.expr(e.args[0], "quantifier")
        if not self.need(e.args[0], got, "bool", f"'{e.func}'"):
            return None
        return Type("number", None) if e.func == "count" else BOOL

@dataclass(frozen=True, slots=True)
class _Named:
    """An action's kind (as messages name it) and its value expression."""

    kind: str
    argument: Expr


def start(e: Expr) -> Location:
    """Where the text of ``e`` starts (operator nodes are located at their operator)."""
    while isinstance(e, (Binary, Compare)):
        e = e.left if isinstance(e, Binary) else e.operands[0]
    return e.loc


_VERB = {"+": "add", "-": "subtract", "*": "multiply", "/": "divide"}


def _combine(op: str, left: Unit | None, right: Unit | None) -> Unit | None | Literal[False]:
    """The unit of ``left op right``; False when they do not combine (e.g. px + deg)."""
    if op in ("+", "-"):
        if left is not None and right is not None and left != right:
            return False
        return left if left is not None else right
    if left is None and right is None:
        return None
    left = left if left is not None else DIMENSIONLESS
    right = right if right is not None else DIMENSIONLESS
    return left * right if op == "*" else left / right


def _constant(e: Expr) -> float | None:
    """The value of a plain number literal (``0.75``, ``-1``), else None."""
    if isinstance(e, Number) and e.unit is None:
        return e.value
    if isinstance(e, Unary) and e.op == "-" and isinstance(e.operand, Number) and e.operand.unit is None:
        return -e.operand.value
    return None


def check_diagnostics(rule_base: RuleBase) -> tuple[CheckedRuleBase, list[Diagnostic]]:
    """Check ``rule_base``; the result (trustworthy only without errors) and the errors found."""
    checker = _Checker(rule_base)
    order = checker.check_parameters()
    checker.check_radius()
    rules = checker.check_rules()
    names: dict[str, NameInfo] = {}
    for info in rules.values():
        for name in info.names:
            names.setdefault(name.name, name)
    checked = CheckedRuleBase(rule_base, rules, dict(checker.params), tuple(order), names, dict(checker.types))
    return checked, checker.diags


def check(rule_base: RuleBase) -> CheckedRuleBase:
    """Check ``rule_base`` and return its types; RuleBaseError with every error found otherwise."""
    checked, diags = check_diagnostics(rule_base)
    if diags:
        raise RuleBaseError(diags)
    return checked
