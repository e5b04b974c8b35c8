"""Named conditions (a rule base's ``conditions:``): a part of a condition written once and used by name.

An expert who tests the same geometry in several rules (say "another piece of
the same edge": in line, end to end, close) names it once::

    conditions:
      collinear_piece:
        when: angle < COLLINEAR and parallel_offset < COLLINEAR_OFFSET and endpoint_distance < CONTINUE
        doc: Another piece of this line's edge.

and writes ``any(collinear_piece and other.probability >= STRONG)``. The loader
replaces each bare use of the name by a fresh copy of the condition's tree
(:class:`ConditionExpander`), whose nodes keep their places in the
``conditions:`` section. The checker, the compiler and the runtime then see the
expression as if it were written out where it is used, and its names are read
there: a condition over relation names is for quantifiers and pair rules, and
an error in it points at the condition's text and names the rule that used it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

from hephaestos.engine.language.ast import (
    FUNCTIONS,
    QUANTIFIERS,
    Binary,
    Bool,
    Call,
    Compare,
    Expr,
    Location,
    Name,
    Unary,
    names,
)
from hephaestos.engine.language.errors import Diagnostic
from hephaestos.engine.language.expressions import KEYWORDS, MAX_DEPTH
from hephaestos.engine.language.names import LINE_NAMES, LINE_PREFIXES, RELATION_NAMES
from hephaestos.engine.language.targets import TARGETS

__all__ = ["Condition", "ConditionExpander", "reserved_names", "MAX_EXPANDED_NODES"]

#: Most nodes in one expression once its conditions are put in: conditions that use one another
#: several times each would otherwise multiply (ten levels of two uses: a thousand copies).
MAX_EXPANDED_NODES = 4096


class _TooLarge(Exception):
    """The expression being expanded passed :data:`MAX_DEPTH` levels or :data:`MAX_EXPANDED_NODES`."""


def reserved_names() -> frozenset[str]:
    """The names a parameter or a condition may not take: the language's own (fields, keywords, functions)."""
    reserved = set(LINE_NAMES) | set(RELATION_NAMES) | set(LINE_PREFIXES) | {"scene"} | set(KEYWORDS)
    reserved |= set(FUNCTIONS) | set(QUANTIFIERS)
    for target in TARGETS.values():
        reserved |= set(target.names) | set(target.prefixes)
    return frozenset(reserved)


@dataclass(frozen=True)
class Condition:
    """A named condition of the ``conditions:`` section: its parsed ``when`` and where its name stands."""

    name: str
    when: Expr
    loc: Location


class ConditionExpander:
    """Replaces the names of ``conditions`` in expressions by their trees, reporting through ``report``.

    A condition whose name is taken (by the language or a parameter, E505) is reported and not
    used, so the name keeps its other meaning; a cycle of conditions is reported once (E504) and
    its use stands as ``true``; :meth:`report_unused` reports the conditions no rule used (E506).
    """

    def __init__(self, conditions: list[Condition], parameters: set[str], report: Callable[[Diagnostic], None]):
        self.report = report
        self.conditions: dict[str, Condition] = {}
        taken = reserved_names()
        for c in conditions:
            if c.name in taken or c.name in parameters:
                by = "a parameter" if c.name in parameters else "a built-in name"
                report(Diagnostic.at(c.loc, "E505", f"condition name '{c.name}' is taken by {by}: choose another",
                                     length=len(c.name)))
            else:
                self.conditions[c.name] = c
        self.used: set[str] = set()
        self._cycles: set[frozenset[str]] = set()
        self._nodes = 0  # made by the current expand()

    def expand(self, expr: Expr, rule_id: str | None = None) -> Expr:
        """``expr`` with every bare condition name replaced by a fresh copy of that condition's tree."""
        if not self.conditions:
            return expr
        self._nodes = 0
        try:
            return self._expand(expr, (), rule_id, 0)
        except _TooLarge:
            message = (f"expression too large once its conditions are put in: more than {MAX_DEPTH} levels of "
                       f"operators or {MAX_EXPANDED_NODES} parts; use fewer conditions inside one another")
            self.report(Diagnostic.at(expr.loc, "E201", message, rule_id=rule_id))
            return Bool(True, loc=expr.loc)

    def _expand(self, e: Expr, inside: tuple[str, ...], rule_id: str | None, depth: int) -> Expr:
        self._nodes += 1
        if depth > MAX_DEPTH or self._nodes > MAX_EXPANDED_NODES:
            raise _TooLarge
        if isinstance(e, Name) and len(e.parts) == 1 and e.parts[0] in self.conditions:
            return self._use(e, inside, rule_id, depth)
        deeper = depth + 1
        if isinstance(e, Unary):
            return replace(e, operand=self._expand(e.operand, inside, rule_id, deeper))
        if isinstance(e, Binary):
            return replace(e, left=self._expand(e.left, inside, rule_id, deeper),
                           right=self._expand(e.right, inside, rule_id, deeper))
        if isinstance(e, Compare):
            return replace(e, operands=tuple(self._expand(x, inside, rule_id, deeper) for x in e.operands))
        if isinstance(e, Call):
            return replace(e, args=tuple(self._expand(x, inside, rule_id, deeper) for x in e.args))
        return replace(e)  # a fresh leaf: the checker records what each Name node means by its identity

    def _use(self, name: Name, inside: tuple[str, ...], rule_id: str | None, depth: int) -> Expr:
        word = name.parts[0]
        self._mark_used(word)
        if word in inside:
            cycle = inside[inside.index(word):] + (word,)
            if frozenset(cycle) not in self._cycles:
                self._cycles.add(frozenset(cycle))
                first = self.conditions[cycle[0]]
                self.report(Diagnostic.at(first.loc, "E504", "condition cycle: " + " -> ".join(cycle),
                                          rule_id=rule_id, length=len(first.name)))
            return Bool(True, loc=name.loc)
        return self._expand(self.conditions[word].when, inside + (word,), rule_id, depth)

    def _mark_used(self, word: str) -> None:
        # The condition and every one it names, also those an expansion cut short never reached.
        todo = [word]
        while todo:
            name = todo.pop()
            if name not in self.used:
                self.used.add(name)
                todo += [n.parts[0] for n in names(self.conditions[name].when)
                         if len(n.parts) == 1 and n.parts[0] in self.conditions]

    def report_unused(self) -> None:
        for c in self.conditions.values():
            if c.name not in self.used:
                self.report(Diagnostic.at(c.loc, "E506", f"condition '{c.name}' is used by no rule: use it or remove it",
                                          length=len(c.name)))
