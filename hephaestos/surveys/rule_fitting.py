"""Fit the evidence weights of a rule base to a corpus with ground truth (``hephaestos calibrate``).

A rule base that combines evidence as log-odds (``add_evidence``, ``docs/rules.md``) is a
logistic model of each line: its probability is ``sigmoid(logit(prior) + sum of terms)``. The
engine's explanation gives every term's value per line, so the weights can be fitted without
re-deriving any rule:

- each ``add_evidence`` whose expression is a product with a numeric parameter as a factor
  (``W_NFA * (...)``, ``-W_RMS * (...) / 1 px``, ``-W_CROWD``) is scaled by that parameter;
  terms sharing a weight parameter share one multiplier;
- the intercept goes into the neutral value of the first term of the form ``W * (x - P)``
  (``NFA`` of the default rule base): shifting ``P`` shifts every line's log-odds alike;
- multipliers ``m`` and intercept ``b`` are fitted by length-weighted logistic regression of the
  lines' truth labels (a detected line is true when the truth matches half its length, as
  :mod:`hephaestos.surveys.evaluation` decides), L2-regularised towards ``m = 1`` (the rule
  base's own values); twice, the second time on the explanation of the first fit, since the
  context rules fire on the probabilities the evidence stage leaves;
- the fit maximises likelihood, not the corpus F1 the rule base is judged by (after joining
  and connecting): the candidates (the start, each fit, the last fit with its intercept
  shifted) are scored with the engine on the training items and the best kept, so a fit that
  does not help is not taken.

Items are split into training and held-out by a seeded permutation; lines are detected once
and the engine is loaded once. The rule file is never rewritten: the result is a
rule-parameter set (:class:`~hephaestos.domain_db.models.RuleParameterSet`) in a fixture file,
which ``enhance --params``, ``db import`` and the service's ``parameter_set`` read.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hephaestos.domain_db.models import Fixture, RuleParameter, RuleParameterSet
from hephaestos.engine.language import ast
from hephaestos.geometry.matching import score_segments
from hephaestos.models import SceneContext
from hephaestos.surveys.corpus import CorpusItem
from hephaestos.surveys.evaluation import TRUE_FRACTION, judge_run, line_segments, summarise

__all__ = ["EvidenceModel", "PreparedItem", "Calibration", "prepare_items", "split_items", "evidence_model",
           "score_parameters", "fit_weights", "calibrate", "parameter_set", "write_parameter_set",
           "load_parameter_set"]

_SHIFTS = (-1.0, -0.5, 0.5, 1.0)  # intercept shifts (log-odds) tried around the last fit


@dataclass
class PreparedItem:
    """One corpus item with its lines detected once: what scoring and fitting need of it."""

    name: str
    drawing: Any
    truth: np.ndarray
    detected: np.ndarray
    true_line: np.ndarray
    length: np.ndarray
    raw_matched: float

    @property
    def scene(self) -> SceneContext:
        return SceneContext(width=self.drawing.width, height=self.drawing.height)


@dataclass(frozen=True)
class EvidenceModel:
    """What of a rule base can be fitted: the weight of each ``add_evidence`` and the intercept.

    ``weights[(stage, rule)]`` lists, per ``add_evidence`` action of the rule in order, the
    parameter that scales it (None: not fittable); ``groups`` are the distinct weight parameters
    (the fitted multipliers, in this order); ``intercept`` is ``(P, W, sign, divisor)`` of the
    term ``sign * W * (x - P) / divisor`` whose neutral value ``P`` carries the intercept, or None.
    """

    rule_base: str
    weights: dict[tuple[str, str], list[str | None]]
    groups: tuple[str, ...]
    intercept: tuple[str, str, float, float] | None
    units: dict[str, str]


def prepare_items(items: Sequence[CorpusItem]) -> list[PreparedItem]:
    """Detect (or read) every item's lines and label them against its truth, as ``evaluate_item`` does."""
    from hephaestos.formats.drawing import load_drawing

    prepared = []
    for item in items:
        if item.is_image:
            from hephaestos.vision.pipeline import detect_image

            drawing = detect_image(str(item.source)).to_drawing()
        else:
            drawing = load_drawing(item.source)
        truth = line_segments(load_drawing(item.truth).lines)
        detected = line_segments(drawing.lines)
        raw = score_segments(detected, truth)
        length = np.hypot(*(detected[:, 2:] - detected[:, :2]).T) if len(detected) else np.zeros(0)
        true_line = raw.detected_matched >= TRUE_FRACTION * np.maximum(length, 1e-9)
        prepared.append(PreparedItem(item.name, drawing, truth, detected, true_line, length, raw.matched_truth_length))
    return prepared


