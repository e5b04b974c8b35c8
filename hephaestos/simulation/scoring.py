"""Scoring a line drawing against ground truth, for the tests, benchmarks and the demo.

The length-weighted matching itself (:class:`Score`, :func:`score_segments`,
:func:`segments_of`) is segment geometry and lives in
:mod:`hephaestos.geometry.matching`, where the corpus evaluation of the surveys
can use it; it is re-exported here under its old import path.
:func:`step_crossings` locates an edge in grey profiles across it.
"""

from __future__ import annotations

import numpy as np

from hephaestos.geometry.matching import Score, score_segments, segments_of

__all__ = ["Score", "score_segments", "segments_of", "step_crossings"]


def step_crossings(profiles: np.ndarray, offsets: np.ndarray, *, min_step: float = 3.0) -> np.ndarray:
    """Where each grey profile across an edge crosses halfway between its two sides.

    Parameters
    ----------
    profiles : (n, m) ndarray
        Grey values sampled across an edge, one row per point along it, at ``offsets``.
    offsets : (m,) ndarray
        Evenly spaced positions (px) across the edge, increasing.
    min_step : float, optional
        Rows whose two sides (the mean of their first and last 10 samples) differ by
        this much or less hold no edge and are left out.

    Returns
    -------
    (k,) ndarray
        The offset of each remaining row's first halfway crossing, linearly
        interpolated between the two samples around it; rows with no crossing
        give a meaningless or non-finite value that the caller filters.
    """
    a, b = profiles[:, :10].mean(axis=1), profiles[:, -10:].mean(axis=1)
    keep = np.abs(b - a) > min_step
    profiles, a, b = profiles[keep], a[keep], b[keep]
    mid = 0.5 * (a + b)
    above = (profiles - mid[:, None]) * np.sign(b - a)[:, None] > 0
    k = np.clip(np.argmax(above, axis=1), 1, len(offsets) - 1)
    rows = np.arange(len(profiles))
    y0, y1 = profiles[rows, k - 1] - mid, profiles[rows, k] - mid
    with np.errstate(invalid="ignore", divide="ignore"):
        return offsets[k - 1] + y0 / (y0 - y1) * (offsets[1] - offsets[0])
