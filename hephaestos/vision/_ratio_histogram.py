"""The two histogram measures of a ratio image: the ground's peak and spread, and Otsu's split (seed 001, 2.2.1).

Shared by the threshold (:mod:`hephaestos.vision._bright_threshold`) and the
shadow map (:mod:`hephaestos.vision._shadow_light`); the notes of
:mod:`hephaestos.vision.blobs` ("Threshold from the histogram") say why
they are measured so.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ground_mode", "otsu"]

_HIST_BINS = 512  # histogram bins from 0 to the 99.9th percentile of the ratio image
_GROUND_WINDOW = 1.3  # the ground's histogram peak is sought between 1 / 1.3 and 1.3
_HWHM_SIGMA = 1.1774  # half width at half maximum of a normal distribution, in sigmas


def otsu(values: np.ndarray) -> float:
    """Otsu's threshold of ``values`` (maximum between-class variance over a 256-bin histogram)."""
    lo, hi = float(values.min()), float(values.max())
    if hi <= lo:
        return lo
    hist, edges = np.histogram(values, bins=256, range=(lo, hi))
    centres = 0.5 * (edges[1:] + edges[:-1])
    w0 = np.cumsum(hist)
    w1 = w0[-1] - w0
    s0 = np.cumsum(hist * centres)
    with np.errstate(divide="ignore", invalid="ignore"):
        between = w0 * w1 * (s0 / w0 - (s0[-1] - s0) / w1) ** 2
    return float(edges[1 + int(np.nanargmax(between[:-1]))]) if len(between) > 1 else lo


def ground_mode(ratio: np.ndarray) -> tuple[float, float]:
    """Peak of the histogram of ``ratio`` and the robust sigma of that peak (from its narrower half-width)."""
    top = float(max(np.percentile(ratio, 99.9), 1.5 * _GROUND_WINDOW))
    bins = _HIST_BINS
    hist, edges = np.histogram(ratio, bins=bins, range=(0.0, top))
    # A little smoothing so that the peak is not one noisy bin.
    hist = np.convolve(hist, np.ones(5) / 5.0, mode="same")
    # The light was fitted to the ground, so the ground's peak is the one
    # near 1; the sky above the horizon, flat and so a tall narrow peak,
    # lies well below it.
    centres = 0.5 * (edges[1:] + edges[:-1])
    near = (centres > 1.0 / _GROUND_WINDOW) & (centres < _GROUND_WINDOW)
    peak = int(np.argmax(np.where(near, hist, -1.0))) if near.any() else int(np.argmax(hist))
    half = 0.5 * hist[peak]
    below = np.flatnonzero(hist[:peak] < half)
    above = np.flatnonzero(hist[peak:] < half)
    width = edges[1] - edges[0]
    left = (peak - below[-1]) if len(below) else peak + 1
    right = above[0] if len(above) else bins - peak
    # Half width at half maximum of a normal peak is 1.1774 sigma; take the
    # narrower side: dark sky or shade widens one, white paint the other.
    sigma = max(min(left, right) - 0.5, 0.5) * width / _HWHM_SIGMA
    return float((peak + 0.5) * width), float(sigma)
