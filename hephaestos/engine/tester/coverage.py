"""Coverage of a rule base by its tests: which rules fired, and which branches of their conditions mattered.

A rule is covered when it fired in some case. A *branch* is one operand of an
``and`` or ``or`` in a rule's ``when`` (chains are flattened: ``a and b and c``
has three). A branch is covered when some case *depends* on it, in the manner of
MC/DC: the rule base with that operand taken out (``a and b`` -> ``b``,
``a or b`` -> ``b``) gives that case another outcome (another status,
probability or set of fired rules of some line, or other hypotheses). So each side
of an ``or`` is covered by a case where it alone made the rule fire, and each
conjunct by a case where it alone kept the rule from firing.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hephaestos.engine.language import ast, check
from hephaestos.engine.language.ast import Binary, Call, Compare, Expr, Location, Unary

__all__ = ["Branch", "RuleCoverage", "Coverage", "branches", "unparse", "coverage"]


@dataclass(frozen=True)
class Branch:
    """One operand of an ``and``/``or`` of a rule's condition, with its text and place."""

    rule: str
    op: str
    text: str
    loc: Location
    node: Any = field(repr=False, compare=False)


@dataclass
class RuleCoverage:
    """One rule: whether it fired in some case, and each of its branches with the cases that depend on it."""

    rule: ast.Rule
    fired_in: list[str]
    branches: list[tuple[Branch, list[str]]]


@dataclass
class Coverage:
    """The coverage of one rule base by the cases that ran on it."""

    rules_path: Path
    name: str
    rules: list[RuleCoverage]

    @property
    def rules_covered(self) -> int:
        return sum(bool(r.fired_in) for r in self.rules)

    @property
    def branch_total(self) -> int:
        return sum(len(r.branches) for r in self.rules)

    @property
    def branches_covered(self) -> int:
        return sum(bool(cases) for r in self.rules for _, cases in r.branches)

    def format(self) -> str:
        """A summary line per rule base, then one line per rule and per uncovered branch."""
        head = (f"{self.name} ({self.rules_path}): {self.rules_covered}/{len(self.rules)} rules, "
                f"{self.branches_covered}/{self.branch_total} branches")
        lines = [head]
        for r in self.rules:
            got = sum(bool(c) for _, c in r.branches)
            mark = "covered" if r.fired_in else "NOT COVERED"
            lines.append(f"  {r.rule.id:<24} {mark:<12} branches {got}/{len(r.branches)}  {r.rule.loc}")
            for b, cases in r.branches:
                if not cases:
                    lines.append(f"      {b.loc}: '{b.op}' operand not shown to matter: {b.text}")
        return "\n".join(lines)


def unparse(e: Expr) -> str:
    """The text of an expression (fully parenthesised where operators nest)."""
    if isinstance(e, ast.Number):
        return f"{e.value:g}" + (f" {e.unit}" if e.unit else "")
    if isinstance(e, ast.Bool):
        return "true" if e.value else "false"
    if isinstance(e, ast.String):
        return f'"{e.value}"'
    if isinstance(e, ast.Name):
        return e.dotted
    if isinstance(e, Unary):
        return f"{e.op}{' ' if e.op == 'not' else ''}{_paren(e.operand)}"
    if isinstance(e, Binary):
        return f"{_paren(e.left)} {e.op} {_paren(e.right)}"
    if isinstance(e, Compare):
        text = unparse(e.operands[0])
        for op, operand in zip(e.ops, e.operands[1:]):
            text += f" {op} {unparse(operand)}"
        return text
    if isinstance(e, Call):
        return f"{e.func}({', '.join(unparse(a) for a in e.args)})"
    return str(e)


def _paren(e: Expr) -> str:
    return f"({unparse(e)})" if isinstance(e, Binary) else unparse(e)


