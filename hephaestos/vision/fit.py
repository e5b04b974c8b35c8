"""Least squares lines through line-support regions (seed 000, 6.6.1).

All regions are fitted at once by one compiled kernel (numba) that walks
the labelled pixels twice in their given order: once adding every sum a
fit needs into its region's row (as ``np.bincount`` would, in the same
order, so the sums have the same bits), once projecting the pixels onto
their fitted lines for the endpoints. The cost is two passes over the
pixels and one over the regions, whatever the number of regions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from hephaestos.vision.gradient import Gradient
from hephaestos.vision.regions import ActivePixels

__all__ = ["LineFit", "fit_lines", "fit_on_lines", "fit_region_pixels", "split_two_band_regions"]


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

    def take(self, rows: np.ndarray) -> "LineFit":
        """The lines at ``rows`` (indices or a boolean mask over the lines), in that order."""
        return LineFit(**{name: getattr(self, name)[rows] for name in self.__dataclass_fields__})

    def join(self, other: "LineFit") -> "LineFit":
        """These lines followed by ``other``'s."""
        return LineFit(**{name: np.concatenate([getattr(self, name), getattr(other, name)])
                          for name in self.__dataclass_fields__})


def fit_on_lines(fit: LineFit, endpoints: np.ndarray, pixels: ActivePixels, labels: np.ndarray,
                 weights: np.ndarray | None) -> LineFit:
    """``fit`` with each region's line replaced by the line of ``endpoints`` (its row, by id - 1).

    For lines placed by another measurement (a coarser scale, the far side of
    a bar): the uncertainties and pixel counts stay those of the region's
    pixels, and ``fit_rms`` is their (weighted) RMS distance from the given
    line, so that the columns mean what they mean for fitted lines.
    """
    delta = endpoints[:, 2:] - endpoints[:, :2]
    length = np.maximum(np.hypot(delta[:, 0], delta[:, 1]), 1e-12)
    k = labels - 1
    across = ((pixels.x - endpoints[k, 0]) * delta[k, 1] - (pixels.y - endpoints[k, 1]) * delta[k, 0]) / length[k]
    w = np.ones(len(k)) if weights is None else weights
    n = len(endpoints)
    rms = np.sqrt(np.bincount(k, w * across**2, n) / np.maximum(np.bincount(k, w, n), 1e-300))
    # The form y = a x + b, or x = a y + b when ``steep``, follows the line's direction.
    steep = np.abs(delta[:, 1]) > np.abs(delta[:, 0])
    run = np.where(steep, delta[:, 1], delta[:, 0])
    slope = np.where(steep, delta[:, 0], delta[:, 1]) / np.where(run == 0, 1.0, run)
    intercept = np.where(steep, endpoints[:, 0] - slope * endpoints[:, 1], endpoints[:, 1] - slope * endpoints[:, 0])
    return LineFit(
        endpoints=endpoints, steep=steep, slope=slope, intercept=intercept, sigma_slope=fit.sigma_slope,
        sigma_intercept=fit.sigma_intercept, fit_rms=rms, n_pixels=fit.n_pixels,
    )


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
    Numerical Recipes in C, 2nd ed., 1992, section 15.2.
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
    pixel_gradient: tuple[np.ndarray, np.ndarray] | None = None,
) -> LineFit:
    """`fit_lines` on a pixel list (as `hephaestos.vision.regions.region_pixels` gives it).

    Parameters
    ----------
    pixels : ActivePixels
        The labelled pixels.
    labels : (m,) ndarray of int
        Their region numbers 1..n_regions, or 0 for a pixel of no region
        (left out).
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
    pixel_gradient : tuple of two (m,) ndarrays, optional
        ``gradient.gx`` and ``gradient.gy`` at the pixels, when the caller
        has them already (the detector computes them once with
        `hephaestos.vision.gradient.gradient_at` and shares them with the
        attributes); default: taken from ``gradient``.
    """
    height, width = pixels.shape
    if pixel_gradient is None:
        pixel_gradient = tuple(np.asarray(image).ravel().take(pixels.index) for image in (gradient.gx, gradient.gy))
    x, y = np.asarray(pixels.x, np.float64), np.asarray(pixels.y, np.float64)
    weights = np.ones(x.size) if weights is None else np.asarray(weights, np.float64)
    endpoints, steep, out, n = _fit_kernel(
        x,
        y,
        np.asarray(labels).astype(np.int32, copy=False),
        weights,
        np.asarray(pixel_gradient[0], np.float32),
        np.asarray(pixel_gradient[1], np.float32),
        int(n_regions),
        float(extend),
        height,
        width,
    )
    return LineFit(endpoints, steep, *out, n)