def split_items(items: Sequence[Any], holdout: float, seed: int) -> tuple[list[Any], list[Any]]:
    """(training, held-out) items: a seeded permutation, ``holdout`` of them held out (at least one each).

    Examples
    --------
    >>> split_items(list("abcdefghij"), 0.3, seed=0)
    (['a', 'b', 'd', 'f', 'h', 'i', 'j'], ['c', 'e', 'g'])
    """
    if len(items) < 2:
        raise ValueError(f"{len(items)} item(s): calibration needs at least 2 (training and held-out)")
    if not 0 < holdout < 1:
        raise ValueError(f"holdout {holdout}: give a fraction between 0 and 1")
    n_held = min(max(1, round(holdout * len(items))), len(items) - 1)
    order = np.random.default_rng(seed).permutation(len(items))
    held = set(order[:n_held].tolist())
    return ([it for k, it in enumerate(items) if k not in held], [it for k, it in enumerate(items) if k in held])


# -- which parameters the terms scale -----------------------------------------------------------

def _product(expr: ast.Expr, sign: float = 1.0) -> tuple[list[ast.Expr], float, float]:
    """(factors, sign, divisor) of ``expr`` as a product: ``-a * b / 2`` -> ([a, b], -1, 2)."""
    if isinstance(expr, ast.Unary) and expr.op == "-":
        return _product(expr.operand, -sign)
    if isinstance(expr, ast.Binary) and expr.op == "*":
        left, s, d = _product(expr.left, sign)
        right, s2, d2 = _product(expr.right)
        return left + right, s * s2, d * d2
    if isinstance(expr, ast.Binary) and expr.op == "/" and isinstance(expr.right, ast.Number) and expr.right.value:
        factors, s, d = _product(expr.left, sign)
        return factors, s, d * expr.right.value
    return [expr], sign, 1.0


def _references(rule_base: ast.RuleBase) -> dict[str, int]:
    """How often each name occurs in the rule base's expressions (conditions, actions, defaults, radii)."""
    exprs = [p.default for p in rule_base.parameters] + [rule_base.relations_radius, rule_base.expected_radius]
    for stage in rule_base.stages:
        for rule in stage.rules:
            exprs.append(rule.when)
            exprs += [a.argument for a in rule.then if isinstance(a.argument, (ast.Binary, ast.Unary, ast.Name,
                                                                                ast.Call, ast.Number))]
    counts: dict[str, int] = {}
    for e in exprs:
        for name in ast.names(e) if e is not None else ():
            counts[name.dotted] = counts.get(name.dotted, 0) + 1
    return counts


def evidence_model(rule_base: ast.RuleBase, start: Mapping[str, Any] | None = None) -> EvidenceModel:
    """The fittable weights of ``rule_base`` (at the values of ``start`` over its defaults).

    A weight must be a plain number (in the file or in ``start``) and occur only as a factor of
    ``add_evidence`` terms; a parameter used anywhere else (a condition, another default) is not
    scaled, since scaling it would change more than the terms.
    """
    values = current_values(rule_base, start)
    refs = _references(rule_base)
    weights: dict[tuple[str, str], list[str | None]] = {}
    uses: dict[str, int] = {}
    forms = []
    for stage in rule_base.stages:
        for rule in stage.rules:
            actions = [a for a in rule.then if a.kind == "add_evidence"]
            if not actions:
                continue
            row = []
            for action in actions:
                factors, sign, divisor = _product(action.argument)
                names = [f.dotted for f in factors if isinstance(f, ast.Name) and f.dotted in values]
                weight = names[0] if names else None
                row.append(weight)
                if weight is not None:
                    uses[weight] = uses.get(weight, 0) + 1
                    forms.append((weight, factors, sign, divisor))
            weights[(stage.name, rule.id)] = row
    fittable = {w for w, n in uses.items() if refs.get(w, 0) == n and values[w] != 0}
    weights = {k: [w if w in fittable else None for w in row] for k, row in weights.items()}
    groups = tuple(dict.fromkeys(w for row in weights.values() for w in row if w is not None))
    units = {p.name: p.unit or "" for p in rule_base.parameters}
    return EvidenceModel(rule_base.name, weights, groups, _intercept(forms, fittable, values, refs), units)


