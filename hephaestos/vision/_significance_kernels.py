"""Compiled kernels of the lines' significance; `hephaestos.vision.significance` drives them.

`_rectangle_counts` lays a grid of samples over each line's rectangle and
counts the samples whose gradient orientation agrees with the line's normal;
`_log10_binomial_tails` turns the counts into the log10 of binomial tails.
Both loop over lines (and, inside, over one line's samples or terms) and
write into arrays their caller allocates.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# A sum of terms stops when what it leaves out is below this share of it.
_RELATIVE_EPS = 1e-16
_LN10 = math.log(10.0)
_DEGREES = 180.0 / math.pi


@njit(cache=True, nogil=True, error_model="numpy")
def _rectangle_counts(orientation, magnitude, frames, across, spacing, tolerance, counts):
    """Fill ``counts`` (n, 2): the samples of each line's rectangle inside the image, and how many are aligned.

    Line r's rectangle runs along its frame (``frames[r]``: ``x1, y1, dx, dy,
    nx, ny, length`` with the left normal ``(nx, ny)``) from t = 0 to its
    length, and across it from ``across[r, 0]`` to ``across[r, 1]`` (s, + on
    the left). It is cut into ``m_t x m_s`` equal cells about ``spacing`` px
    on a side (at least one each way); a cell's sample is the pixel nearest
    its centre. A sample is aligned when the pixel has a gradient and its
    orientation (toward the darker side) lies within ``tolerance`` degrees of
    the line's normal toward its darker side, ``-(nx, ny)``.
    """
    h, w = orientation.shape
    for r in range(frames.shape[0]):
        x1, y1, dx, dy = frames[r, 0], frames[r, 1], frames[r, 2], frames[r, 3]
        nx, ny, length = frames[r, 4], frames[r, 5], frames[r, 6]
        normal = (math.atan2(-ny, -nx) * _DEGREES) % 360.0
        s_lo = across[r, 0]
        width = max(across[r, 1] - s_lo, 0.0)
        m_t = max(int(length / spacing + 0.5), 1)
        m_s = max(int(width / spacing + 0.5), 1)
        step_t, step_s = length / m_t, width / m_s
        samples = 0
        aligned = 0
        for j in range(m_t):
            t = (j + 0.5) * step_t
            for i in range(m_s):
                s = s_lo + (i + 0.5) * step_s
                column = int(math.floor(x1 + t * dx + s * nx + 0.5))
                row = int(math.floor(y1 + t * dy + s * ny + 0.5))
                if column < 0 or row < 0 or column >= w or row >= h:
                    continue
                samples += 1
                # The turn from the normal, both in [0, 360), is within the tolerance in
                # (-180, 180] or one turn of the circle away (tolerance < 180): tested
                # without branches, since whether a sample agrees is a coin toss to the
                # branch predictor, and each miss would hold up the reads of the next samples.
                turn = orientation[row, column] - normal
                within = (abs(turn) <= tolerance) | (abs(turn - 360.0) <= tolerance) | (abs(turn + 360.0) <= tolerance)
                aligned += within & (magnitude[row, column] > 0)
        counts[r, 0] = samples
        counts[r, 1] = aligned


@njit(cache=True, nogil=True, error_model="numpy")
def _log_term(n, i, log_p, log_q):
    """ln of the binomial probability ``C(n, i) p^i q^(n - i)``."""
    return math.lgamma(n + 1.0) - math.lgamma(i + 1.0) - math.lgamma(n - i + 1.0) + i * log_p + (n - i) * log_q


@njit(cache=True, nogil=True, error_model="numpy")
def _log10_tail(n, k, p):
    """log10 of ``P(X >= k)`` for X binomial with n trials of probability p (0 < p < 1).

    The terms ``t_i = C(n, i) p^i q^(n - i)`` rise to the mode
    ``floor((n + 1) p)`` and fall after it. The sum starts at the largest
    term of the tail, ``max(k, mode)``, scaled to 1, and walks away from it
    by the ratio of neighbouring terms, upward to n and downward to k, each
    way until the terms it leaves out, bounded by a geometric series, are
    below 1e-16 of the sum: only that one term takes logarithms of
    factorials (``math.lgamma``), so nothing underflows or overflows for any
    n.
    """
    if k <= 0:
        return 0.0
    if k > n:
        return -np.inf
    q = 1.0 - p
    odds = p / q
    mode = int((n + 1) * p)
    start = max(k, mode)
    total = 1.0
    term = 1.0
    for i in range(start, n):  # upward: t_{i+1} / t_i = (n - i) / (i + 1) * p / q, falling
        ratio = (n - i) / (i + 1.0) * odds
        term *= ratio
        total += term
        if ratio < 1.0 and term * ratio / (1.0 - ratio) < _RELATIVE_EPS * total:
            break
    term = 1.0
    for i in range(start, k, -1):  # downward: t_{i-1} / t_i = i / (n - i + 1) * q / p, falling
        ratio = i / ((n - i + 1.0) * odds)
        term *= ratio
        total += term
        if ratio < 1.0 and term * ratio / (1.0 - ratio) < _RELATIVE_EPS * total:
            break
    return (_log_term(n, start, math.log(p), math.log(q)) + math.log(total)) / _LN10


@njit(cache=True, nogil=True, error_model="numpy")
def _log10_binomial_tails(n, k, p, out):
    """Fill ``out`` with `_log10_tail` of every pair ``n[r], k[r]``."""
    for r in range(n.size):
        out[r] = _log10_tail(int(n[r]), int(k[r]), p)
