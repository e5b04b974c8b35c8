"""A numpy evaluator of expression trees (parameters, lifted conditions, quantifiers).

``evaluate(expr, env)`` computes an expression for one line or for N lines at
once: ``env`` maps names as written (``"length"``, ``"a.probability"``,
``"scene.px_per_mm"``, parameter names) to scalars or to arrays of one common
length, and numpy broadcasting does the rest; no Python loop over lines.

Missing attribute values (``None`` in ``env``, or in an object array, or NaN)
make conditions *unknown*, in three-valued (Kleene) logic as in SQL:
``contrast > 5`` and ``not (contrast > 5)`` are both unknown for an
unmeasured contrast, ``unknown and false`` is false, ``unknown or true`` is
true, and a condition holds only when it is known true. ``min`` and ``max``
ignore a missing value; other arithmetic with one is missing.

The quantifiers ``any``, ``none`` and ``count`` run over a line's relations:
:class:`RelationEnv` gives, for M relation rows, the index (0..N-1) of the
line each row belongs to and the row-wise values of the relation fields and
``other.<name>``; line names inside the quantifier are gathered to the rows,
and the per-line result is a ``bincount`` over the rows.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from hephaestos.engine.language.ast import Binary, Bool, Call, Compare, Expr, Name, Number, String, Unary
from hephaestos.engine.language.errors import EvaluationError

__all__ = ["RelationEnv", "evaluate"]

Value = Any  # float | bool | str | numpy.ndarray


@dataclass(frozen=True)
class RelationEnv:
    """The relations of N lines as M rows.

    Parameters
    ----------
    index : (M,) int ndarray
        For each row, the position (0..size-1) of its line in the line arrays of ``env``.
    size : int
        N, the number of lines.
    env : mapping
        Row-wise values: relation fields (``distance``, ``angle``, ...) and ``other.<name>``.
    """

    index: np.ndarray
    size: int
    env: Mapping[str, Value]


class _Gathered(Mapping):
    """The line env seen from relation rows: row values first, line arrays gathered by index."""

    def __init__(self, lines: Mapping[str, Value], relations: RelationEnv):
        self.lines = lines
        self.relations = relations

    def __getitem__(self, key: str) -> Value:
        if key in self.relations.env:
            return self.relations.env[key]
        value = self.lines[key]
        if isinstance(value, np.ndarray) and value.ndim == 1 and len(value) == self.relations.size:
            return value[self.relations.index]
        return value

    def __iter__(self):
        return iter({**self.lines, **self.relations.env})

    def __len__(self) -> int:
        return len(set(self.lines) | set(self.relations.env))


_ARITHMETIC = {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.divide}
_COMPARE = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal, "==": np.equal, "!=": np.not_equal}
_FUNCTIONS = {
    "min": lambda *xs: functools.reduce(np.fmin, xs),
    "max": lambda *xs: functools.reduce(np.fmax, xs),
    "abs": np.abs,
    "sqrt": np.sqrt,
}


def evaluate(expr: Expr, env: Mapping[str, Value], *, relations: RelationEnv | None = None) -> Value:
    """Evaluate ``expr`` over ``env``.

    Parameters
    ----------
    expr : Expr
        A checked expression tree.
    env : mapping of str to scalar or (N,) ndarray
        Values of the names the expression reads, by dotted name; ``scene.px_per_mm``
        when the expression has ``mm`` numbers.
    relations : RelationEnv, optional
        Needed by ``any``/``none``/``count``.

    Returns
    -------
    float, bool, str or ndarray
        A scalar when every name read is a scalar, else an (N,) array.

    Raises
    ------
    EvaluationError
        A name has no value in ``env``, ``mm`` without a known ``scene.px_per_mm``,
        or a quantifier without ``relations``; located at the expression's text.

    Examples
    --------
    >>> from hephaestos.engine.language import parse_expression
    >>> import numpy as np
    >>> evaluate(parse_expression("20 <= length <= MAX"), {"length": np.array([10.0, 20.0, 50.0, 60.0]), "MAX": 50})
    array([False,  True,  True, False])
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        value = _eval(expr, env, relations)
    if _is_condition(expr) or (isinstance(expr, Name) and _is_boolean(env.get(expr.dotted))):
        value = _holds(value)
    return _scalar(value)


def _is_boolean(raw: Value) -> bool:
    """A boolean attribute's value: bool, a bool array, or an object array of bools and None."""
    if isinstance(raw, (bool, np.bool_)):
        return True
    if isinstance(raw, np.ndarray) and raw.dtype == object:
        present = raw[~np.equal(raw, None)]
        return bool(len(present)) and isinstance(present[0], (bool, np.bool_))
    return isinstance(raw, np.ndarray) and raw.dtype == bool


def _is_condition(e: Expr) -> bool:
    """Whether ``e`` is a condition by its form (the checker guarantees the rest)."""
    if isinstance(e, Binary):
        return e.op in ("and", "or")
    if isinstance(e, Unary):
        return e.op == "not"
    if isinstance(e, Call):
        return e.func in ("any", "none")
    return isinstance(e, (Compare, Bool))


def _scalar(value: Value) -> Value:
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.floating | np.integer):
        return float(value)
    return value


