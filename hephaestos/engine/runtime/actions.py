"""The actions of line and pair rules, applied in the fixed order of ``docs/rules.md``.

After a stage pass's session, :class:`Apply` takes the activations durable_rules
collected and applies them rule by rule (salience descending, then file order;
within a rule by line id, pairs by (a id, b id)): set_probability,
add_evidence and reject on lines, join and connect on pairs. Every applied
action is logged for the explanation; the activations of rules for item
targets go to :func:`hephaestos.engine.runtime.item_passes.apply_item_rule`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from hephaestos import geometry
from hephaestos.engine.compiler import PlannedRule
from hephaestos.engine.items.base import geometry_keys
from hephaestos.engine.language import ast, evaluate
from hephaestos.engine.language.targets import ITEM_TARGETS
from hephaestos.engine.runtime.errors import EngineError, where
from hephaestos.engine.runtime.item_passes import apply_item_rule
from hephaestos.engine.runtime.lines import KEPT, MERGED, REJECTED, line_names, probability_of
from hephaestos.engine.runtime.result import merge_value, merged_attributes

if TYPE_CHECKING:
    from hephaestos.engine.runtime.stages import Pass, StageRun

__all__ = ["Apply"]


class Apply:
    """Applies one pass's activations in the fixed order of ``docs/rules.md``."""

    def __init__(self, stage_run: "StageRun", p: "Pass", number: int, got: dict[str, list]):
        self.s, self.p, self.number, self.got = stage_run, p, number, got
        self.t = stage_run.table
        self.touched = np.zeros(len(self.t), bool)  # rows consumed or changed in this pass
        self.changed: list[int] = []
        self.new: list[dict] = []

    def run(self) -> np.ndarray:
        prules = sorted(self.s.stage.plan.rules, key=lambda r: (-r.rule.salience, r.rule.order))
        for prule in prules:
            if prule.key in self.got:
                self._rule(prule)
        first_new = len(self.t)
        self.t.append(self.new)
        new_rows = np.arange(first_new, len(self.t))
        return np.unique(np.concatenate([np.array(self.changed, dtype=np.int64), new_rows]))

    def _rule(self, prule: PlannedRule) -> None:
        t = self.t
        if prule.rule.target in ITEM_TARGETS:
            apply_item_rule(self.s, self.p.items[prule.rule.target], prule, self.got[prule.key], self.number)
            return
        if prule.rule.target == "line":
            lids = np.unique(np.array(self.got[prule.key], dtype=np.int64))
            a, b = t.rows_of(lids), None
            geom = geometry_keys(t.seg[a])
            keys = [(prule.key, i, g) for i, g in zip(t.ids[a].tolist(), geom)]
        else:
            ab = np.array(self.got[prule.key], dtype=np.int64).reshape(-1, 2)
            ab = ab[np.lexsort((ab[:, 1], ab[:, 0]))]
            a, b = t.rows_of(ab[:, 0]), t.rows_of(ab[:, 1])
            ga, gb = geometry_keys(t.seg[a]), geometry_keys(t.seg[b])
            keys = [(prule.key, i, x, j, y) for i, j, x, y in zip(t.ids[a].tolist(), t.ids[b].tolist(), ga, gb)]
        # Python lists, not numpy arrays, in these loops over activations: numpy scalars cost more here.
        fresh = [k not in self.s.fired for k in keys]
        keys = [k for k, f in zip(keys, fresh) if f]
        fresh = np.array(fresh, dtype=bool)
        a = a[fresh]
        b = b[fresh] if b is not None else None
        for action in prule.rule.then:
            if not len(a):
                return
            if action.kind in ("join", "connect"):
                done = self._pairwise(prule, action.kind, a, b)
            else:
                done = (t.status[a] == KEPT) & ~self.touched[a]
                if b is not None:
                    done &= (t.status[b] == KEPT) & ~self.touched[b]
                self._line_action(prule, action, a[done], None if b is None else b[done])
            # Applied activations do not fire again in this stage; skipped ones are retried next pass.
            self.s.fired.update(k for k, d in zip(keys, done.tolist()) if d)


    def _value(self, prule: PlannedRule, expr: ast.Expr, a: np.ndarray, b: np.ndarray | None) -> np.ndarray:
        names = line_names([expr])
        env = dict(self.s.env_run)
        if b is None:
            env.update(self.t.line_env(a, names))
        else:
            seg = self.t.seg
            pairs = np.stack([a, b], axis=1)
            env.update(geometry.pair_relations(seg, pairs))
            for side, rows in (("a", a), ("b", b)):
                env.update({f"{side}.{k}": v for k, v in self.t.line_env(rows, names).items()})
        try:
            return np.broadcast_to(np.asarray(evaluate(expr, env), dtype=np.float64), (len(a),)).copy()
        except Exception as error:
            raise EngineError(f"{where(prule.rule)}: cannot evaluate its action: {error}") from error

    def _line_action(self, prule: PlannedRule, action: ast.Action, a: np.ndarray, b: np.ndarray | None) -> None:
        if not len(a):
            return
        t, kind = self.t, action.kind
        other = None if b is None else t.ids[b]
        if kind == "set_probability":
            values = self._value(prule, action.argument, a, b)
            bad = (values < 0) | (values > 1) | np.isnan(values)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise EngineError(
                    f"{where(prule.rule)}: set_probability gave {values[i]} for line {t.ids[a[i]]}, outside [0, 1]"
                )
            first = np.zeros(len(a), bool)
            first[np.unique(a, return_index=True)[1]] = True
            wins = first & ~np.isin(a, list(self.s.set_in_stage))
            t.prior[a[wins]] = values[wins]
            self.s.set_in_stage.update(a[wins].tolist())
            self.changed += a[wins].tolist()
            self._log(prule, kind, a, other, values, ~wins)
        elif kind == "add_evidence":
            values = self._value(prule, action.argument, a, b)
            np.add.at(t.evidence, a, values)
            self.changed += a.tolist()
            self._log(prule, kind, a, other, values)
        elif kind == "reject":
            a = np.unique(a)
            t.status[a] = REJECTED
            self.touched[a] = True
            self.changed += a.tolist()
            self._log(prule, kind, a, None, None, detail=action.argument if isinstance(action.argument, str) else None)

    def _log(self, prule, kind, rows, other, values, overridden=None, detail=None) -> None:
        """Record the activation on each of ``rows`` for the explanation."""
        n, stage, rule = len(rows), self.s.stage.plan.stage.name, prule.rule.id
        others = [None] * n if other is None else other.tolist()
        values = [None] * n if values is None else np.asarray(values, dtype=np.float64).tolist()
        overridden = [False] * n if overridden is None else np.asarray(overridden, dtype=bool).tolist()
        self.s.log.extend(
            (row, stage, self.number, rule, kind, o, v, x, detail)
            for row, o, v, x in zip(rows.tolist(), others, values, overridden)
        )

    def _pairwise(self, prule: PlannedRule, kind: str, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Joins or connects in order, skipping pairs whose lines this pass already consumed or changed.

        A loop over the pair activations, not over lines: each join or connect decides whether
        the next one may touch its lines, so they are applied one after the other.

        Returns which pairs were applied (a connect that changes nothing counts as applied).
        """
        t = self.t
        done = np.zeros(len(a), bool)
        for k, (i, j) in enumerate(zip(a.tolist(), b.tolist())):
            if t.status[i] != KEPT or t.status[j] != KEPT or self.touched[i] or self.touched[j]:
                continue
            done[k] = True
            if kind == "join":
                self._join(prule, i, j)
            else:
                self._connect(prule, i, j)
        return done

    def _join(self, prule: PlannedRule, i: int, j: int) -> None:
        t = self.t
        mi, mj = t.moments[i], t.moments[j]
        known = not (np.isnan(mi).any() or np.isnan(mj).any())
        seg, moments = geometry.join_segments(
            t.seg[i], t.seg[j], mi if known else None, mj if known else None, return_moments=True
        )
        new_id = t.next_id
        t.next_id += 1
        p = probability_of(t.prior[[i, j]], t.evidence[[i, j]])
        li, lj = np.hypot(*(t.seg[i, 2:] - t.seg[i, :2])), np.hypot(*(t.seg[j, 2:] - t.seg[j, :2]))
        columns = {name: merge_value(col[i], col[j], li, lj, name) for name, col in t.attrs.items()}
        self.new.append(
            {
                "seg": seg,
                "id": new_id,
                "prior": float(p.max()),
                "columns": columns,
                "moments": moments if moments is not None else np.full(6, np.nan),
                "attributes": merged_attributes(t.attributes[i], t.attributes[j], li, lj, moments),
                "sources": tuple(sorted(t.sources[i] + t.sources[j])),
            }
        )
        t.status[[i, j]] = MERGED
        t.merged_into[[i, j]] = new_id
        self.touched[[i, j]] = True
        for row, other in ((i, j), (j, i)):
            self.s.log.append(
                (row, self.s.stage.plan.stage.name, self.number, prule.rule.id, "join", int(t.ids[other]), None, False, f"joined into line {new_id}")
            )

    def _connect(self, prule: PlannedRule, i: int, j: int) -> None:
        t = self.t
        result = geometry.connect_segments(t.seg[i], t.seg[j])
        if result is None:
            return
        new_i, new_j = result
        if _same(new_i, t.seg[i]) and _same(new_j, t.seg[j]):
            return  # already connected: nothing to do, nothing to explain
        for row, other, new in ((i, j, new_i), (j, i, new_j)):
            old = t.seg[row].copy()
            if _same(new, old):
                detail = "unchanged"
            else:
                t.seg[row] = new
                t.epoch += 1
                self.touched[row] = True
                self.changed.append(row)
                detail = f"({_fmt(old)}) -> ({_fmt(new)})"
            self.s.log.append(
                (row, self.s.stage.plan.stage.name, self.number, prule.rule.id, "connect", int(t.ids[other]), None, False, detail)
            )


def _same(p: np.ndarray, q: np.ndarray) -> bool:
    """Two segments equal to 1e-9 px (np.allclose costs far more on four numbers)."""
    return float(np.abs(p - q).max()) <= 1e-9


def _fmt(seg: np.ndarray) -> str:
    return ", ".join(f"{v:.6g}" for v in seg)
