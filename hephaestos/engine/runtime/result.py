"""The result of a run: the enhanced drawing, the decision about every line, and a joined line's attributes.

Built once per run from the line table and the log of fired rules; every
value is one the run computed, so the models are made without validating
them again (:func:`_record`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel

from hephaestos.engine.language import ast
from hephaestos.engine.language.names import LINE_NAMES
from hephaestos.engine.runtime.lines import ATTRIBUTE_COLUMNS, KEPT, MERGED, STATUS_NAMES, Lines
from hephaestos.models import EnhancementResult, FiredRule, Line, LineAttributes, LineDecision, LineDrawing, OutputLineSource

__all__ = ["result", "merge_value", "merged_attributes"]


# Attributes that count pixels or samples: a joined line's is the sum of its parts'.
_COUNTS = frozenset({"n_pixels", "nfa_samples", "nfa_aligned"})


def merge_value(vi: float, vj: float, li: float, lj: float, name: str) -> float:
    """A joined line's attribute: counts add, measures are length-weighted means (NaN when unknown).

    ``log10_nfa`` takes the more significant (lower) of the two: a mean of
    logarithms of probabilities would mean nothing, and the union of a
    significant and a noise piece is about as significant as the first.
    """
    if name in _COUNTS:
        return vi + vj
    if name == "straight":
        return min(vi, vj)
    if name == "log10_nfa":
        return min(vi, vj) if vi == vi and vj == vj else float("nan")
    total = li + lj
    return (vi * li + vj * lj) / total if total > 0 else (vi + vj) / 2


def merged_attributes(ai: LineAttributes, aj: LineAttributes, li: float, lj: float, moments) -> LineAttributes:
    """The attributes of a joined line (see :func:`merge_value`); neighbours are the union of both."""
    values: dict[str, Any] = {}
    for name in ATTRIBUTE_COLUMNS:
        vi, vj = getattr(ai, name), getattr(aj, name)
        if vi is None or vj is None:
            continue
        merged = merge_value(float(vi), float(vj), li, lj, name)
        spec = LINE_NAMES[name]
        values[name] = bool(merged) if spec.type == "bool" else (int(merged) if name in _COUNTS else merged)
    neighbours = sorted(set(ai.neighbours or []) | set(aj.neighbours or [])) if (ai.neighbours or aj.neighbours) else None
    return LineAttributes(**values, neighbours=neighbours, moments=None if moments is None else [float(v) for v in moments])


# pydantic's own slots, set through their descriptors: cheaper than object.__setattr__ by name,
# and a run makes thousands of records.
_SET_DICT = BaseModel.__dict__["__dict__"].__set__
_SET_FIELDS_SET = BaseModel.__dict__["__pydantic_fields_set__"].__set__
_SET_EXTRA = BaseModel.__dict__["__pydantic_extra__"].__set__
_SET_PRIVATE = BaseModel.__dict__["__pydantic_private__"].__set__


def _record(cls, values: dict, extra: dict | None = None, fields_set: set | None = None):
    """A model instance from trusted values: what ``model_construct`` does, without its per-field
    default handling (every field is given), which a run's thousands of records need not pay."""
    obj = object.__new__(cls)
    _SET_DICT(obj, values)
    _SET_FIELDS_SET(obj, set(values) if fields_set is None else fields_set)
    _SET_EXTRA(obj, extra)
    _SET_PRIVATE(obj, None)
    return obj


def _with_probability(attrs: LineAttributes, p: float) -> LineAttributes:
    """``attrs.model_copy(update={"probability": p})``: an extra field of the attributes (they allow
    extras), set the way pydantic's shallow copy sets it, without its generic steps."""
    if attrs.__pydantic_private__ is not None or "probability" in LineAttributes.__pydantic_fields__:
        return attrs.model_copy(update={"probability": p})
    extra = dict(attrs.__pydantic_extra__ or {})
    extra["probability"] = p
    return _record(type(attrs), dict(attrs.__dict__), extra, attrs.__pydantic_fields_set__ | {"probability"})


def result(rb: ast.RuleBase, values, drawing: LineDrawing, t: Lines, log, reports) -> EnhancementResult:
    """The EnhancementResult of a run: the kept lines, and the decision about every line with its rules."""
    probability = t.probability()
    # Python lists: this loop is over lines, and numpy scalars cost more than list items here.
    ids, status, merged, p = t.ids.tolist(), t.status.tolist(), t.merged_into.tolist(), probability.tolist()
    row_of_id = {i: r for r, i in enumerate(ids)}
    fired: list[list[FiredRule]] = [[] for _ in range(len(t))]
    for row, stage, number, rule, action, other, value, overridden, detail in log:
        fired[row].append(
            _record(FiredRule, {
                "stage": stage, "pass_number": number, "rule": rule, "action": action, "other": other,
                "value": value, "overridden": overridden, "detail": detail,
            })
        )
    decisions = []
    for row in range(len(t)):
        final = row
        while status[final] == MERGED:  # follow chains of joins to the line that carries it now
            final = row_of_id[merged[final]]
        decisions.append(
            _record(LineDecision, {
                "id": ids[row],
                "origin": t.origin[row],
                "probability": p[row],
                "status": STATUS_NAMES[status[row]],
                "merged_into": merged[row] if merged[row] >= 0 else None,
                "output_id": ids[final] if status[final] == KEPT else None,
                "sources": list(t.sources[row]) if t.origin[row] != "input" else [],
                "fired": fired[row],
            })
        )
    kept = np.flatnonzero(t.status == KEPT)
    lines = []
    for row, (x1, y1, x2, y2) in zip(kept.tolist(), t.seg[kept].tolist()):
        attrs = _with_probability(t.attributes[row], p[row])
        lines.append(_record(Line, {"id": ids[row], "x1": x1, "y1": y1, "x2": x2, "y2": y2, "attributes": attrs}))
    # Every field given: a field left to its default_factory costs model_construct an
    # inspect.signature of the factory, a millisecond or two per result.
    enhanced = LineDrawing.model_construct(
        width=drawing.width, height=drawing.height, lines=lines, provenance=drawing.provenance,
        noise_sigma=drawing.noise_sigma, gradient_noise=drawing.gradient_noise,
    )
    outputs = [
        _record(OutputLineSource, {"id": ids[r], "probability": p[r], "sources": list(t.sources[r])})
        for r in kept.tolist()
    ]
    return EnhancementResult.model_construct(
        rule_base=rb.name,
        rule_base_version=rb.version,
        rule_base_source=rb.source,
        parameters=values,
        drawing=enhanced,
        lines=decisions,
        outputs=outputs,
        stages=reports,
        rule_base_activation=None,
        hypotheses=[],
    )
