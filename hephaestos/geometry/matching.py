"""Matching segments against ground truth: length-weighted precision and recall.

It is pure segment geometry, so the corpus evaluation of the surveys
(``hephaestos.surveys.evaluation``) and the simulation's scoring share it.
Issue 2 measures the line detector by how much of the true edge length it
finds (recall) and how much of what it finds is true (precision). Both sets
of segments are sampled at steps of at most one pixel; a sample point of one
set is matched when some segment of the other set

- lies within ``tol_px`` of it (point-to-segment distance),
- has a direction within ``tol_deg`` of the sample's own segment, and
- covers it: the point's projection falls within that segment's extent.

Recall is the matched truth length over the truth length, precision the
matched detected length over the detected length. Candidate segments come
from the uniform grid of :mod:`hephaestos.geometry.grid` (no Python loop over
points or segments), so ten thousand detected segments on a 512x512 image
score in a fraction of a second.

Examples
--------
>>> import numpy as np
>>> truth = np.array([[0.0, 0.0, 100.0, 0.0]])
>>> detected = np.array([[0.0, 1.0, 40.0, 1.0]])
>>> score = score_segments(detected, truth)
>>> round(score.recall, 3), round(score.precision, 3)
(0.4, 1.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hephaestos.geometry.grid import SegmentGrid

__all__ = ["Score", "score_segments", "segments_of"]

_CHUNK_PAIRS = 2_000_000  # candidate (point, segment) pairs tested at a time, to bound memory


@dataclass(frozen=True)
class Score:
    """Length-weighted agreement of detected segments with the truth.

    Attributes
    ----------
    precision, recall, f1 : float
        In [0, 1]. With no truth, recall is 1.0 (nothing was missed); with no
        detection, precision is 1.0 (nothing false was found); f1 is their
        harmonic mean (0.0 when both are 0).
    matched_truth_length, truth_length : float
        Truth length (px) that some detected segment matches, and all of it.
    matched_detected_length, detected_length : float
        Detected length (px) that some truth segment matches, and all of it.
    truth_matched, detected_matched : (m,) and (n,) ndarray of float64
        Matched length of each truth and each detected segment (px), in
        input order, for looking at which edges were missed.
    """

    precision: float
    recall: float
    f1: float
    matched_truth_length: float
    truth_length: float
    matched_detected_length: float
    detected_length: float
    truth_matched: np.ndarray = field(repr=False)
    detected_matched: np.ndarray = field(repr=False)


def segments_of(drawing) -> np.ndarray:
    """The (n, 4) float64 endpoints ``x1, y1, x2, y2`` of a :class:`~hephaestos.models.LineDrawing`'s lines."""
    return np.array([[ln.x1, ln.y1, ln.x2, ln.y2] for ln in drawing.lines], dtype=np.float64).reshape(-1, 4)


def score_segments(
    detected: np.ndarray,
    truth: np.ndarray,
    *,
    tol_px: float = 2.0,
    tol_deg: float = 7.5,
    step_px: float = 1.0,
) -> Score:
    """Length-weighted precision and recall of ``detected`` against ``truth``.

    Parameters
    ----------
    detected : (n, 4) array_like
        Detected segments, ``x1, y1, x2, y2`` per row (pixels).
    truth : (m, 4) array_like
        True segments, same layout.
    tol_px : float, optional
        Largest distance from a sample point to a matching segment (px,
        inclusive; default 2, issue 2).
    tol_deg : float, optional
        Largest difference of undirected directions (degrees, inclusive;
        default 7.5, issue 2).
    step_px : float, optional
        Largest spacing of the sample points along a segment (px; default 1).
        A segment of length L gets ``ceil(L / step_px)`` points at the
        centres of equal pieces, each standing for ``L / ceil(L / step_px)``.

    Returns
    -------
    Score

    Raises
    ------
    ValueError
        When an input is not (k, 4), holds a non-finite value, or a tolerance
        is not positive.

    Notes
    -----
    Segments of zero length carry no weight and match nothing.

    Examples
    --------
    >>> import numpy as np
    >>> seg = np.array([[10.0, 10.0, 60.0, 10.0]])
    >>> score_segments(seg, seg).f1
    1.0
    """
    detected = _as_segments(detected, "detected")
    truth = _as_segments(truth, "truth")
    for name, value in (("tol_px", tol_px), ("tol_deg", tol_deg), ("step_px", step_px)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"score_segments: {name} must be a positive number, got {value!r}")
    truth_matched = _matched_length(truth, detected, tol_px, tol_deg, step_px)
    detected_matched = _matched_length(detected, truth, tol_px, tol_deg, step_px)
    truth_length = float(_lengths(truth).sum())
    detected_length = float(_lengths(detected).sum())
    matched_t, matched_d = float(truth_matched.sum()), float(detected_matched.sum())
    # min(): the matched length is a sum of the same pieces in another order.
    recall = min(1.0, matched_t / truth_length) if truth_length > 0 else 1.0
    precision = min(1.0, matched_d / detected_length) if detected_length > 0 else 1.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    return Score(
        precision=precision,
        recall=recall,
        f1=f1,
        matched_truth_length=matched_t,
        truth_length=truth_length,
        matched_detected_length=matched_d,
        detected_length=detected_length,
        truth_matched=truth_matched,
        detected_matched=detected_matched,
    )


