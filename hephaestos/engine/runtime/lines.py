"""The columnar line table of a run: every line (input and joined) as numpy columns, and its probability.

Everything after the one pass over the input models works on these columns:
the stage loop reads the line names of the rules from them
(:meth:`Lines.line_env`), the actions write priors, evidence, statuses and
segments into them, and joins append rows.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from typing import Any

import numpy as np

from hephaestos.engine.items import ExpectedLines, direction_error, nearest_expected
from hephaestos.engine.language import ast
from hephaestos.engine.language.names import LINE_NAMES
from hephaestos.engine.language.targets import LINE_NAME_PREFIXES
from hephaestos.engine.runtime.errors import EngineError
from hephaestos.models import LineAttributes, LineDrawing

__all__ = ["Lines", "probability_of", "line_names", "KEPT", "REJECTED", "MERGED", "STATUS_NAMES", "ATTRIBUTE_COLUMNS"]

KEPT, REJECTED, MERGED = 0, 1, 2
STATUS_NAMES = ("kept", "rejected", "merged")
_EPS = 1e-6
#: Attribute kinds read into float columns (bools as 0/1, NaN where unmeasured).
ATTRIBUTE_COLUMNS = tuple(n for n, s in LINE_NAMES.items() if s.source == "attribute")


def probability_of(prior: np.ndarray, evidence: np.ndarray) -> np.ndarray:
    """sigmoid(logit(prior) + evidence); an unset prior (NaN) is 0.5 (``docs/rules.md``).

    Parameters
    ----------
    prior, evidence : (n,) ndarray
        Priors (NaN: not set) and summed log-odds.

    Returns
    -------
    (n,) ndarray
        Probabilities; a prior of exactly 0 or 1 with no evidence stays exact.

    Examples
    --------
    >>> probability_of(np.array([1.0, np.nan, 0.75]), np.array([0.0, 0.0, 0.0])).tolist()
    [1.0, 0.5, 0.75]
    """
    p = np.where(np.isnan(prior), 0.5, prior)
    clipped = np.clip(p, _EPS, 1 - _EPS)
    out = 1.0 / (1.0 + np.exp(-(np.log(clipped / (1 - clipped)) + evidence)))
    return np.where(evidence == 0, p, out)


def _attribute_columns(lines, names: list[str]) -> dict[str, np.ndarray]:
    """The float column of each attribute in ``names`` (bools as 0/1, NaN where None), in one pass over the lines."""
    if not names:
        return {}
    get = operator.attrgetter(*names) if len(names) > 1 else (lambda a, name=names[0]: (getattr(a, name),))
    # One flat list of every line's attributes: numpy converts a list of floats far faster than
    # one holding None, and a pass per attribute would read every model again.
    flat = [math.nan if v is None else v for line in lines for v in get(line.attributes)]
    table = np.array(flat, dtype=np.float64).reshape(len(lines), len(names))
    return {name: np.ascontiguousarray(table[:, k]) for k, name in enumerate(names)}


def _moments(lines) -> np.ndarray:
    """(n, 6) moments of the lines' regions, NaN rows where a line has none (or not six)."""
    given = [line.attributes.moments for line in lines]
    rows = [k for k, m in enumerate(given) if m is not None and len(m) == 6]
    out = np.full((len(lines), 6), np.nan)
    if rows:
        out[rows] = np.array([given[k] for k in rows], dtype=np.float64)
    return out


def line_names(exprs: Sequence[ast.Expr]) -> set[str]:
    """Line names read by ``exprs`` (bare, or behind ``a.``/``b.``/``other.``/``line.``, stripped)."""
    out = set()
    for expr in exprs:
        for node in ast.names(expr):
            if node.parts[-1] in LINE_NAMES and (len(node.parts) == 1 or node.parts[0] in LINE_NAME_PREFIXES):
                out.add(node.parts[-1])
    return out