def _intercept(forms, fittable, values, refs) -> tuple[str, str, float, float] | None:
    """The first ``W * (x - P)`` term with ``P`` a plain number used nowhere else; without a divisor first."""
    found = []
    for weight, factors, sign, divisor in forms:
        if weight not in fittable:
            continue
        for f in factors:
            if (isinstance(f, ast.Binary) and f.op == "-" and isinstance(f.right, ast.Name)
                    and f.right.dotted in values and refs.get(f.right.dotted) == 1):
                found.append((divisor != 1.0, (f.right.dotted, weight, sign, divisor)))
    return min(found, key=lambda x: x[0])[1] if found else None


def current_values(rule_base: ast.RuleBase, start: Mapping[str, Any] | None = None) -> dict[str, float]:
    """The plain-number parameters of ``rule_base`` (in their declared units), ``start`` over the defaults."""
    values = {p.name: p.default.value for p in rule_base.parameters
              if isinstance(p.default, ast.Number) and p.default.unit in (None, p.unit)}
    for name, value in (start or {}).items():
        values.pop(name, None)
        number = _number(value)
        if number is not None:
            values[name] = number
    return values


def _number(value: Any) -> float | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value)
    try:
        return float(str(value))
    except ValueError:
        return None  # an expression, or a number with a unit: not fitted


# -- the engine's explanation as a design matrix ------------------------------------------------

def design_matrix(result, model: EvidenceModel) -> tuple[np.ndarray, np.ndarray]:
    """(X, offset): per input line, the summed terms of each weight group, and its log-odds without them."""
    column = {w: k for k, w in enumerate(model.groups)}
    decisions = [d for d in result.lines if d.origin == "input"]
    x = np.zeros((len(decisions), len(model.groups)))
    offset = np.zeros(len(decisions))
    for i, d in enumerate(decisions):
        seen: dict[tuple, int] = {}
        prior = 0.5
        for f in d.fired:
            if f.action == "set_probability" and not f.overridden and f.value is not None:
                prior = f.value
            if f.action != "add_evidence" or f.value is None:
                continue
            row = model.weights.get((f.stage, f.rule), [None])
            key = (f.stage, f.pass_number, f.rule, f.other)
            k = seen[key] = seen.get(key, -1) + 1
            weight = row[k % len(row)]
            if weight is None:
                offset[i] += f.value
            else:
                x[i, column[weight]] += f.value
        offset[i] += math.log(min(max(prior, 1e-12), 1 - 1e-12) / max(1 - prior, 1e-12))
    return x, offset


def fit_weights(x: np.ndarray, y: np.ndarray, weight: np.ndarray, offset: np.ndarray, *, l2: float = 0.01,
                intercept: bool = True, iterations: int = 50) -> tuple[np.ndarray, float]:
    """Multipliers ``m`` (L2 towards 1) and intercept ``b`` of ``P(y) = sigmoid(x @ m + b + offset)``.

    Newton's method on the ``weight``-weighted mean log-loss plus ``l2 * |m - 1|^2``.

    Examples
    --------
    >>> x = np.linspace(-3, 3, 200)[:, None]
    >>> y = (x[:, 0] * -2 + 0.5 + np.sin(np.arange(200)) > 0).astype(float)
    >>> m, b = fit_weights(x, y, np.ones(200), np.zeros(200), l2=0.0)
    >>> bool(m[0] < 0 and b > 0)
    True
    """
    n, g = x.shape
    a = np.hstack([x, np.ones((n, 1))])
    theta = np.append(np.ones(g), 0.0)
    w = weight / max(weight.sum(), 1e-12)
    prior = np.append(np.ones(g), 0.0)
    penalty = np.append(np.full(g, l2), 0.0 if intercept else 1e12)

    def loss(t):
        z = a @ t + offset
        return float(w @ (np.logaddexp(0, z) - y * z) + penalty @ (t - prior) ** 2)

    current = loss(theta)
    for _ in range(iterations):
        p = 1 / (1 + np.exp(-(a @ theta + offset)))
        grad = a.T @ (w * (p - y)) + 2 * penalty * (theta - prior)
        hess = (a * (w * p * (1 - p))[:, None]).T @ a + np.diag(2 * penalty + 1e-9)
        step = np.linalg.solve(hess, grad)
        for _ in range(30):  # halve the step until the loss falls
            trial = theta - step
            if loss(trial) <= current:
                break
            step = step / 2
        else:
            break
        done = abs(current - loss(trial)) < 1e-10
        theta, current = trial, loss(trial)
        if done:
            break
    return theta[:g], (float(theta[g]) if intercept else 0.0)


