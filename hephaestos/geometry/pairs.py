"""Line-pair geometry for the rule engine, in numpy (seed 000, 7.2).

The rules of the line selection program speak of the distance between two
lines, the distance between their endpoints and the angle between them, and
the linking rules join nearly collinear lines and connect nearly
perpendicular ones. durable_rules has no functions and its range joins are
slow (docs/engine.md, "How durable_rules is used"), so all of that is
measured here and handed to the Rete as relation facts:

- :func:`candidate_pairs` finds every pair of segments within a radius with the
  uniform grid of :mod:`hephaestos.geometry.grid` over their bounding boxes,
  never comparing all pairs;
- :func:`pair_relations` measures the relation fields of the rule language
  (``distance``, ``endpoint_distance``, ``angle``, ``overlap``,
  ``parallel_offset``) for many pairs at once;
- the new geometry of the ``join`` and ``connect`` actions is in
  :mod:`hephaestos.geometry.joins`.

Segments are float arrays ``[x1, y1, x2, y2]`` in pixel coordinates (x right,
y down). Angles are in degrees.
"""

from __future__ import annotations

import numpy as np

from hephaestos.geometry.grid import SegmentGrid

__all__ = [
    "candidate_pairs",
    "candidate_relations",
    "pair_relations",
    "segment_distance",
]

# Pairs measured at once by pair_relations (a few MiB of temporaries: they stay in cache).
_CHUNK_RELATIONS = 1 << 14

# The sweep of candidate_pairs tests at most this many box pairs per segment, else the grid finds them.
_SWEEP_CANDIDATES = 64

# The bounding-box pre-filter of candidate_pairs must never drop a pair whose
# exact distance equals the radius; it is widened by this relative margin so
# that rounding in the box arithmetic cannot do so. The exact test decides.
_BOX_SLACK = 1e-9


# --------------------------------------------------------------------------
# Input checks