# Conditions are evaluated in three-valued (Kleene) logic, as SQL does: a truth value is
# true, false or unknown (it reads a missing value). Then `not (x > 5)` is unknown for a
# missing x, like its rewrite `x <= 5`, so the compiler may push `not` inwards without
# changing the meaning; a condition holds only when it is known true. A fully known truth
# value is a bool (array), the fast common case; one with unknowns is a float array of
# 1.0 / 0.0 / NaN.
def _known(value: Value) -> bool:
    return isinstance(value, (bool, np.bool_)) or (isinstance(value, np.ndarray) and value.dtype == bool)


def _tri(value: Value) -> Value:
    """A condition operand as a truth value: bool when known everywhere, else 1.0 / 0.0 / NaN."""
    if _known(value):
        return value
    value = np.asarray(value, dtype=float)
    unknown = np.isnan(value)
    if not unknown.any():
        return value != 0
    return np.where(unknown, np.nan, (value != 0).astype(float))


def _holds(value: Value) -> Value:
    """Known true: unknown counts as false."""
    value = _tri(value)
    return value if _known(value) else value == 1.0


def _not(value: Value) -> Value:
    value = _tri(value)
    return np.logical_not(value) if _known(value) else 1.0 - value


def _and(left: Value, right: Value) -> Value:
    left, right = _tri(left), _tri(right)
    if _known(left) and _known(right):
        return np.logical_and(left, right)
    false = (left == 0) | (right == 0)
    return np.where(false, 0.0, np.where(np.isnan(left) | np.isnan(right), np.nan, 1.0))


def _or(left: Value, right: Value) -> Value:
    left, right = _tri(left), _tri(right)
    if _known(left) and _known(right):
        return np.logical_or(left, right)
    true = (left == 1) | (right == 1)
    return np.where(true, 1.0, np.where(np.isnan(left) | np.isnan(right), np.nan, 0.0))


def _missing(value: Value) -> Value:
    """Where a number is missing (NaN); strings and booleans are never missing here."""
    if isinstance(value, float) or (isinstance(value, np.ndarray) and value.dtype.kind == "f"):
        return np.isnan(value)
    return False


def _compare(op: str, left: Value, right: Value) -> Value:
    left, right = _cmp(left), _cmp(right)
    result = _COMPARE[op](left, right)
    missing = _missing(left) | _missing(right)
    if not np.any(missing):
        return result
    return np.where(missing, np.nan, np.asarray(result, dtype=float))


def _eval(e: Expr, env: Mapping[str, Value], rel: RelationEnv | None) -> Value:
    if isinstance(e, Number):
        return e.value * _px_per_mm(e, env) if e.unit == "mm" else e.value
    if isinstance(e, (Bool, String)):
        return e.value
    if isinstance(e, Name):
        return _lookup(e, env)
    if isinstance(e, Unary):
        operand = _eval(e.operand, env, rel)
        return np.negative(operand) if e.op == "-" else _not(operand)
    if isinstance(e, Binary):
        left, right = _eval(e.left, env, rel), _eval(e.right, env, rel)
        if e.op in ("and", "or"):
            return (_and if e.op == "and" else _or)(left, right)
        return _ARITHMETIC[e.op](left, right)
    if isinstance(e, Compare):
        values = [_eval(operand, env, rel) for operand in e.operands]
        return functools.reduce(_and, [_compare(op, values[i], values[i + 1]) for i, op in enumerate(e.ops)])
    return _call(e, env, rel)


def _cmp(value: Value) -> Value:
    # object arrays of strings compare elementwise with a str; lists become arrays.
    return np.asarray(value) if isinstance(value, list) else value


def _lookup(name: Name, env: Mapping[str, Value]) -> Value:
    try:
        value = env[name.dotted]
    except KeyError:
        raise EvaluationError(name.loc, f"no value for '{name.dotted}'") from None
    if value is None:
        return np.nan
    if isinstance(value, np.ndarray) and value.dtype == object:
        return _fill_missing(value)
    return value


def _fill_missing(value: np.ndarray) -> np.ndarray:
    """An object array with None for missing values as a float array with NaN there.

    Strings (``status``) stay as they are; booleans become 1.0 / 0.0 (NaN: unknown).
    """
    missing = np.equal(value, None)
    if len(value) and not missing.all() and isinstance(value[~missing][0], str):
        return value
    return np.where(missing, np.nan, value).astype(float)


def _px_per_mm(e: Number, env: Mapping[str, Value]) -> float:
    scale = env.get("scene.px_per_mm")
    if scale is None or not np.all(np.isfinite(scale)):
        raise EvaluationError(e.loc, f"{e.value:g} mm needs scene.px_per_mm, which the scene context does not give")
    return scale


def _call(e: Call, env: Mapping[str, Value], rel: RelationEnv | None) -> Value:
    if e.func in _FUNCTIONS:
        return _FUNCTIONS[e.func](*[_eval(arg, env, rel) for arg in e.args])
    if rel is None:
        raise EvaluationError(e.loc, f"'{e.func}(...)' needs the line's relations")
    cond = _eval(e.args[0], _Gathered(env, rel), None)
    cond = np.broadcast_to(_holds(cond), rel.index.shape)  # rows where it is unknown do not count
    counts = np.bincount(rel.index[cond], minlength=rel.size)
    if e.func == "count":
        return counts.astype(float)
    return counts > 0 if e.func == "any" else counts == 0
