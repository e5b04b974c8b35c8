"""How unlikely each line is to be noise: the a-contrario number of false alarms.

After Desolneux, Moisan and Morel, as the LSD detector of Grompone von Gioi
et al. uses it (docs/references.md): under the background model, pure
noise, the gradient orientations of well-separated pixels are independent
and uniform on the circle, so each agrees with a given direction within
+-tolerance degrees with probability ``p = 2 tolerance / 360``. A rectangle
of n samples of which k agree is then as unlikely as the binomial tail
``P(X >= k)``, and its number of false alarms is

    NFA = N_tests * P(X >= k),  X ~ Binomial(n, p),

with ``N_tests = (W H)^(5/2)`` the number of rectangles of a W x H image (LSD's
count: about ``(W H)^2`` pairs of endpoints times ``(W H)^(1/2)`` widths). A
detector that reported only lines with NFA < 1 would report, on average over
noise images, fewer than one line per image. :func:`line_significance`
reports ``log10 NFA`` per line: negative for a significant line, the more
negative the less likely noise.

Three choices adapt the model to this detector:

- The rectangle is that of the fitted segment: from endpoint 1 to endpoint 2
  along the line, and across it the region's extent (``region_width``).
- The tolerance is half the detector's sector width, ``180 / n_sectors``
  degrees (22.5 for the default 8 sectors), so that ``p = 1 / n_sectors``:
  the agreement a region's pixels were grown by. It is also LSD's default
  (22.5 degrees, p = 1/8); orientation here points to the darker side, so
  the circle has 360 degrees and a line's two polarities are told apart.
- The samples are not every pixel but a grid of ``spacing`` px (default 2)
  along and across the rectangle: the detector's gradient is taken after
  the 7x7 Gaussian of preprocessing (seed 000, 6.4) and by 3x3 Sobel masks,
  so orientations of neighbouring pixels are strongly correlated and a
  count over every pixel would make chains of noise look significant. LSD
  answers the same problem by working on an image scaled by 0.8. On pure
  Gaussian noise after the default preprocessing the grid gives fewer than
  one line with NFA < 1 per 512x512 image (``tests/vision/test_significance.py``;
  figures in docs/benchmarks.md, "Line significance and noise (issue 9)").

References
----------
A. Desolneux, L. Moisan, J.-M. Morel, "Meaningful alignments", IJCV 40(1),
2000; R. Grompone von Gioi, J. Jakubowicz, J.-M. Morel, G. Randall, "LSD: a
fast line segment detector with a false detection control", IEEE PAMI 32(4),
2010.
"""

from __future__ import annotations

import math

import numpy as np

from hephaestos.vision._attribute_kernels import _line_frames
from hephaestos.vision._significance_kernels import _log10_binomial_tails, _rectangle_counts
from hephaestos.vision.gradient import Gradient

__all__ = [
    "DEFAULT_NFA_SPACING",
    "SIGNIFICANCE_NAMES",
    "line_significance",
    "log10_binomial_tail",
    "log10_tests",
    "z_one_in",
]

#: Default spacing (px) of the samples over a line's rectangle; see the module notes.
DEFAULT_NFA_SPACING = 2.0

#: The columns :func:`line_significance` returns (fields of `hephaestos.models.LineAttributes`).
SIGNIFICANCE_NAMES = ("log10_nfa", "nfa_samples", "nfa_aligned")


def log10_tests(width: int, height: int) -> float:
    """log10 of LSD's number of tests, ``(W H)^(5/2)``, for a W x H image.

    Examples
    --------
    >>> round(log10_tests(512, 512), 3)
    13.546
    """
    return 2.5 * math.log10(max(int(width) * int(height), 1))


def log10_binomial_tail(n: np.ndarray, k: np.ndarray, p: float) -> np.ndarray:
    """log10 of ``P(X >= k)`` for X ~ Binomial(n, p), elementwise.

    Summed in a compiled loop from the tail's largest term outward by the
    ratio of neighbouring terms, so that only one ``lgamma`` per element is
    taken and nothing under- or overflows for any n; relative error about
    1e-13 against exact rational sums (``tests/vision/test_significance.py``).

    Parameters
    ----------
    n, k : array_like of int
        Trials and successes (broadcast together); ``k <= 0`` gives 0 and
        ``k > n`` gives ``-inf``.
    p : float
        Probability of one success, 0 < p < 1.

    Returns
    -------
    ndarray of float64
        Shaped as ``n`` and ``k`` broadcast.

    Examples
    --------
    >>> round(float(log10_binomial_tail(3, 3, 0.5)[()]), 6)  # log10(1/8)
    -0.90309
    >>> log10_binomial_tail([4, 4], [0, 5], 0.25).tolist()
    [0.0, -inf]
    """
    if not 0.0 < p < 1.0:
        raise ValueError(f"p must lie strictly between 0 and 1, got {p!r}")
    n, k = np.broadcast_arrays(np.asarray(n, np.int64), np.asarray(k, np.int64))
    out = np.empty(n.shape)
    _log10_binomial_tails(np.ascontiguousarray(n).ravel(), np.ascontiguousarray(k).ravel(), float(p), out.reshape(-1))
    return out