def _as_segments(segments, name: str = "segments") -> np.ndarray:
    """``segments`` as a finite (n, 4) float64 array, or a ValueError naming it."""
    arr = np.asarray(segments, dtype=np.float64)
    if arr.size == 0:  # an empty drawing, however it is shaped
        arr = arr.reshape(0, 4)
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise ValueError(f"{name} must have shape (n, 4) [x1, y1, x2, y2], got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(arr), axis=1))[0])
        raise ValueError(f"{name}[{bad}] is not finite: {arr[bad].tolist()}")
    return arr


# --------------------------------------------------------------------------
# Distances


def _point_segment_sqdist(px, py, ax, ay, bx, by) -> np.ndarray:
    """Squared distance from points (px, py) to segments (ax, ay)-(bx, by), elementwise.

    The closest point is taken as the endpoint itself where the projection
    falls outside the segment (not ``a + 1 * (b - a)``, which can differ from
    ``b`` by rounding), so endpoint-to-endpoint distances are exact.
    """
    dx = bx - ax
    dy = by - ay
    ex = px - ax
    ey = py - ay
    dd = dx * dx + dy * dy
    # A zero-length segment gives t = 0: its one point.
    t = np.clip((ex * dx + ey * dy) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    at_b = t == 1.0
    rx = np.where(at_b, px - bx, ex - t * dx)
    ry = np.where(at_b, py - by, ey - t * dy)
    return rx * rx + ry * ry


def _orientation(ax, ay, bx, by, cx, cy) -> np.ndarray:
    """Sign of the turn a -> b -> c: +1, -1, or 0 when collinear."""
    return np.sign((bx - ax) * (cy - ay) - (by - ay) * (cx - ax))


def segment_distance(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Minimum Euclidean distance between segments, pairwise.

    Parameters
    ----------
    p, q : (k, 4) array_like
        Segments ``[x1, y1, x2, y2]``; row i of ``p`` is measured against
        row i of ``q``.

    Returns
    -------
    (k,) ndarray of float64
        The distance between the closest points of the two segments, exactly
        0.0 where they cross.

    Notes
    -----
    This is the distance of the rules of seed 000, 7.2 ("the distance between
    two lines is the minimum Euclidean distance between the two segments,
    zero where they cross", issue 3). Two segments that do not properly cross
    are closest at an endpoint of one of them, so the distance is the least
    of the four endpoint-to-segment distances; a proper crossing is detected
    by the orientation test and gives 0.

    Examples
    --------
    >>> segment_distance([[0, 0, 10, 0]], [[5, -5, 5, 5]]).tolist()
    [0.0]
    >>> segment_distance([[0, 0, 10, 0]], [[2, 3, 8, 3]]).tolist()
    [3.0]
    """
    p = _as_segments(p, "p")
    q = _as_segments(q, "q")
    if p.shape != q.shape:
        raise ValueError(f"p and q must have the same shape, got {p.shape} and {q.shape}")
    return _segment_distance(p, q)


def _segment_distance(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """:func:`segment_distance` without the input checks."""
    p1x, p1y, p2x, p2y = p.T
    q1x, q1y, q2x, q2y = q.T
    # Least of the squared distances, one square root at the end.
    d2 = np.minimum(
        np.minimum(
            _point_segment_sqdist(p1x, p1y, q1x, q1y, q2x, q2y),
            _point_segment_sqdist(p2x, p2y, q1x, q1y, q2x, q2y),
        ),
        np.minimum(
            _point_segment_sqdist(q1x, q1y, p1x, p1y, p2x, p2y),
            _point_segment_sqdist(q2x, q2y, p1x, p1y, p2x, p2y),
        ),
    )
    # The endpoint pairs too: an interior foot point next to an endpoint can
    # come out a last bit above the endpoint distance, which must bound it.
    for ex, ey in ((p1x, p1y), (p2x, p2y)):
        for fx, fy in ((q1x, q1y), (q2x, q2y)):
            d2 = np.minimum(d2, (ex - fx) ** 2 + (ey - fy) ** 2)
    d = np.sqrt(d2)
    crosses = (
        _orientation(p1x, p1y, p2x, p2y, q1x, q1y) * _orientation(p1x, p1y, p2x, p2y, q2x, q2y) < 0
    ) & (_orientation(q1x, q1y, q2x, q2y, p1x, p1y) * _orientation(q1x, q1y, q2x, q2y, p2x, p2y) < 0)
    return np.where(crosses, 0.0, d)


# --------------------------------------------------------------------------
# Candidate pairs from a uniform grid


def candidate_pairs(segments: np.ndarray, radius: float) -> np.ndarray:
    """Every ordered pair of segments within ``radius`` of each other.

    Parameters
    ----------
    segments : (n, 4) array_like
        Segments ``[x1, y1, x2, y2]``.
    radius : float
        Largest segment distance (px, >= 0) of a pair that is returned;
        a pair at exactly this distance is included.

    Returns
    -------
    (k, 2) ndarray of int64
        Pairs ``(i, j)``, ``i != j``, with ``segment_distance <= radius``,
        both orders present, sorted lexicographically.

    Notes
    -----
    The relations of the rules of seed 000, 7.2 only matter between nearby
    lines, and finding them in the Rete is slow (docs/engine.md, "How
    durable_rules is used"), so they come from the spatial index of
    :mod:`hephaestos.geometry.grid`: the segments' bounding boxes, each
    widened by ``radius / 2`` (and a rounding margin) on every side, so that
    two segments within ``radius`` have overlapping boxes, go into a
    :class:`~hephaestos.geometry.grid.SegmentGrid`, whose
    :meth:`~hephaestos.geometry.grid.SegmentGrid.overlapping_pairs` gives
    each pair of overlapping boxes once; the exact :func:`segment_distance`
    decides. With a cell of half the median box extent the work grows with
    the number of nearby pairs, i.e. linearly in n at fixed density. Up to a
    thousand or so segments a sweep along x over the same boxes finds the same
    pairs for less (no grid to build); past that the grid's linear cost wins.

    Examples
    --------
    >>> segs = [[0, 0, 10, 0], [0, 5, 10, 5], [100, 0, 110, 0]]
    >>> candidate_pairs(segs, 5.0).tolist()
    [[0, 1], [1, 0]]
    """
    segs, radius = _as_segments(segments), _as_radius(radius)
    if len(segs) < 2:
        return np.empty((0, 2), dtype=np.int64)
    i, j, _ = _close_pairs(segs, radius)
    return _both_orders_sorted(i, j, len(segs))[0]


def candidate_relations(segments: np.ndarray, radius: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``candidate_pairs(segments, radius)`` and ``pair_relations`` of them, in one go.

    The search measured the exact distance of every pair it keeps; that is the pairs'
    ``distance``, in both orders (the segment distance is symmetric to the bit: the same
    minimum of the same terms), so it is not measured again.

    Examples
    --------
    >>> pairs, rel = candidate_relations([[0, 0, 10, 0], [0, 5, 10, 5], [100, 0, 110, 0]], 5.0)
    >>> pairs.tolist(), rel["distance"].tolist()
    ([[0, 1], [1, 0]], [5.0, 5.0])
    """
    segs, radius = _as_segments(segments), _as_radius(radius)
    if len(segs) < 2:
        return np.empty((0, 2), dtype=np.int64), pair_relations(segs, np.empty((0, 2), dtype=np.int64))
    i, j, distance = _close_pairs(segs, radius)
    pairs, order = _both_orders_sorted(i, j, len(segs))
    return pairs, _chunked_relations(segs, pairs, np.concatenate([distance, distance])[order])


def _as_radius(radius) -> float:
    radius = float(radius)
    if not np.isfinite(radius) or radius < 0:
        raise ValueError(f"radius must be a finite number >= 0, got {radius}")
    return radius


def _widened_boxes(segs: np.ndarray, radius: float) -> np.ndarray:
    """(n, 4) boxes [x0, y0, x1, y1], each side pushed out by radius / 2 (plus slack)."""
    half = 0.5 * radius + _BOX_SLACK * (1.0 + radius + float(np.abs(segs).max()))
    lo = np.minimum(segs[:, :2], segs[:, 2:]) - half
    hi = np.maximum(segs[:, :2], segs[:, 2:]) + half
    return np.concatenate([lo, hi], axis=1)


def _close_pairs(segs: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unordered pairs (i < j) within ``radius``, each once, and their segment distances.

    The sweep (:func:`_swept_pairs`), or where it would test too many pairs the grid, gives the
    pairs of overlapping widened boxes (the grid a chunk at a time); the exact distance filters
    each chunk, so that the temporaries stay small.
    """
    found_i, found_j = [np.zeros(0, dtype=np.int64)], [np.zeros(0, dtype=np.int64)]
    found_d = [np.zeros(0, dtype=np.float64)]
    boxes = _widened_boxes(segs, radius)
    swept = _swept_pairs(boxes)
    for i, j in [swept] if swept is not None else SegmentGrid.of_boxes(boxes).overlapping_pairs():
        distance = _segment_distance(segs[i], segs[j])
        near = distance <= radius
        found_i.append(i[near])
        found_j.append(j[near])
        found_d.append(distance[near])
    return np.concatenate(found_i), np.concatenate(found_j), np.concatenate(found_d)


def _swept_pairs(boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Every pair (i, j) of overlapping boxes (touching counts), each once, by a sweep along x;
    None where the sweep would test more than ``_SWEEP_CANDIDATES`` pairs per box.

    The boxes sorted by their left side: each box's candidates are the boxes after it whose left
    side is not past its right side (they overlap it in x); the y test decides. Its work grows
    with the pairs overlapping in x, faster than the grid's at a fixed density, but without the
    grid's building it costs less for drawings of up to a thousand or so lines.
    """
    n = len(boxes)
    order = np.argsort(boxes[:, 0], kind="stable")
    b = boxes[order]
    count = np.searchsorted(b[:, 0], b[:, 2], side="right") - np.arange(n) - 1
    if count.sum() > _SWEEP_CANDIDATES * n:
        return None
    p = np.repeat(np.arange(n), count)
    q = p + 1 + np.arange(len(p)) - np.repeat(np.cumsum(count) - count, count)
    overlap = (b[q, 1] <= b[p, 3]) & (b[p, 1] <= b[q, 3])
    return order[p[overlap]], order[q[overlap]]


def _both_orders_sorted(i: np.ndarray, j: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(k, 2) int64 pairs (i, j) and (j, i), sorted lexicographically, and the order that sorts
    ``concatenate([(i, j), (j, i)])`` so."""
    code = np.concatenate([i * n + j, j * n + i])
    order = np.argsort(code)
    code = code[order]
    return np.stack([code // n, code % n], axis=1).astype(np.int64), order


# --------------------------------------------------------------------------
# Pair relations


def pair_relations(segments: np.ndarray, pairs: np.ndarray) -> dict[str, np.ndarray]:
    """The relation fields of the rule language for pairs of segments.

    Parameters
    ----------
    segments : (n, 4) array_like
        Segments ``[x1, y1, x2, y2]``.
    pairs : (k, 2) array_like of int
        Ordered pairs ``(a, b)`` of row indices into ``segments``.

    Returns
    -------
    dict of str to (k,) ndarray
        ``distance``
            Minimum Euclidean distance between the segments, 0 where they
            cross (:func:`segment_distance`).
        ``endpoint_distance``
            Least distance between an endpoint of a and an endpoint of b.
        ``angle``
            Acute angle between the two directions, degrees in [0, 90].
        ``overlap``
            Length (px) of the part of b whose orthogonal projection onto a's
            line falls within a. A b perpendicular to a has all or none of its
            length over a.
        ``parallel_offset``
            Distance (px) of b's midpoint from a's infinite line.
        ``near_a``, ``near_b``
            int64 0 or 1: which endpoints of a and of b are nearest each other
            (the pair that gives ``endpoint_distance``; the first in the order
            (0, 0), (0, 1), (1, 0), (1, 1) on a tie).

    Notes
    -----
    These are the measurements of the line selection and linking rules of
    seed 000, 7.2: distance between lines, distance between endpoints,
    the angle alpha between two lines; overlap and parallel offset tell two
    close parallel lines apart from collinear pieces (figure 7.4). A
    zero-length a has no direction: its overlap is 0 and its parallel offset
    is the distance from its point.

    Examples
    --------
    >>> rel = pair_relations([[0, 0, 10, 0], [5, 3, 15, 3]], [[0, 1]])
    >>> float(rel["overlap"][0]), float(rel["parallel_offset"][0]), float(rel["angle"][0])
    (5.0, 3.0, 0.0)
    """
    segs = _as_segments(segments)
    idx = np.asarray(pairs)
    if idx.size == 0:  # no pairs: empty relations
        idx = np.empty((0, 2), dtype=np.int64)
    if idx.ndim != 2 or idx.shape[1] != 2 or (idx.size and not np.issubdtype(idx.dtype, np.integer)):
        raise ValueError(f"pairs must be a (k, 2) integer array, got shape {idx.shape} dtype {idx.dtype}")
    if idx.size and (idx.min() < 0 or idx.max() >= len(segs)):
        raise ValueError(f"pairs index a segment outside 0..{len(segs) - 1}")
    return _chunked_relations(segs, idx)


def _chunked_relations(segs: np.ndarray, idx: np.ndarray, distance: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """:func:`pair_relations` of checked input; ``distance``: the pairs' segment distances, when known."""
    # In chunks, so that the temporaries stay in cache.
    parts = [
        _relations(segs[idx[k : k + _CHUNK_RELATIONS, 0]], segs[idx[k : k + _CHUNK_RELATIONS, 1]],
                   None if distance is None else distance[k : k + _CHUNK_RELATIONS])
        for k in range(0, max(len(idx), 1), _CHUNK_RELATIONS)
    ]
    return {name: np.concatenate([part[name] for part in parts]) for name in parts[0]}


def _relations(a: np.ndarray, b: np.ndarray, distance: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """:func:`pair_relations` of segments a[i] and b[i]."""
    out = {"distance": _segment_distance(a, b) if distance is None else distance, **_endpoint_relations(a, b)}
    out["angle"] = _acute_angle(a, b)
    out["overlap"] = _overlap(a, b)
    out["parallel_offset"] = _parallel_offset(a, b)
    return out


def _endpoint_relations(a: np.ndarray, b: np.ndarray) -> dict[str, np.ndarray]:
    """Least endpoint distance and which endpoints give it."""
    ends_a = a.reshape(-1, 2, 1, 2)  # (k, end of a, 1, xy)
    ends_b = b.reshape(-1, 1, 2, 2)  # (k, 1, end of b, xy)
    diff = ends_a - ends_b
    # sqrt of the sum of squares, as in _segment_distance, so that equal distances agree to the bit.
    dist = np.sqrt(diff[..., 0] ** 2 + diff[..., 1] ** 2).reshape(-1, 4)  # order (0,0) (0,1) (1,0) (1,1)
    best = np.argmin(dist, axis=1)
    return {
        "endpoint_distance": dist[np.arange(len(dist)), best],
        "near_a": (best // 2).astype(np.int64),
        "near_b": (best % 2).astype(np.int64),
    }


def _acute_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Acute angle between undirected directions, degrees in [0, 90].

    atan2(|cross|, |dot|) is exact at 0, 45 and 90 degrees and well
    conditioned everywhere, unlike differences of atan2 directions.
    """
    ax, ay = a[:, 2] - a[:, 0], a[:, 3] - a[:, 1]
    bx, by = b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]
    return np.degrees(np.arctan2(np.abs(ax * by - ay * bx), np.abs(ax * bx + ay * by)))


def _overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Length of the part of b whose projection onto a's line lies within a."""
    ax, ay = a[:, 2] - a[:, 0], a[:, 3] - a[:, 1]
    len_a = np.hypot(ax, ay)
    safe = np.where(len_a > 0, len_a, 1.0)
    ux, uy = ax / safe, ay / safe
    # Positions along a (0 at a's first endpoint) of b's two endpoints.
    t0 = (b[:, 0] - a[:, 0]) * ux + (b[:, 1] - a[:, 1]) * uy
    t1 = (b[:, 2] - a[:, 0]) * ux + (b[:, 3] - a[:, 1]) * uy
    lo, hi = np.minimum(t0, t1), np.maximum(t0, t1)
    covered = np.clip(np.minimum(hi, len_a) - np.maximum(lo, 0.0), 0.0, None)
    span = hi - lo
    len_b = np.hypot(b[:, 2] - b[:, 0], b[:, 3] - b[:, 1])
    # b across a (span 0): all of b lies over a's foot point, or none of it.
    inside = (lo >= 0) & (lo <= len_a)
    frac = np.where(span > 0, covered / np.where(span > 0, span, 1.0), inside.astype(np.float64))
    return np.where(len_a > 0, frac * len_b, 0.0)


def _parallel_offset(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of b's midpoint from a's infinite line."""
    ax, ay = a[:, 2] - a[:, 0], a[:, 3] - a[:, 1]
    len_a = np.hypot(ax, ay)
    mx = 0.5 * (b[:, 0] + b[:, 2]) - a[:, 0]
    my = 0.5 * (b[:, 1] + b[:, 3]) - a[:, 1]
    return np.where(len_a > 0, np.abs(ax * my - ay * mx) / np.where(len_a > 0, len_a, 1.0), np.hypot(mx, my))