# -- scoring and the fit ------------------------------------------------------------------------

def score_parameters(engine, items: Sequence[PreparedItem], parameters: Mapping[str, Any] | None):
    """(summary, results): ``summarise`` of the items run with ``parameters`` (and ``item_f1``, each item's F1), and each item's result."""
    runs, results = [], []
    for item in items:
        result = engine.enhance(item.drawing, scene=item.scene, parameters=parameters or None)
        runs.append({"runs": [judge_run(result, item.detected, item.true_line, item.truth, item.raw_matched)]})
        results.append(result)
    return {**summarise(runs), "item_f1": [r["runs"][0]["f1"] for r in runs]}, results


def _to_parameters(model: EvidenceModel, base: Mapping[str, float], m: np.ndarray, b: float) -> dict[str, float]:
    """The parameter values of multipliers ``m`` and intercept ``b`` (over the values ``base``)."""
    out = {w: float(f"{base[w] * mk:.4g}") for w, mk in zip(model.groups, m)}
    if model.intercept is not None and b:
        neutral, weight, sign, divisor = model.intercept
        out[neutral] = float(f"{base[neutral] - b * divisor / (sign * out[weight]):.4g}")
    return out


@dataclass
class Calibration:
    """The outcome of :func:`calibrate`: the parameters and the scores before and after."""

    rule_base: str
    parameters: dict[str, Any]
    units: dict[str, str]
    start: dict[str, Any]
    multipliers: dict[str, float]
    intercept: float
    training: list[str]
    held_out: list[str]
    before: dict[str, dict]
    after: dict[str, dict]
    candidates: list[tuple[str, float]] = field(default_factory=list)
    chosen: str = "start"


def calibrate(rules: str | Path, items: Sequence[PreparedItem], *, holdout: float = 0.3, seed: int = 0,
              l2: float = 0.01, rounds: int = 2, start: Mapping[str, Any] | None = None, engine=None) -> Calibration:
    """Fit the evidence weights of rule base ``rules`` on the training items; score before and after.

    Parameters
    ----------
    rules : path
        The rule base file (never written).
    items : sequence of PreparedItem
        The corpus (:func:`prepare_items`), split by :func:`split_items` with ``holdout`` and ``seed``.
    l2 : float
        Pull of the multipliers towards the starting values (per unit of mean log-loss).
    rounds : int
        Logistic fits, each on the explanation of the previous one's run.
    start : mapping, optional
        Parameter overrides to start from (e.g. a parameter set); kept in the result.

    Raises
    ------
    ValueError
        Fewer than 2 items, or a rule base with no fittable ``add_evidence`` weight.
    """
    from hephaestos.engine.api import Engine

    engine = engine or Engine.load(rules)
    start = dict(start or {})
    model = evidence_model(engine.rule_base, start)
    if not model.groups:
        raise ValueError(f"{rules}: no add_evidence term is scaled by a plain-number parameter; nothing to fit")
    training, held_out = split_items(items, holdout, seed)
    base = current_values(engine.rule_base, start)
    y = np.concatenate([it.true_line for it in training]).astype(float)
    length = np.concatenate([it.length for it in training])
    first, results = score_parameters(engine, training, start)
    candidates = [("start", first["f1"], dict(start), np.ones(len(model.groups)), 0.0)]
    m, b = np.ones(len(model.groups)), 0.0
    for r in range(1, rounds + 1):
        x, offset = _stacked(results, model)
        x = x / np.where(m == 0, 1.0, m)  # the terms at the starting weights, whatever round ran them
        m, b = fit_weights(x, y, length, offset, l2=l2, intercept=model.intercept is not None)
        params = {**start, **_to_parameters(model, base, m, b)}
        summary, results = score_parameters(engine, training, params)
        candidates.append((f"fit {r}", summary["f1"], params, m, b))
    if model.intercept is not None:
        for shift in _SHIFTS:
            params = {**start, **_to_parameters(model, base, m, b + shift)}
            candidates.append((f"fit {rounds} {shift:+g} log-odds", score_parameters(engine, training, params)[0]["f1"],
                               params, m, b + shift))
    label, _, chosen, m_best, b_best = max(candidates, key=lambda c: c[1])  # first best: the start wins ties
    before = {"training": first, "held_out": score_parameters(engine, held_out, start)[0]}
    after = {"training": score_parameters(engine, training, chosen)[0] if label != "start" else first,
             "held_out": score_parameters(engine, held_out, chosen)[0]}
    return Calibration(model.rule_base, chosen, model.units, start, dict(zip(model.groups, m_best.tolist())), b_best,
                       [it.name for it in training], [it.name for it in held_out], before, after,
                       [(c[0], c[1]) for c in candidates], label)