def z_one_in(tests: float) -> float:
    """The least z-score whose one-sided Gaussian tail, times ``tests``, is below 1.

    The a-contrario threshold for a mean of Gaussian noise: of ``tests``
    such means, fewer than one is expected at or above it. The ends' long
    walk and the bridges' gap test both ask it of their z-scores.

    Examples
    --------
    >>> round(z_one_in(2), 6)  # the tail is 1/2 at z = 0
    0.0
    >>> round(z_one_in(1000), 3)
    3.09
    """
    lo, hi = 0.0, 40.0
    for _ in range(60):  # bisection: erfc falls monotonically
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if tests * 0.5 * math.erfc(mid / math.sqrt(2.0)) < 1.0 else (mid, hi)
    return hi


def line_significance(
    gradient: Gradient,
    endpoints: np.ndarray,
    across: np.ndarray,
    *,
    n_sectors: int = 8,
    spacing: float = DEFAULT_NFA_SPACING,
) -> dict[str, np.ndarray]:
    """The a-contrario significance of every line (see the module notes).

    Parameters
    ----------
    gradient : Gradient
        The gradient the lines were found in; its orientation points to the
        darker side.
    endpoints : (n, 4) ndarray
        ``x1, y1, x2, y2`` per line; the darker side is on the right walking
        from endpoint 1 to endpoint 2.
    across : (n, 2) ndarray
        Each rectangle's extent across its line, ``s_lo, s_hi`` (px, + on
        the left of the line), e.g. the extreme pixel centres of the region
        widened by half a pixel each way.
    n_sectors : int, optional
        The detector's sectors: the tolerance is ``180 / n_sectors`` degrees
        and ``p = 1 / n_sectors``.
    spacing : float, optional
        Spacing (px) of the samples along and across the rectangle.

    Returns
    -------
    dict
        ``log10_nfa`` (n,) float64, ``nfa_samples`` and ``nfa_aligned`` (n,)
        int64: the samples inside the image, and the aligned ones.

    Examples
    --------
    A vertical step, darker on the left; the line walks down so that its
    darker side is on its right. All 20 samples (a spacing of 2 px) of a
    1 px wide, 40 px long rectangle agree: ``log10 NFA = 2.5 log10(40 * 40)
    + 20 log10(1/8)``:

    >>> grey = np.zeros((40, 40), np.float32); grey[:, 20:] = 10.0
    >>> from hephaestos.vision.gradient import compute_gradient
    >>> out = line_significance(compute_gradient(grey), np.array([[19.5, -0.5, 19.5, 39.5]]),
    ...                         np.array([[-0.5, 0.5]]))
    >>> int(out["nfa_samples"][0]), int(out["nfa_aligned"][0]), round(float(out["log10_nfa"][0]), 2)
    (20, 20, -10.05)
    """
    endpoints = np.ascontiguousarray(endpoints, np.float64).reshape(-1, 4)
    frames = np.empty((endpoints.shape[0], 7))
    _line_frames(endpoints, np.full(endpoints.shape[0], np.nan), frames)
    height, width = np.shape(gradient.orientation)
    return _significance(gradient, frames, np.asarray(across, np.float64), (width, height), n_sectors, spacing)


def _significance(
    gradient: Gradient,
    frames: np.ndarray,
    across: np.ndarray,
    size: tuple[int, int],
    n_sectors: int,
    spacing: float,
) -> dict[str, np.ndarray]:
    """`line_significance` from the lines' frames (as `_attribute_kernels._line_frames` makes them)."""
    if not spacing > 0:
        raise ValueError(f"spacing must be > 0 (px), got {spacing!r}")
    if not 2 <= n_sectors <= 63:
        raise ValueError(f"n_sectors must be an integer from 2 to 63, got {n_sectors!r}")
    counts = np.zeros((frames.shape[0], 2), np.int64)
    _rectangle_counts(
        np.ascontiguousarray(gradient.orientation, np.float32), np.ascontiguousarray(gradient.magnitude, np.float32),
        frames, np.ascontiguousarray(across, np.float64), float(spacing), 180.0 / n_sectors, counts,
    )
    samples, aligned = counts[:, 0].copy(), counts[:, 1].copy()
    log10_nfa = log10_tests(*size) + log10_binomial_tail(samples, aligned, 1.0 / n_sectors)
    return {"log10_nfa": log10_nfa, "nfa_samples": samples, "nfa_aligned": aligned}
