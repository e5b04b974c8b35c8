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
from hephaestos.models import (
    EnhancementResult, FiredRule, Line, LineAttributes, LineDecision, LineDrawing, OutputLineSource, collector_paused,
    construct_from_columns,
)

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


_FIRED_FIELDS = ("stage", "pass_number", "rule", "action", "other", "value", "overridden", "detail")


def _fired_rules(log, n_rows: int) -> list[list[FiredRule]]:
    """Each row's FiredRule records, in the order of ``log`` (rows of ``(row, *_FIRED_FIELDS)``)."""
    fired: list[list[FiredRule]] = [[] for _ in range(n_rows)]
    if not log:
        return fired
    rows, *columns = zip(*log)
    records = construct_from_columns(FiredRule, dict(zip(_FIRED_FIELDS, columns)), len(rows))
    for row, record in zip(rows, records):
        fired[row].append(record)
    return fired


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
    with collector_paused():  # thousands of records that all live on (see collector_paused)
        return _result(rb, values, drawing, t, log, reports)


def _result(rb: ast.RuleBase, values, drawing: LineDrawing, t: Lines, log, reports) -> EnhancementResult:
    probability = t.probability()
    # Python lists: the loops below are over lines, and numpy scalars cost more than list items here.
    ids, status, merged, p = t.ids.tolist(), t.status.tolist(), t.merged_into.tolist(), probability.tolist()
    fired = _fired_rules(log, len(t))
    row_of_id = {i: r for r, i in enumerate(ids)}
    output_id = []
    for row in range(len(t)):
        final = row
        while status[final] == MERGED:  # follow chains of joins to the line that carries it now
            final = row_of_id[merged[final]]
        output_id.append(ids[final] if status[final] == KEPT else None)
    inputs = [origin == "input" for origin in t.origin]
    decisions = construct_from_columns(LineDecision, {
        "id": ids, "origin": t.origin, "probability": p, "status": [STATUS_NAMES[s] for s in status],
        "merged_into": [m if m >= 0 else None for m in merged], "output_id": output_id,
        "sources": [[] if given else list(sources) for given, sources in zip(inputs, t.sources)], "fired": fired,
    }, len(t))
    kept = np.flatnonzero(t.status == KEPT)
    kept_rows = kept.tolist()
    x1, y1, x2, y2 = t.seg[kept].T.tolist() if kept_rows else ([], [], [], [])
    lines = construct_from_columns(Line, {
        "id": [ids[r] for r in kept_rows], "x1": x1, "y1": y1, "x2": x2, "y2": y2,
        "attributes": [_with_probability(t.attributes[r], p[r]) for r in kept_rows],
    }, len(kept_rows))
    # Every field given: a field left to its default_factory costs model_construct an
    # inspect.signature of the factory, a millisecond or two per result.
    enhanced = LineDrawing.model_construct(
        width=drawing.width, height=drawing.height, lines=lines, provenance=drawing.provenance,
        noise_sigma=drawing.noise_sigma, gradient_noise=drawing.gradient_noise,
    )
    outputs = construct_from_columns(OutputLineSource, {
        "id": [ids[r] for r in kept_rows], "probability": [p[r] for r in kept_rows],
        "sources": [list(t.sources[r]) for r in kept_rows],
    }, len(kept_rows))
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