# Guards of `_fit_region`: the smallest sum of weights and centred sum of
# squares it divides by, and the centred sum of squares of the independent
# variable at or below which a region is one pixel thick along it (it cannot
# be fitted in that form).
_TINY_S = 1e-300
_TINY_SUU = 1e-12
_FLAT = 1e-9


@njit(cache=True, nogil=True, error_model="numpy")
def _fit_kernel(x, y, labels, weights, gx, gy, n_regions, extend, height, width):
    """Every column of `LineFit` for regions 1..n_regions of the labelled pixels.

    Coordinates are taken relative to the image centre: the squared sums
    stay small and their differences exact. ``sigma_i = 1 / sqrt(weight)``
    in eq. 6.6; unit weights give the unweighted fit.
    """
    cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
    n = np.zeros(n_regions, np.int64)
    sums = np.zeros((n_regions, 8))  # s, sx, sy, sxx, sxy, syy, gx, gy
    for k in range(x.size):
        r = labels[k] - 1
        if r < 0:  # a pixel dropped from every region
            continue
        u, v, w = x[k] - cx, y[k] - cy, weights[k]
        wu, wv = w * u, w * v
        n[r] += 1
        sums[r, 0] += w
        sums[r, 1] += wu
        sums[r, 2] += wv
        sums[r, 3] += wu * u
        sums[r, 4] += wu * v
        sums[r, 5] += wv * v
        sums[r, 6] += np.float64(gx[k])
        sums[r, 7] += np.float64(gy[k])
    steep = np.zeros(n_regions, np.bool_)
    out = np.empty((5, n_regions))  # slope, intercept, sigma_slope, sigma_intercept, fit_rms
    frame = np.empty((n_regions, 5))  # x0, y0, dx, dy, offset
    for r in range(n_regions):
        steep[r] = _fit_region(sums[r], n[r], cx, cy, out[:, r], frame[r])
    t_min = np.full(n_regions, np.inf)
    t_max = np.full(n_regions, -np.inf)
    for k in range(x.size):
        r = labels[k] - 1
        if r < 0:
            continue
        t = (x[k] * frame[r, 2] + y[k] * frame[r, 3]) - frame[r, 4]
        t_min[r] = min(t_min[r], t)
        t_max[r] = max(t_max[r], t)
    endpoints = np.empty((n_regions, 4))
    for r in range(n_regions):
        x0, y0, dx, dy = frame[r, 0], frame[r, 1], frame[r, 2], frame[r, 3]
        lo, hi = t_min[r] - extend, t_max[r] + extend
        endpoints[r, 0] = x0 + lo * dx
        endpoints[r, 1] = y0 + lo * dy
        endpoints[r, 2] = x0 + hi * dx
        endpoints[r, 3] = y0 + hi * dy
        if extend > 0:
            _clip_to_image(endpoints[r], height, width)
    return endpoints, steep, out, n


@njit(cache=True, nogil=True, error_model="numpy")
def _fit_region(sums, count, cx, cy, out, frame):
    """Fit one region from its sums; fill ``out`` (slope, intercept, sigmas, RMS) and ``frame``; return steep.

    The line is ``y = a x + b`` when the summed gradient is nearer the y
    axis, else ``x = a y + b``; a region one pixel thick along the
    independent axis cannot be fitted in that form and uses the other one.
    The uncertainties are eqs. 6.11-6.12: ``S`` is the sum of the weights
    and ``S_tt = suu`` the weighted centred sum of squares of the
    independent variable, so ``sigma_a^2 = 1 / S_tt`` and ``sigma_b^2 =
    1 / S + mean_u^2 / S_tt``, both scaled by the estimated error variance
    ``chi^2 / (N - 2)`` of a unit-weight pixel (NaN below 3 pixels).
    """
    s, sx, sy, sxx, sxy, syy, gx, gy = sums[0], sums[1], sums[2], sums[3], sums[4], sums[5], sums[6], sums[7]
    safe_s = max(s, _TINY_S)
    mx, my = sx / safe_s, sy / safe_s
    cxx = max(sxx - sx * mx, 0.0)
    cyy = max(syy - sy * my, 0.0)
    cxy = sxy - sx * my
    steep = cyy > _FLAT if abs(gx) > abs(gy) else cxx <= _FLAT
    suu, svv = (cyy, cxx) if steep else (cxx, cyy)
    slope = cxy / max(suu, _TINY_SUU)
    chi2 = max(svv - slope * cxy, 0.0)
    mu = (my + cy) if steep else (mx + cx)
    mv = (mx + cx) if steep else (my + cy)
    variance = chi2 / (count - 2.0) if count > 2 else np.nan
    inv_stt = 1.0 / max(suu, _TINY_SUU)
    out[0] = slope
    out[1] = mv - slope * mu
    out[2] = np.sqrt(variance * inv_stt)
    out[3] = np.sqrt(variance * (1.0 / safe_s + mu * mu * inv_stt))
    out[4] = np.sqrt(chi2 / safe_s / (1.0 + slope * slope))
    # Unit direction, turned so that the darker side, along -(gx, gy), is on
    # its right: the right-hand normal of (dx, dy) in y-down axes is (-dy, dx).
    norm = np.sqrt(1.0 + slope * slope)
    dx = (slope if steep else 1.0) / norm
    dy = (1.0 if steep else slope) / norm
    if dy * gx - dx * gy < 0.0:
        dx, dy = -dx, -dy
    # Endpoints come from the extreme projections of the pixel centres onto
    # the line through the centroid, measured from the centroid.
    x0, y0 = mx + cx, my + cy
    frame[0], frame[1], frame[2], frame[3] = x0, y0, dx, dy
    frame[4] = x0 * dx + y0 * dy
    return steep