def branches(rule: ast.Rule) -> list[Branch]:
    """The operands of every ``and``/``or`` chain of ``rule.when``, left to right."""
    out: list[Branch] = []
    if rule.when is None:
        return out
    for node in ast.walk(rule.when):
        if isinstance(node, Binary) and node.op in ("and", "or"):
            for side in (node.left, node.right):
                if not (isinstance(side, Binary) and side.op == node.op):
                    out.append(Branch(rule.id, node.op, unparse(side), side.loc, side))
    return sorted(out, key=lambda b: (b.loc.line, b.loc.col))


def _without(e: Expr, target: Expr) -> Expr:
    """``e`` with the operand ``target`` (by identity) taken out of its and/or."""
    if isinstance(e, Binary) and e.op in ("and", "or"):
        if e.left is target:
            return e.right
        if e.right is target:
            return e.left
    if isinstance(e, Binary):
        return dataclasses.replace(e, left=_without(e.left, target), right=_without(e.right, target))
    if isinstance(e, Unary):
        return dataclasses.replace(e, operand=_without(e.operand, target))
    if isinstance(e, Compare):
        return dataclasses.replace(e, operands=tuple(_without(o, target) for o in e.operands))
    if isinstance(e, Call):
        return dataclasses.replace(e, args=tuple(_without(a, target) for a in e.args))
    return e


def _ablated(rb: ast.RuleBase, rule_id: str, target: Expr) -> ast.RuleBase:
    stages = tuple(
        dataclasses.replace(s, rules=tuple(
            dataclasses.replace(r, when=_without(r.when, target)) if r.id == rule_id else r for r in s.rules))
        for s in rb.stages
    )
    return dataclasses.replace(rb, stages=stages)


def outcome(result) -> tuple:
    """What a case's run decided, to compare two runs: every line's status, probability and rules; the hypotheses."""
    lines = tuple((d.id, d.status, round(d.probability, 9), tuple(f.rule for f in d.fired)) for d in result.lines)
    hyps = tuple((h.kind, h.seam, h.blob, h.status, round(h.confidence, 9), tuple(r.rule for r in h.rules))
                 for h in result.hypotheses)
    return lines, hyps


def coverage(report, *, branches_too: bool = True) -> list[Coverage]:
    """The coverage of every rule base that the cases of ``report`` (a ``RuleTestReport``) ran on."""
    from hephaestos.engine.api import Engine
    from hephaestos.engine.runtime import EngineError
    from hephaestos.engine.tester.inputs import case_input

    out = []
    by_rules: dict[Path, list] = {}
    for c in report.cases:
        by_rules.setdefault(Path(c.rules).resolve(), []).append(c)
    for path, cases in by_rules.items():
        engine = report.engines[path]
        rb = engine.rule_base
        ran = [c for c in cases if c.result is not None]
        fired: dict[str, list[str]] = {r.id: [] for r in rb.rules}
        for c in ran:
            for d in c.result.lines:
                for f in d.fired:
                    if c.case.spec.name not in fired[f.rule]:
                        fired[f.rule].append(c.case.spec.name)
            for h in c.result.hypotheses:
                for r in h.rules:
                    if c.case.spec.name not in fired[r.rule]:
                        fired[r.rule].append(c.case.spec.name)
        inputs = {id(c): case_input(c.case.spec, Path(c.case.file).parent) for c in ran} if branches_too else {}
        rules = []
        for rule in rb.rules:
            found = []
            for b in (branches(rule) if branches_too else []):
                variant = Engine(check(_ablated(rb, rule.id, b.node)))
                depends = []
                for c in ran:
                    given = inputs[id(c)]
                    try:
                        again = outcome(variant.enhance(given.drawing, scene=given.scene,
                                                        parameters=c.case.spec.parameters or None, items=given.items or None))
                    except EngineError:  # the operand kept a value in range (a confidence in [0, 1]): it mattered
                        again = None
                    if again != outcome(c.result):
                        depends.append(c.case.spec.name)
                found.append((b, depends))
            rules.append(RuleCoverage(rule, fired[rule.id], found))
        out.append(Coverage(path, rb.name, rules))
    return out
