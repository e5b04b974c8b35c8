"""A numpy evaluator of expression trees (parameters, lifted conditions, quantifiers).

``evaluate(expr, env)`` computes an expression for one line or for N lines at
once: ``env`` maps names as written (``"length"``, ``"a.probability"``,
``"scene.px_per_mm"``, parameter names) to scalars or to arrays of one common
length, and numpy broadcasting does the rest; no Python loop over lines.

Missing attribute values (``None`` in ``env``, or in an object array) are
NaN for numbers, so a comparison with an unmeasured attribute is false and
``not`` of it is true; a missing boolean (``straight``) is false.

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
        return _scalar(_eval(expr, env, relations))


def _scalar(value: Value) -> Value:
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.floating | np.integer):
        return float(value)
    return value


def _eval(e: Expr, env: Mapping[str, Value], rel: RelationEnv | None) -> Value:
    if isinstance(e, Number):
        return e.value * _px_per_mm(e, env) if e.unit == "mm" else e.value
    if isinstance(e, (Bool, String)):
        return e.value
    if isinstance(e, Name):
        return _lookup(e, env)
    if isinstance(e, Unary):
        operand = _eval(e.operand, env, rel)
        return np.negative(operand) if e.op == "-" else np.logical_not(_truth(operand))
    if isinstance(e, Binary):
        left, right = _eval(e.left, env, rel), _eval(e.right, env, rel)
        if e.op == "and":
            return np.logical_and(_truth(left), _truth(right))
        if e.op == "or":
            return np.logical_or(_truth(left), _truth(right))
        return _ARITHMETIC[e.op](left, right)
    if isinstance(e, Compare):
        values = [_eval(operand, env, rel) for operand in e.operands]
        results = [_COMPARE[op](_cmp(values[i]), _cmp(values[i + 1])) for i, op in enumerate(e.ops)]
        return functools.reduce(np.logical_and, results)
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
    """An object array with None for missing values as a float (NaN) or bool (False) array.

    Strings (``status``) stay as they are; the kind is read from the first value present.
    """
    missing = np.equal(value, None)
    present = value[~missing]
    if not len(present):
        return np.full(value.shape, np.nan)
    if isinstance(present[0], str):
        return value
    if isinstance(present[0], (bool, np.bool_)):
        return np.where(missing, False, value).astype(bool)
    return np.where(missing, np.nan, value).astype(float)


def _truth(value: Value) -> Value:
    """Truth of a condition operand: a missing value (NaN) is false, not true as numpy would have it."""
    if isinstance(value, float) or (isinstance(value, np.ndarray) and value.dtype.kind == "f"):
        return np.where(np.isnan(value), False, value != 0)
    return value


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
    cond = np.broadcast_to(np.asarray(_truth(cond), dtype=bool), rel.index.shape)
    counts = np.bincount(rel.index, weights=cond, minlength=rel.size) if len(rel.index) else np.zeros(rel.size)
    if e.func == "count":
        return counts
    return counts > 0 if e.func == "any" else counts == 0