@njit(cache=True, nogil=True, error_model="numpy")
def _clip_to_image(segment, height, width):
    """Cut a segment to the image rectangle ``[-0.5, W - 0.5] x [-0.5, H - 0.5]`` (Liang-Barsky), in place.

    The segment must have a point inside (its region's pixels are).
    """
    px, py = segment[0], segment[1]
    dx, dy = segment[2] - px, segment[3] - py
    enter, leave = -np.inf, np.inf
    for p, d, high in ((px, dx, width - 0.5), (py, dy, height - 0.5)):
        # Parameters where the segment crosses each side; a zero d never crosses.
        t_low = (-0.5 - p) / d if d != 0 else -np.inf
        t_high = (high - p) / d if d != 0 else np.inf
        enter = max(enter, min(t_low, t_high))
        leave = min(leave, max(t_low, t_high))
    enter = min(max(enter, 0.0), 1.0)
    leave = min(max(leave, 0.0), 1.0)
    segment[0], segment[1] = px + enter * dx, py + enter * dy
    segment[2], segment[3] = px + leave * dx, py + leave * dy


def split_two_band_regions(
    pixels: ActivePixels,
    labels: np.ndarray,
    n_regions: int,
    fit: LineFit,
    *,
    min_rms: float,
    min_pixels: int,
) -> tuple[np.ndarray, int, np.ndarray]:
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
        Their region numbers 1..n_regions (0: no region).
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
    labels : (m,) ndarray of int32
        The new region number of every pixel: the regions in their old order
        with the new halves after them, numbered 1..n without gaps, and 0
        for the pixels of dropped halves. The pixel list is not compacted
        (nothing is copied); `fit_region_pixels` and
        `hephaestos.vision.attributes.measure_region_pixels` leave region-0
        pixels out.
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
    relabelled, n, half = _cut_kernel(
        np.asarray(pixels.x, np.float64),
        np.asarray(pixels.y, np.float64),
        np.asarray(labels).astype(np.int32, copy=False),
        fit.endpoints,
        cut,
        int(n_regions),
        max(int(min_pixels), 1),
    )
    return relabelled, int(n), half


@njit(cache=True, nogil=True, error_model="numpy")
def _cut_kernel(x, y, labels, endpoints, cut, n_regions, min_pixels):
    """`split_two_band_regions` after the choice of the regions to cut: relabel, drop small halves, renumber."""
    # New number of each cut region's left half: after all the old numbers.
    new_number = np.zeros(n_regions, np.int32)
    added = 0
    for r in range(n_regions):
        if cut[r]:
            added += 1
            new_number[r] = n_regions + added
    relabelled = np.empty(labels.size, np.int32)
    counts = np.zeros(n_regions + added + 1, np.int64)
    for k in range(x.size):
        label = labels[k]
        r = label - 1
        if r >= 0 and cut[r]:
            x1, y1, x2, y2 = endpoints[r, 0], endpoints[r, 1], endpoints[r, 2], endpoints[r, 3]
            # Which side of the line; the left normal (dy, -dx) is used, its sign does not matter.
            if (x[k] - x1) * (y2 - y1) - (y[k] - y1) * (x2 - x1) > 0:
                label = new_number[r]
        relabelled[k] = label
        counts[label] += 1
    # Regions too small are dropped; the others are numbered 1..n in their order.
    renumber = np.zeros(n_regions + added + 1, np.int32)
    is_half = np.zeros(n_regions + added + 1, np.bool_)
    n = 0
    for label in range(1, n_regions + added + 1):
        if counts[label] >= min_pixels:
            n += 1
            renumber[label] = n
            # Every new region's pixels come from one old region: it is a half when that one was cut.
            is_half[n] = label > n_regions or cut[label - 1]
    for k in range(x.size):
        relabelled[k] = renumber[relabelled[k]]
    return relabelled, n, is_half[1 : n + 1].copy()
