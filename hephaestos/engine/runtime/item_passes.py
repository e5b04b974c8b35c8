"""The item passes: rules for the item targets (expected lines, blobs, hypotheses) in a stage pass.

Rules ``for: expected``, ``for: blob`` and ``for: hypothesis`` match facts keyed
``k``, the item's row in this pass (``docs/rules.md``, "Hypotheses"). Each
target's entry in :data:`~hephaestos.engine.language.targets.TARGETS` builds its
items from the run's :class:`~hephaestos.engine.items.ItemRun`; here they are
turned into facts like line facts (derived fields in numpy, gated), and the
activations that come back are applied (assert_hypothesis, confirm, reject) in
the same fixed order as the line actions, once per stage per item.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from hephaestos.engine.compiler import CompiledStage, PlannedRule
from hephaestos.engine.items import HypothesisStore, ItemPass, ItemRun
from hephaestos.engine.language import ast, evaluate
from hephaestos.engine.language.targets import TARGETS
from hephaestos.engine.runtime.errors import EngineError, where
from hephaestos.engine.runtime.facts import rows_as_facts

if TYPE_CHECKING:
    from hephaestos.engine.runtime.lines import Lines
    from hephaestos.engine.runtime.stages import StageRun

__all__ = ["start_items", "item_pass", "item_facts", "apply_item_rule"]


def start_items(tables: Mapping[str, Any], rb: ast.RuleBase, env_run: Mapping[str, Any], lines: "Lines") -> ItemRun:
    """The items of a run: the caller's ``tables`` (by target key), no hypotheses yet, the item radii in px."""
    radii = {t.radius: _radius(getattr(rb, t.radius), env_run, t.radius) for t in TARGETS.values() if t.radius}
    return ItemRun(lines, dict(tables), HypothesisStore.for_tables(tables), radii)


def _radius(expr: ast.Expr | None, env_run: Mapping[str, Any], key: str) -> float | None:
    if expr is None:
        return None
    value = float(evaluate(expr, env_run))
    if not np.isfinite(value) or value < 0:
        raise EngineError(f"{expr.loc}: relations.{key} is {value}, not a distance >= 0 px")
    return value


def item_names(stage: CompiledStage, kind: str) -> set[str]:
    """The names (as written) of target ``kind`` that the stage's rules for it read: tests, derived fields,
    action values; parameters and ``scene.*`` are not the items' to give."""
    names: set[str] = set()
    for prule in stage.plan.rules:
        if prule.rule.target != kind:
            continue
        exprs = [d.expr for d in prule.derived]
        for action in prule.rule.then:
            arg = action.argument
            exprs.append(arg.confidence if isinstance(arg, ast.HypothesisArgument) else arg)
        for expr in exprs:
            if isinstance(expr, ast.Expr.__args__):
                names |= {n.dotted for n in ast.names(expr) if n.parts[0] != "scene"}
    names |= {f.replace("__", ".") for f in stage.plan.item_fields.get(kind, ())}
    target = TARGETS[kind]
    return {n for n in names if n in target.names or ("." in n and n.split(".", 1)[0] in target.prefixes)}


def item_pass(s: "StageRun", kind: str) -> ItemPass:
    """The items of ``kind`` for this pass, with the columns its rules read."""
    return TARGETS[kind].build(s.items, item_names(s.stage, kind))


def item_facts(s: "StageRun", kind: str, rules: list[PlannedRule], items: ItemPass, sid: str) -> list[str]:
    """Facts of the items of ``kind`` (``k``: the item's row) in session ``sid``, gated like line facts, as JSON."""
    env = {**s.env_run, **items.env}
    columns: dict[str, Any] = {"k": np.arange(items.n)}
    for f in s.stage.plan.item_fields.get(kind, ()):
        columns[f] = np.broadcast_to(np.asarray(env[f.replace("__", ".")]), (items.n,))
    gate = np.zeros(items.n, bool)
    for prule in rules:
        ok = np.ones(items.n, bool)
        for d in prule.derived:
            try:
                value = np.broadcast_to(np.asarray(evaluate(d.expr, env)), (items.n,))
            except Exception as error:
                raise EngineError(f"{where(prule.rule)}: cannot evaluate its condition: {error}") from error
            columns[d.name] = value.astype(bool) if d.kind == "bool" else value.astype(np.float64)
        for g in prule.gates:
            ok &= columns[g]
        gate |= ok
    return rows_as_facts(kind, columns, np.flatnonzero(gate), sid)


def apply_item_rule(s: "StageRun", items: ItemPass, prule: PlannedRule, got: list, number: int) -> None:
    """assert_hypothesis, confirm and reject on the items (rows ``got``) a rule for an item target matched."""
    target = TARGETS[prule.rule.target]
    ks = np.unique(np.array(got, dtype=np.int64))
    fresh = np.array([(prule.key, *items.identity[k]) not in s.fired for k in ks.tolist()], dtype=bool)
    ks = ks[fresh]
    if not len(ks):
        return
    env = {**s.env_run}
    for name, col in items.env.items():
        env[name] = col[ks] if isinstance(col, np.ndarray) and col.shape[:1] == (items.n,) else col
    store = s.items.store
    rule = {"stage": s.stage.plan.stage.name, "pass_number": number, "rule": prule.rule.id}
    for action in prule.rule.then:
        arg = action.argument
        if action.kind == "assert_hypothesis":
            values = _checked(prule, "assert_hypothesis", _item_value(prule, arg.confidence, env, len(ks)))
            lines = None if items.lines is None else items.lines[ks]
            store.assert_(arg.kind, arg.refers_to or target.references[0], items.pieces[ks], items.blobs[ks], lines,
                          values, rule)
        elif action.kind == "confirm":
            values = None if arg is None else _checked(prule, "confirm", _item_value(prule, arg, env, len(ks)))
            store.confirm([items.records[k] for k in ks.tolist()], values, rule)
        elif action.kind == "reject":
            store.reject([items.records[k] for k in ks.tolist()], arg if isinstance(arg, str) else None, rule)
    s.fired.update((prule.key, *items.identity[k]) for k in ks.tolist())


def _item_value(prule: PlannedRule, expr: ast.Expr, env: Mapping[str, Any], n: int) -> np.ndarray:
    try:
        return np.broadcast_to(np.asarray(evaluate(expr, env), dtype=np.float64), (n,)).copy()
    except Exception as error:
        raise EngineError(f"{where(prule.rule)}: cannot evaluate its action: {error}") from error


def _checked(prule: PlannedRule, what: str, values: np.ndarray) -> np.ndarray:
    """A confidence in [0, 1], else EngineError naming the rule."""
    bad = (values < 0) | (values > 1) | np.isnan(values)
    if bad.any():
        raise EngineError(f"{where(prule.rule)}: {what} gave the confidence {values[bad][0]}, outside [0, 1]")
    return values