class Lines:
    """Every line of one run (input and created), as numpy columns."""

    def __init__(self, drawing: LineDrawing, needed: set[str]):
        # The only pass over the input models (pydantic objects, one at a time by nature); only the
        # attributes some rule reads become columns. Everything after this works on the columns.
        lines = drawing.lines
        n = len(lines)
        self.seg = np.array([[l.x1, l.y1, l.x2, l.y2] for l in lines], dtype=np.float64).reshape(n, 4)
        self.ids = np.array([l.id for l in lines], dtype=np.int64)
        bad = ~np.isfinite(self.seg).all(axis=1)
        if bad.any():
            raise EngineError(f"line {int(self.ids[bad][0])}: endpoints must be finite numbers, got {self.seg[bad][0].tolist()}")
        self.status = np.zeros(n, dtype=np.int8)
        self.prior = np.full(n, np.nan)
        self.evidence = np.zeros(n)
        self.merged_into = np.full(n, -1, dtype=np.int64)
        self.attrs = _attribute_columns(lines, sorted(needed & set(ATTRIBUTE_COLUMNS)))
        for name in self.attrs:
            infinite = np.isinf(self.attrs[name])
            if infinite.any():  # durable_rules' JSON has no infinity; NaN is "not measured"
                row = int(np.argmax(infinite))
                raise EngineError(f"line {int(self.ids[row])}: attribute {name} is {self.attrs[name][row]}, "
                                  "not a finite number (leave it out when it was not measured)")
        self.moments = _moments(lines)
        self.attributes: list[LineAttributes] = [l.attributes for l in lines]
        self.origin = ["input"] * n
        self.sources: list[tuple[int, ...]] = [(i,) for i in self.ids.tolist()]
        self.n_input = n
        self.next_id = int(self.ids.max()) + 1 if n else 1
        self.expected: ExpectedLines | None = None  # the scene's expected lines (expected_distance, ...)
        self.directions: list[float] = []  # the scene's expected directions (direction_error)
        self.epoch = 0  # bumped whenever a segment moves or lines are added
        self.pair_cache: tuple | None = None  # (epoch, radius, pairs, relations) of the last full pairing

    def __len__(self) -> int:
        return len(self.ids)

    def probability(self) -> np.ndarray:
        """Every line's probability now (:func:`probability_of`)."""
        return probability_of(self.prior, self.evidence)

    def kept(self) -> np.ndarray:
        """Rows of the lines still kept (the active lines of a pass)."""
        return np.flatnonzero(self.status == KEPT)

    def rows_of(self, lids: np.ndarray) -> np.ndarray:
        """Row indices of line ids."""
        order = np.argsort(self.ids, kind="stable")
        return order[np.searchsorted(self.ids, lids, sorter=order)]

    def append(self, new: list[dict]) -> None:
        """Add lines made by joins (``seg``, ``id``, ``prior``, ``attributes``, ``moments``, ``sources``)."""
        if not new:
            return
        self.epoch += 1
        k = len(new)
        self.seg = np.vstack([self.seg, np.array([d["seg"] for d in new])])
        self.ids = np.concatenate([self.ids, np.array([d["id"] for d in new], dtype=np.int64)])
        self.status = np.concatenate([self.status, np.zeros(k, dtype=np.int8)])
        self.prior = np.concatenate([self.prior, np.array([d["prior"] for d in new])])
        self.evidence = np.concatenate([self.evidence, np.zeros(k)])
        self.merged_into = np.concatenate([self.merged_into, np.full(k, -1, dtype=np.int64)])
        for name in self.attrs:
            self.attrs[name] = np.concatenate([self.attrs[name], np.array([d["columns"][name] for d in new])])
        self.moments = np.vstack([self.moments, np.array([d["moments"] for d in new])])
        self.attributes += [d["attributes"] for d in new]
        self.origin += ["join"] * k
        self.sources += [d["sources"] for d in new]

    def line_env(self, rows: np.ndarray, names: set[str]) -> dict[str, Any]:
        """The values of line ``names`` (``length``, attributes, ...) on ``rows``, keyed as named."""
        env: dict[str, Any] = {}
        seg = self.seg[rows]
        for name in names:
            if name == "length":
                env[name] = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
            elif name == "direction":
                env[name] = np.degrees(np.arctan2(seg[:, 3] - seg[:, 1], seg[:, 2] - seg[:, 0])) % 180.0
            elif name == "probability":
                env[name] = probability_of(self.prior[rows], self.evidence[rows])
            elif name == "evidence":
                env[name] = self.evidence[rows]
            elif name == "status":
                env[name] = np.array(STATUS_NAMES, dtype=object)[self.status[rows]]
            elif name == "id":
                env[name] = self.ids[rows].astype(np.float64)
            elif name in self.attrs:
                env[name] = self.attrs[name][rows]
            elif name in ("expected_distance", "expected_angle"):
                distance, angle = nearest_expected(seg, self.expected)
                env["expected_distance"], env["expected_angle"] = distance, angle
            elif name == "direction_error":
                direction = np.degrees(np.arctan2(seg[:, 3] - seg[:, 1], seg[:, 2] - seg[:, 0])) % 180.0
                env[name] = direction_error(direction, self.directions)
        return env

    def segments_of(self, lids: np.ndarray) -> np.ndarray:
        """The segments of line ids ``lids`` as they are now (hypotheses are measured on them)."""
        return self.seg[self.rows_of(lids)] if len(lids) else np.zeros((0, 4))
