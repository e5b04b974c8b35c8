"""Least squares lines through line-support regions (seed 000, 6.6.1).

All regions are fitted at once from per-region sums (``np.bincount`` over the
labelled pixels), so the cost is a few passes over the pixels whatever the
number of regions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hephaestos.vision.gradient import Gradient
from hephaestos.vision.regions import ActivePixels, drop_small_regions

__all__ = ["LineFit", "fit_lines", "fit_region_pixels", "split_two_band_regions"]


@dataclass(frozen=True)
class LineFit:
    """Least squares lines of n regions; row k - 1 is region k.

    Attributes
    ----------
    endpoints : (n, 4) ndarray of float64
        ``x1, y1, x2, y2``: the fitted line between the extreme projections of
        the region's pixels onto it. Walking from endpoint 1 to endpoint 2
        (image shown with y down), the darker side is on the right.
    steep : (n,) ndarray of bool
        True where the line was fitted as ``x = a y + b`` (nearer vertical),
        False where as ``y = a x + b``.
    slope, intercept : (n,) ndarray of float64
        ``a`` and ``b`` of that form, in pixel coordinates.
    sigma_slope, sigma_intercept : (n,) ndarray of float64
        Uncertainty of ``a`` and ``b`` (seed 000, eqs. 6.11-6.12), NaN for
        regions of fewer than 3 pixels.
    fit_rms : (n,) ndarray of float64
        RMS perpendicular distance of the region's pixels from the line (px).
    n_pixels : (n,) ndarray of int64
        Pixels per region.
    """

    endpoints: np.ndarray
    steep: np.ndarray
    slope: np.ndarray
    intercept: np.ndarray
    sigma_slope: np.ndarray
    sigma_intercept: np.ndarray
    fit_rms: np.ndarray
    n_pixels: np.ndarray


@dataclass(frozen=True)
class _Sums:
    """Per-region sums over the pixels, coordinates relative to ``centre``."""

    n: np.ndarray
    s: np.ndarray
    sx: np.ndarray
    sy: np.ndarray
    sxx: np.ndarray
    sxy: np.ndarray
    syy: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    centre: tuple[float, float]


def fit_lines(labels: np.ndarray, n_regions: int, gradient: Gradient) -> LineFit:
    """Fit a straight line through every region by least squares.

    Parameters
    ----------
    labels : (H, W) ndarray of int
        0 for no region, 1..n_regions for the regions.
    n_regions : int
        Number of regions.
    gradient : Gradient
        Gradient images of the same shape; the region's summed gradient
        chooses the form of the line and the order of its endpoints.

    Returns
    -------
    LineFit

    Notes
    -----
    The line is ``y = a x + b`` when the region's mean gradient is nearer the
    y axis (the line nearer horizontal), else ``x = a y + b``: the thesis's
    choice by sector (6.6.1) made for any number of sectors and for both
    partition schemes, and the well-conditioned one. Every pixel has weight
    1 (sigma_i = 1 in eq. 6.6). Eqs. 6.11-6.12 (Numerical Recipes, 15.2) give
    the uncertainties for unit errors; since the pixels' scatter is not
    known beforehand they are scaled by the residual variance
    ``chi^2 / (N - 2)``, as Numerical Recipes advises, so that a ragged
    region gets a larger uncertainty than a tight one of the same size.
    Endpoints come from the extreme projections of the pixel centres onto
    the fitted line (through the region's centroid).

    References
    ----------
    seed 000, 6.6.1, eqs. 6.6-6.12; W. H. Press, B. P. Flannery et al.,
    Numerical Recipes in C, 1988, section 15.2.
    """
    pixels = ActivePixels.of(labels)
    return fit_region_pixels(pixels, np.take(labels, pixels.index).astype(np.intp), n_regions, gradient)


def fit_region_pixels(
    pixels: ActivePixels,
    labels: np.ndarray,
    n_regions: int,
    gradient: Gradient,
    *,
    weights: np.ndarray | None = None,
    extend: float = 0.0,
) -> LineFit:
    """`fit_lines` on a pixel list (as `hephaestos.vision.regions.region_pixels` gives it).

    Parameters
    ----------
    pixels : ActivePixels
        The labelled pixels.
    labels : (m,) ndarray of int
        Their region numbers 1..n_regions.
    n_regions : int
        Number of regions; every one must own a pixel.
    gradient : Gradient
        Gradient images.
    weights : (m,) ndarray, optional
        Weight ``1 / sigma_i^2`` of each pixel in eq. 6.6 (default 1).
    extend : float
        Lengthen each line by this much (px) at both ends, beyond the
        extreme projections of its pixel centres (default 0), but not past
        the image's outer pixel edges.
    """
    sums = _region_sums(pixels, labels, n_regions, gradient, weights)
    steep = np.abs(sums.gx) > np.abs(sums.gy)
    n = sums.n.astype(np.float64)
    safe_s = np.maximum(sums.s, 1e-300)
    mx, my = sums.sx / safe_s, sums.sy / safe_s
    cxx = np.maximum(sums.sxx - sums.sx * mx, 0.0)
    cyy = np.maximum(sums.syy - sums.sy * my, 0.0)
    cxy = sums.sxy - sums.sx * my
    # A region one pixel thick along the independent axis cannot be fitted
    # in that form: use the other one.
    steep = np.where(steep, cyy > 1e-9, cxx <= 1e-9)
    suu = np.where(steep, cyy, cxx)
    svv = np.where(steep, cxx, cyy)
    slope = cxy / np.maximum(suu, 1e-12)
    chi2 = np.maximum(svv - slope * cxy, 0.0)
    mu = np.where(steep, my, mx) + np.where(steep, sums.centre[1], sums.centre[0])
    mv = np.where(steep, mx, my) + np.where(steep, sums.centre[0], sums.centre[1])
    intercept = mv - slope * mu
    sigma_slope, sigma_intercept = _uncertainty(n, sums.s, suu, chi2, mu)
    fit_rms = np.sqrt(chi2 / safe_s / (1.0 + slope**2))
    direction = _direction(slope, steep, sums.gx, sums.gy)
    endpoints = _endpoints(pixels, labels, (mx, my), direction, sums.centre, n_regions, extend)
    if extend > 0:
        endpoints = _clip_to_image(endpoints, pixels.shape)
    return LineFit(
        endpoints=endpoints,
        steep=steep,
        slope=slope,
        intercept=intercept,
        sigma_slope=sigma_slope,
        sigma_intercept=sigma_intercept,
        fit_rms=fit_rms,
        n_pixels=sums.n,
    )


def _region_sums(
    pixels: ActivePixels, lab: np.ndarray, n_regions: int, gradient: Gradient, weights: np.ndarray | None
) -> _Sums:
    """Pixel count, weighted coordinate moments and summed gradient of every region (row 0 dropped)."""
    height, width = pixels.shape
    # Centred coordinates keep the squared sums small and their differences exact.
    centre = ((width - 1) / 2.0, (height - 1) / 2.0)
    x = pixels.x - centre[0]
    y = pixels.y - centre[1]
    index = pixels.index
    size = n_regions + 1

    def total(weights: np.ndarray | None) -> np.ndarray:
        return np.bincount(lab, weights, minlength=size)[1:]

    n = np.bincount(lab, minlength=size)[1:].astype(np.int64)
    if weights is None:
        wx, wy, s = x, y, n.astype(np.float64)
    else:
        weights = np.asarray(weights, np.float64)
        wx, wy, s = weights * x, weights * y, total(weights)
    return _Sums(
        n=n,
        s=s,
        sx=total(wx),
        sy=total(wy),
        sxx=total(wx * x),
        sxy=total(wx * y),
        syy=total(wy * y),
        gx=total(np.take(gradient.gx, index).astype(np.float64)),
        gy=total(np.take(gradient.gy, index).astype(np.float64)),
        centre=centre,
    )


def _uncertainty(
    n: np.ndarray, s: np.ndarray, suu: np.ndarray, chi2: np.ndarray, mu: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """sigma of slope and intercept, eqs. 6.11-6.12 scaled by chi^2 / (N - 2).

    ``S`` is the sum of the weights (N for unit weights) and ``S_tt = suu``
    the weighted centred sum of squares of the independent variable, so
    ``sigma_a^2 = 1 / S_tt`` and ``sigma_b^2 = (1 + S_x^2 / (S S_tt)) / S =
    1 / S + mean_u^2 / S_tt``; both are scaled by the estimated error
    variance ``chi^2 / (N - 2)`` of a unit-weight pixel.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        variance = np.where(n > 2, chi2 / (n - 2.0), np.nan)
        inv_stt = 1.0 / np.maximum(suu, 1e-12)
        sigma_slope = np.sqrt(variance * inv_stt)
        sigma_intercept = np.sqrt(variance * (1.0 / np.maximum(s, 1e-300) + mu**2 * inv_stt))
    return sigma_slope, sigma_intercept


def _direction(slope: np.ndarray, steep: np.ndarray, gx: np.ndarray, gy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit direction of each line, turned so the darker side is on its right.

    The darker side is along ``-(gx, gy)``; the right-hand normal of a
    direction ``(dx, dy)`` in y-down image axes is ``(-dy, dx)``.
    """
    norm = np.sqrt(1.0 + slope**2)
    dx = np.where(steep, slope, 1.0) / norm
    dy = np.where(steep, 1.0, slope) / norm
    flip = dy * gx - dx * gy < 0.0
    sign = np.where(flip, -1.0, 1.0)
    return dx * sign, dy * sign


def _endpoints(
    pixels: ActivePixels,
    labels: np.ndarray,
    mean: tuple[np.ndarray, np.ndarray],
    direction: tuple[np.ndarray, np.ndarray],
    centre: tuple[float, float],
    n_regions: int,
    extend: float = 0.0,
) -> np.ndarray:
    """Endpoints from the extreme projections of each region's pixels (seed 000, 6.6)."""
    lab = labels - 1
    dx, dy = direction
    # Projection onto the direction, measured from the centroid (all in
    # coordinates relative to `centre`).
    offset = (mean[0] + centre[0]) * dx + (mean[1] + centre[1]) * dy
    t = pixels.x * np.take(dx, lab)
    t += pixels.y * np.take(dy, lab)
    t -= np.take(offset, lab)
    t_min = np.full(n_regions, np.inf)
    t_max = np.full(n_regions, -np.inf)
    np.minimum.at(t_min, lab, t)
    np.maximum.at(t_max, lab, t)
    t_min -= extend
    t_max += extend
    x0 = mean[0] + centre[0]
    y0 = mean[1] + centre[1]
    return np.column_stack([x0 + t_min * dx, y0 + t_min * dy, x0 + t_max * dx, y0 + t_max * dy])


def _clip_to_image(endpoints: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Cut segments to the image rectangle ``[-0.5, W - 0.5] x [-0.5, H - 0.5]`` (Liang-Barsky).

    Every segment must have a point inside (its region's pixels are).
    """
    height, width = shape
    p = endpoints[:, :2]
    d = endpoints[:, 2:] - p
    low = np.array([-0.5, -0.5])
    high = np.array([width - 0.5, height - 0.5])
    with np.errstate(divide="ignore", invalid="ignore"):
        # Parameters where the segment crosses each side; a zero d never crosses.
        t_low = np.where(d != 0, (low - p) / d, -np.inf)
        t_high = np.where(d != 0, (high - p) / d, np.inf)
    t_enter = np.max(np.minimum(t_low, t_high), axis=1).clip(0.0, 1.0)
    t_leave = np.min(np.maximum(t_low, t_high), axis=1).clip(0.0, 1.0)
    return np.hstack([p + t_enter[:, None] * d, p + t_leave[:, None] * d])


def split_two_band_regions(
    pixels: ActivePixels,
    labels: np.ndarray,
    n_regions: int,
    fit: LineFit,
    *,
    min_rms: float,
    min_pixels: int,
) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    """Cut each region that holds two parallel edges into two, along its fitted line.

    Two edges of one polarity a few pixels apart (a seam beside a stiffener
    edge, the two faces of a strut) are blurred into one gradient ridge that
    wanders from one edge to the other, so their pixels form one region whose
    line lies between the edges and matches neither. The pixels of one
    straight edge scatter about its line by little more than their
    quantisation (an RMS of about 0.3-0.5 px), those of two edges ``d`` px
    apart by about ``d / 2``. A region with an RMS distance of at least
    ``min_rms`` from its line is cut along that line: the pixels on its left
    become a new region. Halves smaller than ``min_pixels`` are dropped.

    Parameters
    ----------
    pixels : ActivePixels
        The labelled pixels.
    labels : (m,) ndarray of int
        Their region numbers 1..n_regions.
    n_regions : int
        Number of regions.
    fit : LineFit
        The fit of those regions.
    min_rms : float
        Smallest ``fit.fit_rms`` (px) of a region that is cut.
    min_pixels : int
        Smallest region kept; only regions of at least twice this are cut.

    Returns
    -------
    keep : (m,) ndarray of bool
        The pixels that still belong to a region.
    labels : (k,) ndarray of int32
        Region numbers of the kept pixels: the regions in their old order
        with the new halves after them, numbered 1..n without gaps.
    n_regions : int
        Number of regions now.
    cut : (n,) ndarray of bool
        True for the regions that are half of a cut region (they need a new
        fit); the others are old regions with all their pixels.

    References
    ----------
    seed 000, 6.5 (the thesis's "first problem": close parallel edges) and
    6.7 (regions that hold two lines).
    """
    cut = (fit.fit_rms >= min_rms) & (fit.n_pixels >= 2 * min_pixels)
    row = np.asarray(labels, np.intp) - 1
    x1, y1, x2, y2 = fit.endpoints.T
    # Left normal (dy, -dx) of each line; its sign does not matter.
    side = (pixels.x - np.take(x1, row)) * np.take(y2 - y1, row)
    side -= (pixels.y - np.take(y1, row)) * np.take(x2 - x1, row)
    moved = np.take(cut, row) & (side > 0)
    new_number = n_regions + np.cumsum(cut)
    relabelled = np.where(moved, np.take(new_number, row), labels)
    relabelled, n = drop_small_regions(relabelled, n_regions + int(cut.sum()), min_pixels)
    keep = relabelled > 0
    kept = relabelled[keep]
    # Every new region's pixels come from one old region: it is a half when that one was cut.
    half = np.zeros(n + 1, bool)
    half[kept] = np.take(cut, row[keep])
    return keep, kept, n, half[1:]
