"""The stage loop: a run of a compiled rule base on one drawing, stage by stage, pass by pass.

:class:`Runtime` holds the engine's durable_rules host (its rulesets registered
once) and runs drawings: for each stage a :class:`StageRun` runs its passes;
a pass (:meth:`StageRun._pass`) takes the kept lines (in later passes of a
repeating stage the focus is the lines the previous pass changed), their
candidate pairs, the items of the item targets, makes the facts its rules
could match (derived fields in numpy, gated), runs one session and hands the
activations to :class:`~hephaestos.engine.runtime.actions.Apply`.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hephaestos import geometry
from hephaestos.engine.compiler import CompiledRuleBase, CompiledStage, PlannedRule
from hephaestos.engine.items import ItemRun
from hephaestos.engine.language import CheckedRuleBase, RelationEnv, ast, evaluate, resolve_parameters
from hephaestos.engine.language.names import SCENE_NAMES
from hephaestos.engine.language.targets import GIVEN_TARGETS, ITEM_TARGETS, TARGETS
from hephaestos.engine.runtime.actions import Apply
from hephaestos.engine.runtime.errors import EngineError, where
from hephaestos.engine.runtime.facts import rows_as_facts
from hephaestos.engine.runtime.host import RuleHost
from hephaestos.engine.runtime.item_passes import item_facts, item_pass, start_items
from hephaestos.engine.runtime.lines import Lines, line_names
from hephaestos.engine.runtime.result import result
from hephaestos.models import EnhancementResult, LineDrawing, SceneContext, StageReport

__all__ = ["Runtime", "StageRun", "Pass"]

#: Scenes whose parameter values a Runtime keeps (a bound on its memory, not a tuning knob).
_SCENES_REMEMBERED = 256


def _scene_env(scene: SceneContext) -> dict[str, Any]:
    return {f"scene.{name}": getattr(scene, name) for name in SCENE_NAMES}


@dataclass
class Pass:
    """Rows and pairs of one stage pass, with their environments for evaluate."""

    rows: np.ndarray  # active rows (kept lines)
    focus: np.ndarray  # bool over rows: facts of these lines are asserted
    pairs: np.ndarray | None  # (k, 2) rows into the line table
    relations: dict[str, np.ndarray] | None
    items: dict = field(default_factory=dict)  # target -> ItemPass of this pass
    # "line", "a", "b": line name -> values on those rows (StageRun._line_values); "position": of the pairs' a lines
    values: dict = field(default_factory=dict)


class Runtime:
    """Runs a compiled rule base on drawings (one :class:`RuleHost`, its rulesets registered once).

    Parameters
    ----------
    checked : CheckedRuleBase
        The checked rule base (for parameter resolution).
    compiled : CompiledRuleBase
        The compiler's output for it; its ruleset names must be unique in the process.
    """

    def __init__(self, checked: CheckedRuleBase, compiled: CompiledRuleBase):
        self.checked = checked
        self.compiled = compiled
        self.host = RuleHost()
        self.host.register_rulesets(compiled.rulesets())
        exprs: list[ast.Expr] = []
        for stage in compiled.stages:
            for prule in stage.plan.rules:
                exprs += [d.expr for d in prule.derived]
                exprs += [a.argument for a in prule.rule.then if isinstance(a.argument, ast.Expr.__args__)]
                exprs += [a.argument.confidence for a in prule.rule.then if isinstance(a.argument, ast.HypothesisArgument)]
        self._names: dict[int, tuple[ast.Expr, set[str]]] = {}
        self._defaults: dict[str, dict[str, float]] = {}  # scene JSON -> parameter values without overrides
        self._needed = line_names(exprs) | {
            f.split("_", 1)[1] if f[:2] in ("a_", "b_") else f
            for s in compiled.stages
            for f in s.plan.line_fields + s.plan.pair_fields
        }

    def names_of(self, expr: ast.Expr) -> set[str]:
        """``line_names([expr])``, walked once per expression of the rule base rather than once per pass."""
        known = self._names.get(id(expr))
        if known is None or known[0] is not expr:  # the expression is kept, so that its id is not reused
            known = self._names[id(expr)] = (expr, line_names([expr]))
        return known[1]

    def parameters(self, scene: SceneContext, parameters: Mapping[str, Any] | None) -> dict[str, float]:
        """``resolve_parameters`` for a run, remembered per scene when there are no overrides.

        The defaults are expressions of the scene alone (its dumped fields), and a service runs one
        engine on many drawings of a few scenes; each run gets its own copy of the values.
        """
        if parameters:
            return resolve_parameters(self.checked, scene, parameters)
        key = scene.model_dump_json()
        values = self._defaults.get(key)
        if values is None:
            values = resolve_parameters(self.checked, scene, None)
            if len(self._defaults) < _SCENES_REMEMBERED:
                self._defaults[key] = values
        return dict(values)

    # ---------------------------------------------------------------- run
    def run(
        self,
        drawing: LineDrawing,
        scene: SceneContext | None = None,
        parameters: Mapping[str, Any] | None = None,
        *,
        items: Mapping[str, Any] | None = None,
    ) -> EnhancementResult:
        """Run every stage on ``drawing``; the enhanced drawing, the explanation and the hypotheses.

        ``items`` are the item tables of the item targets whose tables a caller gives
        (:data:`~hephaestos.engine.language.targets.GIVEN_TARGETS`), by target key:
        ``expected`` (the scene's expected lines, ``ExpectedLines``) and ``blob`` (bright
        blobs matched with the pothole model, ``BlobTable``). Without one, the rules for
        its target match nothing.
        """
        tables = _item_tables(items)
        rb = self.compiled.rule_base
        scene = _with_noise(scene or SceneContext(width=drawing.width, height=drawing.height), drawing)
        values = self.parameters(scene, parameters)
        env_run = {**_scene_env(scene), **values}
        radius = float(evaluate(rb.relations_radius, env_run)) if rb.relations_radius is not None else None
        table = Lines(drawing, self._needed)
        table.expected, table.directions = tables.get("expected"), list(scene.expected_directions)
        run_items = start_items(tables, rb, env_run, table)
        log: list[tuple] = []
        reports = []
        for stage in self.compiled.stages:
            reports.append(StageRun(self, stage, table, env_run, radius, log, run_items).run())
        out = result(rb, values, drawing, table, log, reports)
        out.hypotheses = run_items.store.results(table.segments_of)
        return out


def _item_tables(items: Mapping[str, Any] | None) -> dict[str, Any]:
    """The given item tables by target key, checked against the table of targets (None values dropped)."""
    tables = {key: table for key, table in (items or {}).items() if table is not None}
    for key, table in tables.items():
        if key not in GIVEN_TARGETS:
            raise ValueError(f"no item target {key!r} takes a table: expected one of {', '.join(GIVEN_TARGETS)}")
        wanted = TARGETS[key].table
        if not isinstance(table, wanted):
            raise TypeError(f"the items of target {key!r} must be a {wanted.__name__}, got {type(table).__name__}")
    return tables


class StageRun:
    """One stage over its passes."""

    def __init__(self, runtime: Runtime, stage: CompiledStage, table: Lines, env_run, radius, log, items: ItemRun):
        self.runtime, self.stage, self.table = runtime, stage, table
        self.env_run, self.radius, self.log = env_run, radius, log
        self.items = items
        self.set_in_stage: set[int] = set()  # rows whose prior this stage set
        self.fired: set[tuple] = set()  # (rule key, ids and geometry) fired in this stage
        self.facts = 0
        self.activations = 0

    def run(self) -> StageReport:
        start = time.perf_counter()
        focus_rows: np.ndarray | None = None
        passes = 0
        for number in range(1, self.stage.plan.stage.repeat + 1):
            passes = number
            changed = self._pass(number, focus_rows)
            if not len(changed) or self.stage.plan.stage.repeat == 1:
                break
            focus_rows = changed
        return StageReport(
            name=self.stage.plan.stage.name,
            passes=passes,
            facts=self.facts,
            activations=self.activations,
            seconds=time.perf_counter() - start,
        )

    # ------------------------------------------------------------ facts
    def _prepare(self, focus_rows: np.ndarray | None) -> Pass:
        """Active rows, the focus of this pass, and the candidate pairs that touch the focus."""
        t = self.table
        rows = t.kept()
        focus = np.ones(len(rows), bool) if focus_rows is None else np.isin(rows, focus_rows)
        pairs = relations = None
        if self.stage.plan.needs_pairs:
            if self.radius is None:
                rule = self.stage.plan.rules[0].rule
                raise EngineError(f"{where(rule)}: stage {self.stage.plan.stage.name} needs relations.radius")
            pairs, relations = self._all_pairs(rows)
            if not focus.all():  # later passes: only pairs of a changed line can fire or change a quantifier
                # (the pair search over all active lines costs less than any prefilter we measured, and
                # its pairs are cached: the next stage often starts with the same segments)
                changed = np.zeros(len(t), bool)
                changed[rows[focus]] = True
                sel = changed[pairs[:, 0]] | changed[pairs[:, 1]]
                pairs, relations = pairs[sel], {k: v[sel] for k, v in relations.items()}
        return Pass(rows, focus, pairs, relations)

    def _all_pairs(self, rows: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Candidate pairs of the active ``rows`` with their relations.

        While no segment moved and no line was added, the pairs of an earlier stage or pass
        restricted to the lines still active are the same pairs (rejections only remove
        lines), so they are reused rather than searched again.
        """
        t = self.table
        cache = t.pair_cache
        if cache is not None and cache[0] == t.epoch and cache[1] == self.radius:
            active = np.zeros(len(t), bool)
            active[rows] = True
            keep = active[cache[2][:, 0]] & active[cache[2][:, 1]]
            return cache[2][keep], {k: v[keep] for k, v in cache[3].items()}
        local, relations = geometry.candidate_relations(t.seg[rows], self.radius)
        pairs = rows[local]
        t.pair_cache = (t.epoch, self.radius, pairs, relations)
        return pairs, relations

    def _line_values(self, p: Pass, side: str, names: set[str]) -> dict[str, Any]:
        """``line_env`` of the pass's lines (``side`` "line") or of its pairs' a or b lines, each name once a pass.

        The line table does not change until the pass's actions run, and the rules of a stage and
        their facts read the same names on the same rows.
        """
        cache = p.values.setdefault(side, {})
        missing = {name for name in names if name not in cache}
        if missing:
            rows = p.rows if side == "line" else p.pairs[:, 0 if side == "a" else 1]
            cache.update(self.table.line_env(rows, missing))
        return {name: cache[name] for name in names if name in cache}

    def _pair_env(self, p: Pass, names: set[str]) -> dict[str, Any]:
        env = dict(p.relations)
        for side in ("a", "b"):
            for name, values in self._line_values(p, side, names).items():
                env[f"{side}.{name}"] = values
        return env

    def _relation_env(self, p: Pass, names: set[str]) -> RelationEnv:
        """The active lines' relations for ``any``/``none``/``count``: rows of pairs, by line position."""
        if "position" not in p.values:
            position = np.full(len(self.table), -1, dtype=np.int64)
            position[p.rows] = np.arange(len(p.rows))
            p.values["position"] = position[p.pairs[:, 0]]
        env = dict(p.relations)
        for name, values in self._line_values(p, "b", names).items():  # the other line of a pair is its b
            env[f"other.{name}"] = values
        return RelationEnv(p.values["position"], len(p.rows), env)

    def _derived_columns(self, p: Pass, prule: PlannedRule) -> dict[str, np.ndarray]:
        """Each derived field of ``prule`` over the stage's line rows or pairs."""
        out = {}
        for d in prule.derived:
            names = self.runtime.names_of(d.expr)
            relations = None
            if prule.rule.target == "line":
                env = {**self.env_run, **self._line_values(p, "line", names)}
                relations = self._relation_env(p, names) if d.quantified else None
                n = len(p.rows)
            else:
                env = {**self.env_run, **self._pair_env(p, names)}
                n = len(p.pairs)
            try:
                value = np.broadcast_to(np.asarray(evaluate(d.expr, env, relations=relations)), (n,))
            except Exception as error:
                raise EngineError(f"{where(prule.rule)}: cannot evaluate its condition: {error}") from error
            out[d.name] = value.astype(bool) if d.kind == "bool" else value.astype(np.float64)
        return out

    def _facts(self, p: Pass, kind: str, derived: dict[str, np.ndarray], rules: list[PlannedRule], sid: str) -> list[str]:
        """Facts of ``kind`` (line/pair) in focus that could activate some rule (gated by derived booleans), as JSON."""
        t = self.table
        if kind == "line":
            n, keep = len(p.rows), p.focus.copy()
            columns = {"lid": t.ids[p.rows]}
            fields = self.stage.plan.line_fields
            env = self._line_values(p, "line", {f if f != "lid" else "id" for f in fields})
            columns.update({f: env["id" if f == "lid" else f] for f in fields if f != "lid"})
        else:
            n = len(p.pairs)
            keep = p.focus[np.searchsorted(p.rows, p.pairs[:, 0])] | p.focus[np.searchsorted(p.rows, p.pairs[:, 1])]
            columns = {"a_lid": t.ids[p.pairs[:, 0]], "b_lid": t.ids[p.pairs[:, 1]]}
            fields = self.stage.plan.pair_fields
            keys = {f: _pair_key(f) for f in fields}
            env = self._pair_env(p, {k.split(".", 1)[1] for k in keys.values() if "." in k})
            columns.update({f: env[k] for f, k in keys.items() if f not in columns})
        gate = np.zeros(n, bool)
        for prule in rules:
            ok = np.ones(n, bool)
            for g in prule.gates:
                ok &= derived[g]
            gate |= ok
        keep &= gate
        for name, values in derived.items():
            columns[name] = values
        return rows_as_facts(kind, columns, np.flatnonzero(keep), sid)


    def _pass(self, number: int, focus_rows: np.ndarray | None) -> np.ndarray:
        p = self._prepare(focus_rows)
        sid = self.runtime.host.new_sid()
        facts: list[str] = []
        for kind in ("line", "pair"):
            rules = [r for r in self.stage.plan.rules if r.rule.target == kind]
            if not rules or (kind == "pair" and not len(p.pairs)) or (kind == "line" and not len(p.rows)):
                continue
            derived: dict[str, np.ndarray] = {}
            for prule in rules:
                derived.update(self._derived_columns(p, prule))
            facts += self._facts(p, kind, derived, rules, sid)
        p.items = {}
        for kind in ITEM_TARGETS:
            rules = [r for r in self.stage.plan.rules if r.rule.target == kind]
            if rules:
                p.items[kind] = item_pass(self, kind)
                if p.items[kind].n:
                    facts += item_facts(self, kind, rules, p.items[kind], sid)
        p.values.clear()  # the actions change the line table: what the facts were made of is stale
        self.facts += len(facts)
        got = self.runtime.host.run_session(self.stage.ruleset_name, facts, sid) if facts else {}
        self.activations += sum(len(v) for v in got.values())
        return Apply(self, p, number, got).run()


def _pair_key(fact_field: str) -> str:
    """The environment key of a pair fact field: ``a_length`` -> ``a.length``, ``a_lid`` -> ``a.id``."""
    if fact_field[:2] in ("a_", "b_"):
        name = fact_field[2:]
        return f"{fact_field[0]}.{'id' if name == 'lid' else name}"
    return fact_field


def _with_noise(scene: SceneContext, drawing) -> SceneContext:
    """``scene`` with the noise the drawing measured, where the caller gave none (rules read ``scene.noise_sigma``)."""
    update = {name: getattr(drawing, name) for name in ("noise_sigma", "gradient_noise")
              if getattr(scene, name) is None and getattr(drawing, name, None) is not None}
    return scene.model_copy(update=update) if update else scene