def _stacked(results, model: EvidenceModel) -> tuple[np.ndarray, np.ndarray]:
    parts = [design_matrix(r, model) for r in results]
    return np.vstack([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


# -- the parameter-set file ---------------------------------------------------------------------

def parameter_set(calibration: Calibration, name: str, description: str = "") -> Fixture:
    """The calibration as a fixture of one :class:`RuleParameterSet` (``db import`` takes it)."""
    def entry(pname: str, value: Any) -> RuleParameter:
        unit = calibration.units.get(pname, "") if _number(value) is not None else ""
        note = (f"x{calibration.multipliers[pname]:.3g} of the starting value" if pname in calibration.multipliers
                else "carries the fitted intercept" if pname not in calibration.start else "the starting value")
        return RuleParameter(name=pname, value=value, unit=unit, description=note)

    held = calibration.before["held_out"]["f1"], calibration.after["held_out"]["f1"]
    description = description or (
        f"Evidence weights fitted by hephaestos calibrate on {len(calibration.training)} training items "
        f"({calibration.chosen}); held-out F1 {held[0]:.3f} -> {held[1]:.3f} on {len(calibration.held_out)} items.")
    record = RuleParameterSet(name=name, description=description, rule_base=calibration.rule_base,
                              parameters=[entry(n, v) for n, v in calibration.parameters.items()])
    return Fixture(rule_parameter_sets=[record])


def write_parameter_set(fixture: Fixture, path: str | Path) -> None:
    """Write ``fixture`` whole or not at all: JSON for ``*.json``, else YAML."""
    from hephaestos.atomic import write_atomic
    from hephaestos.domain_db.fixtures import dumps_fixture

    if str(path).lower().endswith(".json"):
        write_atomic(path, json.dumps(fixture.model_dump(mode="json"), indent=2) + "\n")
    else:
        write_atomic(path, dumps_fixture(fixture))


def load_parameter_set(path: str | Path, rule_base: str) -> tuple[str, dict[str, Any]]:
    """(set name, overrides) of the one rule-parameter set in the fixture file ``path``, for ``rule_base``.

    A number with a unit becomes ``"<number><unit>"`` (the checker converts or refuses it), as the
    service does with the domain database's sets.

    Raises
    ------
    ValueError
        The file holds no set or several, or its set is for another rule base.
    FixtureError
        The file is not a valid fixture.
    """
    from hephaestos.domain_db.fixtures import load_fixture

    sets = load_fixture(path).rule_parameter_sets
    if len(sets) != 1:
        raise ValueError(f"{path}: expected one rule-parameter set (rule_parameter_sets:), found {len(sets)}")
    record = sets[0]
    if record.rule_base != rule_base:
        raise ValueError(f"{path}: rule-parameter set '{record.name}' is for rule base '{record.rule_base}', "
                         f"not '{rule_base}'")
    out = {}
    for p in record.parameters:
        is_number = isinstance(p.value, (int, float)) and not isinstance(p.value, bool)
        out[p.name] = f"{p.value}{p.unit}" if p.unit and is_number else p.value
    return record.name, out