def _as_segments(array, name: str) -> np.ndarray:
    """(k, 4) float64 copy of ``array``; ValueError naming ``name`` when it is not."""
    segments = np.asarray(array, dtype=np.float64)
    if segments.size == 0:
        return np.zeros((0, 4))
    if segments.ndim != 2 or segments.shape[1] != 4:
        raise ValueError(f"score_segments: {name} must have shape (k, 4), got {segments.shape}")
    bad = ~np.isfinite(segments).all(axis=1)
    if bad.any():
        raise ValueError(f"score_segments: {name} row {int(np.argmax(bad))} holds a non-finite coordinate")
    return segments


def _lengths(segments: np.ndarray) -> np.ndarray:
    return np.hypot(segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1])


def _sample(segments: np.ndarray, step: float):
    """Sample points (N, 2), their segment (N,), unit direction (N, 2) and weight (N,) in px."""
    lengths = _lengths(segments)
    counts = np.where(lengths > 0, np.ceil(lengths / step), 0).astype(np.int64)
    owner = np.repeat(np.arange(len(segments)), counts)
    first = np.repeat(np.cumsum(counts) - counts, counts)
    t = (np.arange(counts.sum()) - first + 0.5) / np.maximum(counts[owner], 1)
    start, delta = segments[owner, :2], segments[owner, 2:] - segments[owner, :2]
    points = start + t[:, None] * delta
    direction = delta / lengths[owner, None]
    weight = lengths[owner] / counts[owner]
    return points, owner, direction, weight


def _matched_length(sampled: np.ndarray, other: np.ndarray, tol: float, tol_deg: float, step: float) -> np.ndarray:
    """Matched length (px) of each segment of ``sampled`` against the segments of ``other``."""
    out = np.zeros(len(sampled))
    points, owner, direction, weight = _sample(sampled, step)
    keep = _lengths(other) > 0
    other = other[keep]
    if len(points) == 0 or len(other) == 0:
        return out
    hit = _matched_points(points, direction, other, tol, math.cos(math.radians(tol_deg)))
    return np.bincount(owner[hit], weight[hit], len(sampled))


def _matched_points(points, direction, segments, tol: float, cos_tol: float) -> np.ndarray:
    """(N,) bool: a segment lies within ``tol``, within the angle and covers the point's projection."""
    # Cells of side 2 tol: every segment within tol of a point is among its candidates.
    grid = SegmentGrid.along(segments, max(2.0 * tol, 1e-6))
    start = segments[:, :2]
    length = _lengths(segments)
    unit = (segments[:, 2:] - start) / length[:, None]
    hit = np.zeros(len(points), bool)
    # Chunks of points, so that the candidate pairs of a dense clutter fit in memory.
    per_point = max(1, math.ceil(grid.mean_candidates()))
    chunk = max(1024, _CHUNK_PAIRS // per_point)
    slack = 1e-9 * max(1.0, float(np.abs(segments).max()))  # rounding of points placed exactly at tol or an end
    for begin in range(0, len(points), chunk):
        block = slice(begin, begin + chunk)
        p_i, s_j = grid.near(points[block])
        rel = points[block][p_i] - start[s_j]
        along = rel[:, 0] * unit[s_j, 0] + rel[:, 1] * unit[s_j, 1]
        across = np.abs(rel[:, 0] * unit[s_j, 1] - rel[:, 1] * unit[s_j, 0])
        parallel = np.abs(np.einsum("ij,ij->i", direction[block][p_i], unit[s_j]))
        ok = (across <= tol + slack) & (along >= -slack) & (along <= length[s_j] + slack)
        ok &= parallel >= cos_tol - 1e-12
        hit[begin + p_i[ok]] = True
    return hit
