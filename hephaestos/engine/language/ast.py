"""The typed syntax tree of a rule base (issue 3; the design in ``docs/rules.md``).

Every node is a frozen dataclass and carries ``loc``, the place in the rule
base file where its text starts (1-based line and column), so that the
checker, the compiler and the runtime can point at the text. Locations take
no part in equality or hashing: two trees are equal when their structure is,
which is what tests and caches want; compare ``node.loc`` explicitly where a
position matters.

Expression nodes
    :class:`Number`, :class:`Bool`, :class:`String`, :class:`Name`,
    :class:`Unary`, :class:`Binary`, :class:`Compare`, :class:`Call`.
Structure nodes
    :class:`Parameter`, :class:`Action`, :class:`Rule`, :class:`Stage`,
    :class:`RuleBase`.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Union

from hephaestos.engine.language.targets import HYPOTHESIS_REFERENCES, TARGET_KEYS, TargetKey
from hephaestos.engine.language.targets import TARGETS as _TARGET_TABLE

__all__ = [
    "names",
    "Location",
    "UNKNOWN_LOCATION",
    "Number",
    "Bool",
    "String",
    "Name",
    "Unary",
    "Binary",
    "Compare",
    "Call",
    "Expr",
    "Parameter",
    "Action",
    "Rule",
    "Stage",
    "RuleBase",
    "RULE_BASE_KINDS",
    "walk",
    "UNITS",
    "ARITHMETIC_OPS",
    "LOGICAL_OPS",
    "COMPARE_OPS",
    "UNARY_OPS",
    "FUNCTIONS",
    "QUANTIFIERS",
    "ACTION_KINDS",
    "PAIR_ACTIONS",
    "TARGETS",
    "TARGET_ACTIONS",
    "HYPOTHESIS_REFERENCES",
    "HypothesisArgument",
]

#: What a rule base is for (its ``kind:``): judging lines (enhance), seam hypotheses, potholes.
RULE_BASE_KINDS = ("lines", "seams", "potholes")
#: Units a number may carry: pixels, degrees, millimetres (converted to px
#: with ``scene.px_per_mm``).
UNITS: tuple[str, ...] = ("px", "deg", "mm")
ARITHMETIC_OPS: tuple[str, ...] = ("+", "-", "*", "/")
LOGICAL_OPS: tuple[str, ...] = ("and", "or")
COMPARE_OPS: tuple[str, ...] = ("<", "<=", ">", ">=", "==", "!=")
UNARY_OPS: tuple[str, ...] = ("-", "not")
#: Numeric functions of any number (>= 1) of numbers.
FUNCTIONS: tuple[str, ...] = ("min", "max", "abs", "sqrt")
#: Relation quantifiers of line rules: one boolean argument.
QUANTIFIERS: tuple[str, ...] = ("any", "none", "count")
ACTION_KINDS: tuple[str, ...] = ("set_probability", "add_evidence", "reject", "join", "connect", "assert_hypothesis", "confirm")
#: The actions each target allows (from the one table of targets).
TARGET_ACTIONS: dict[str, tuple[str, ...]] = {key: target.actions for key, target in _TARGET_TABLE.items()}
#: Actions that need ``for: pair``.
PAIR_ACTIONS: tuple[str, ...] = TARGET_ACTIONS["pair"]
#: What a rule may be ``for``: a line, an ordered pair of related lines, a line against an expected line,
#: a hypothesis, a bright blob (the keys of :data:`hephaestos.engine.language.targets.TARGETS`).
TARGETS: tuple[str, ...] = TARGET_KEYS


@dataclass(frozen=True, slots=True)
class Location:
    """A place in a rule base file: ``file``, 1-based ``line`` and ``col``."""

    file: str
    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"


#: The location of nodes built by code rather than read from a file.
UNKNOWN_LOCATION = Location("<unknown>", 0, 0)


def _loc() -> Location:
    # keyword-only, excluded from ==/hash: see the module docstring.
    return field(default=UNKNOWN_LOCATION, compare=False, kw_only=True)  # type: ignore[return-value]


# --------------------------------------------------------------- expressions
@dataclass(frozen=True, slots=True)
class Number:
    """A number literal, optionally with a unit (one of :data:`UNITS`)."""

    value: float
    unit: str | None = None
    loc: Location = _loc()


@dataclass(frozen=True, slots=True)
class Bool:
    """``true`` or ``false``."""

    value: bool
    loc: Location = _loc()


@dataclass(frozen=True, slots=True)
class String:
    """A quoted string, e.g. ``"kept"`` in ``status == "kept"``."""

    value: str
    loc: Location = _loc()


@dataclass(frozen=True, slots=True)
class Name:
    """A name, possibly dotted: ``length`` is ``("length",)``, ``a.length`` is ``("a", "length")``."""

    parts: tuple[str, ...]
    loc: Location = _loc()

    @property
    def dotted(self) -> str:
        """The name as written: parts joined by dots."""
        return ".".join(self.parts)


@dataclass(frozen=True, slots=True)
class Unary:
    """``-operand`` or ``not operand`` (``op`` in :data:`UNARY_OPS`)."""

    op: str
    operand: "Expr"
    loc: Location = _loc()


@dataclass(frozen=True, slots=True)
class Binary:
    """Arithmetic (``+ - * /``) or logical (``and``, ``or``) operation."""

    op: str
    left: "Expr"
    right: "Expr"
    loc: Location = _loc()


@dataclass(frozen=True, slots=True)
class Compare:
    """A comparison chain: ``a < b <= c`` has operands ``(a, b, c)`` and ops ``("<", "<=")``.

    It means ``a < b and b <= c``; ``len(operands) == len(ops) + 1``.
    """

    operands: tuple["Expr", ...]
    ops: tuple[str, ...]
    loc: Location = _loc()


@dataclass(frozen=True, slots=True)
class Call:
    """A function (:data:`FUNCTIONS`) or quantifier (:data:`QUANTIFIERS`) call."""

    func: str
    args: tuple["Expr", ...]
    loc: Location = _loc()


Expr = Union[Number, Bool, String, Name, Unary, Binary, Compare, Call]


def walk(expr: Expr) -> Iterator[Expr]:
    """Yield ``expr`` and every sub-expression, parents before children, left to right."""
    yield expr
    if isinstance(expr, Unary):
        yield from walk(expr.operand)
    elif isinstance(expr, Binary):
        yield from walk(expr.left)
        yield from walk(expr.right)
    elif isinstance(expr, Compare):
        for operand in expr.operands:
            yield from walk(operand)
    elif isinstance(expr, Call):
        for arg in expr.args:
            yield from walk(arg)


def names(expr: Expr) -> list[Name]:
    """Every :class:`Name` in ``expr``, in :func:`walk` order."""
    return [node for node in walk(expr) if isinstance(node, Name)]


# ----------------------------------------------------------------- structure
@dataclass(frozen=True, slots=True)
class Parameter:
    """A rule parameter: its default (a number or an expression), unit and one line of doc."""

    name: str
    default: Expr
    unit: str | None = None
    doc: str = ""
    loc: Location = _loc()


@dataclass(frozen=True, slots=True)
class Action:
    """One action of a rule's ``then`` list.

    ``kind`` is one of :data:`ACTION_KINDS`; ``argument`` is the expression of
    ``set_probability``/``add_evidence`` (and of ``confirm``, or None), the reason
    text of ``reject`` (or None), a :class:`HypothesisArgument` for
    ``assert_hypothesis``, and None for ``join``/``connect``.
    """

    kind: str
    argument: "Expr | str | HypothesisArgument | None" = None
    loc: Location = _loc()


@dataclass(frozen=True, slots=True)
class HypothesisArgument:
    """The arguments of ``assert_hypothesis``: the hypothesis ``kind`` (a word: fillet, butt,
    corner, pothole, ...), its ``confidence`` (an expression in [0, 1]) and what it ``refers_to``
    (one of :data:`HYPOTHESIS_REFERENCES`)."""

    kind: str
    confidence: Expr
    refers_to: str
    loc: Location = _loc()


@dataclass(frozen=True, slots=True)
class Rule:
    """A rule: ``when`` the condition holds for a line (or an ordered pair), do ``then``.

    ``order`` is the rule's position in the file (0-based, over all stages);
    activations are applied by salience descending, then order. ``when`` is
    None for a rule without a condition (it matches every fact).
    """

    id: str
    description: str
    salience: int
    order: int
    target: TargetKey
    when: Expr | None
    then: tuple[Action, ...]
    loc: Location = _loc()


@dataclass(frozen=True, slots=True)
class Stage:
    """A stage: rules that see one snapshot of the drawing; ``repeat`` passes at most."""

    name: str
    description: str
    rules: tuple[Rule, ...]
    repeat: int = 1
    loc: Location = _loc()


@dataclass(frozen=True, slots=True)
class RuleBase:
    """A whole rule base file.

    ``parameters`` keep file order; ``relations_radius`` bounds the segment
    distance of candidate pairs (None: the rule base uses no relations);
    ``expected_radius`` bounds the distance of a detected line from the
    expected lines it is related to (rules ``for: expected``);
    ``source`` is the path the rule base was read from; ``declared_kind`` the
    file's ``kind:`` (None when it declares none: :mod:`hephaestos.engine.kinds` infers it).
    """

    name: str
    version: str
    description: str
    parameters: tuple[Parameter, ...]
    relations_radius: Expr | None
    stages: tuple[Stage, ...]
    source: str
    expected_radius: Expr | None = None
    loc: Location = _loc()
    declared_kind: str | None = None

    def parameter(self, name: str) -> Parameter:
        """The parameter called ``name``; KeyError when there is none."""
        for parameter in self.parameters:
            if parameter.name == name:
                return parameter
        raise KeyError(name)

    @property
    def rules(self) -> tuple[Rule, ...]:
        """All rules of all stages, in file order."""
        return tuple(rule for stage in self.stages for rule in stage.rules)
