"""The line attribute finder: attributes of every line-support region (seed 000, 6.7).

The thesis measures the attributes of a line from three sources: the grey
image (with its gradient images), the list of line-support regions and the
set of fitted lines. :func:`measure_attributes` takes all three at once and
returns one column per attribute, named as the fields of
:class:`hephaestos.models.LineAttributes`. Line length and the uncertainty of
the fit (6.11-6.12) are measured by the line estimator, not here.

The attributes are measured by compiled kernels (numba,
:mod:`hephaestos.vision._attribute_kernels`) that walk the
labelled pixels three times in their given (raster) order, adding into
their region's row every sum the attributes need (as ``np.bincount``
would): counts, grey, the gradient's resultant and the coordinate moments;
then the projections onto the line (length, width, steepness, the
deviations for the grey variance); then the pieces of the orientation
profile. The samples beside each line are laid out by a kernel and read
by ``cv2.remap`` (bilinear); the neighbours are one more pass, and the
significance of each line (`hephaestos.vision.significance`) one walk over
a grid of samples of its rectangle in the gradient images. The
detector hands over the pixel list it already holds
(:func:`measure_region_pixels`); :func:`measure_attributes` makes that list
from a label image. No Python loop runs over pixels, regions or lines,
except the final split of the neighbour lists into one array per line.
Pixels with region 0 (the dropped halves of a cut region, see
`hephaestos.vision.fit.split_two_band_regions`) are left out.

Geometry conventions (those of :mod:`hephaestos.models`): x to the right,
y down, origin at the centre of the top-left pixel, angles in degrees
measured from +x toward +y. For a line from endpoint 1 ``(x1, y1)`` to endpoint 2
``(x2, y2)`` with unit direction ``d = (dx, dy)``, the *left* normal is
``n_left = (dy, -dx)``: the walker's left hand as the image is seen on a
screen (y down). Walking to the right (``d = (1, 0)``) the left side is up
(smaller y); walking down (``d = (0, 1)``) the left side is +x.
"""

from __future__ import annotations

import cv2
import numpy as np

from hephaestos.vision._attribute_kernels import (
    _group_means,
    _neighbours,
    _profile,
    _region_columns,
    _side_groups,
    _side_points,
)
from hephaestos.vision.gradient import Gradient
from hephaestos.vision.regions import ActivePixels
from hephaestos.vision.significance import DEFAULT_NFA_SPACING, SIGNIFICANCE_NAMES, _significance

__all__ = ["ATTRIBUTE_NAMES", "measure_attributes", "measure_region_pixels"]

#: The keys of the dictionary that :func:`measure_attributes` returns.
ATTRIBUTE_NAMES = (
    "grey_mean",
    "grey_variance",
    "orientation",
    "grey_left",
    "grey_right",
    "contrast",
    "steepness",
    "n_pixels",
    "region_length",
    "region_width",
    "mos",
    "straight",
    "moments",
    "neighbours",
    *SIGNIFICANCE_NAMES,
)

# Samples per row of the maps handed to cv2.remap (its limit is 32767).
_REMAP_ROW = 4096


def measure_attributes(
    grey: np.ndarray,
    gradient: Gradient,
    labels: np.ndarray,
    endpoints: np.ndarray,
    *,
    max_mos: float = 7.5,
    mos_pieces: int = 4,
    mos_min_piece_length: float = 4.0,
    mos_confidence: float = 2.0,
    side_offset: float = 1.0,
    n_sectors: int = 8,
    nfa_spacing: float = DEFAULT_NFA_SPACING,
) -> dict[str, np.ndarray | list[np.ndarray]]:
    """Measure the attributes of seed 000, section 6.7 for every line.

    Parameters
    ----------
    grey : (H, W) ndarray
        Preprocessed grey image (any real dtype; read as float).
    gradient : Gradient
        Gradient images of ``grey``, each (H, W): ``gx``, ``gy``,
        ``magnitude`` and ``orientation`` (degrees in [0, 360), toward the
        darker side).
    labels : (H, W) ndarray of int
        0 where no region, k where the pixel belongs to the line-support
        region of line id k, k = 1..n. Every id 1..n must own a pixel.
    endpoints : (n, 4) ndarray
        ``x1, y1, x2, y2`` of the fitted line of region k in row k-1.
    max_mos : float, optional
        Largest deviation (degrees) of the orientation profile from the
        region's mean for which a region counts as straight. The default,
        7.5 degrees, is the direction tolerance within which a detected line
        matches a true edge (issue 2's scoring): a region whose edge turns
        away from the line's direction by more than that somewhere is not
        described by one straight line. Two coinciding edges are flagged
        when they differ by more than about twice this angle, a curve when
        it turns by more than about 20 degrees over the line.
    mos_pieces : int, optional
        Number of pieces of the line over which the orientation profile is
        averaged: 4, the quarters over which section 6.6 fits its piecewise
        polynomials. More pieces resolve the profile finer and average fewer
        pixels each (at noise sigma 4 and contrast 8, a piece of 4 px along
        a 3 px wide region has a mean orientation good to about 10 degrees).
    mos_min_piece_length : float, optional
        Shortest piece (px along the line): short regions get fewer pieces,
        down to one (then ``mos`` is 0).
    mos_confidence : float, optional
        A piece only makes a region not straight when its deviation exceeds
        ``max_mos`` by more than this many standard errors of its mean
        orientation, so that noise alone does not bend a low-contrast line.
        The standard error treats the pixels as independent; after the 7x7
        Gaussian of 6.4 neighbouring orientations are correlated, so it is
        optimistic, and a larger value flags fewer noisy regions
        (``benchmarks/attributes_straightness.py`` measures the trade-off).
    side_offset : float, optional
        Distance (px) beyond the outermost pixel centre of the region at
        which ``grey_left`` and ``grey_right`` are sampled.
    n_sectors : int, optional
        The detector's number of orientation sectors, which sets the
        tolerance of the significance: ``180 / n_sectors`` degrees.
    nfa_spacing : float, optional
        Spacing (px) of the significance's samples over the line's
        rectangle (`hephaestos.vision.significance`).

    Returns
    -------
    dict
        Keys as the fields of :class:`hephaestos.models.LineAttributes`;
        row k-1 of every column belongs to line k:

        ``grey_mean``, ``grey_variance`` : (n,) float64
            Mean and population variance (divided by the pixel count) of the
            grey values of the region.
        ``orientation`` : (n,) float64
            Circular mean of the region's gradient orientation, each pixel
            weighted by its gradient magnitude, degrees in [0, 360). When the
            region has no gradient at all, the line's normal toward its
            darker side.
        ``grey_left``, ``grey_right`` : (n,) float64
            Mean grey value on the left and right of the line (see the module
            notes for left and right), bilinearly sampled at every pixel step
            along the whole line, from endpoint 1 to endpoint 2, at
            ``side_offset`` beyond the region's outermost pixel centre on that
            side. Samples outside the image are left out; when all of a
            side's samples are outside, they are clamped to the image.
        ``contrast`` : (n,) float64
            ``|grey_left - grey_right|``.
        ``steepness`` : (n,) float64
            Mean over the region of ``|g . n|``, the gradient component across
            the line, in the units of ``gradient``.
        ``n_pixels`` : (n,) int64
            Number of pixels of the region.
        ``region_length``, ``region_width`` : (n,) float64
            Extent of the region's pixel centres along and across the line's
            direction, plus one pixel: a single row of k pixels has length k
            and width 1.
        ``mos`` : (n,) float64
            Measurement of straightness (figure 6.14): the largest absolute
            difference (degrees) between the orientation profile along the
            line and the region's mean orientation. The profile is the
            magnitude-weighted circular mean orientation of the region's
            pixels in ``mos_pieces`` equal consecutive pieces of the region's
            extent along the line, from its beginning (endpoint 1) to its end.
            A straight edge has a flat profile, a curved edge a sloping one,
            two coinciding edges a step.
        ``straight`` : (n,) bool
            True unless some piece deviates by more than ``max_mos`` plus
            ``mos_confidence`` standard errors of its mean orientation. The
            standard error is ``s / sqrt(m)`` for a piece of m pixels, with
            ``s = sqrt(-2 ln R)`` the circular standard deviation within the
            region's pieces (R: their pooled, magnitude-weighted mean
            resultant length).
        ``moments`` : (n, 6) float64
            ``[n, sx, sy, sxx, sxy, syy]``: pixel count and the sums of x, y,
            x*x, x*y and y*y of the region's pixel centres, so that a line can
            be re-fitted through the union of regions by adding rows.
        ``neighbours`` : list of n (m,) int64 arrays
            Sorted ids of the lines whose regions touch this one
            (8-connected).
        ``log10_nfa`` : (n,) float64; ``nfa_samples``, ``nfa_aligned`` : (n,) int64
            The line's significance
            (:func:`hephaestos.vision.significance.line_significance`) over
            the rectangle from endpoint 1 to endpoint 2 whose width is
            ``region_width``, centred on the region's extent across the line:
            log10 of the number of false alarms (negative: significant), the
            samples of the rectangle inside the image and the aligned ones.

    Raises
    ------
    ValueError
        When shapes disagree, ``labels`` holds an id outside 0..n, an id
        1..n owns no pixel, or an endpoint is not finite.

    Notes
    -----
    The magnitude-weighted sums of unit orientation vectors are the sums of
    ``(-gx, -gy)``: `Gradient` defines ``orientation`` as the direction of
    that vector and ``magnitude`` as its length.

    The thesis notes (6.7) that the contrast is about the steepness times
    the width. That holds only roughly here: a region is usually wider than
    the edge's ramp, so steepness times width overestimates the contrast.

    References
    ----------
    seed 000, section 6.7 (line attributes, figures 6.13 and 6.14); the
    regions are those of section 6.5 after J. B. Burns, A. R. Hanson and
    E. M. Riseman, "Extracting straight lines", IEEE PAMI 8(4), 1986.

    Examples
    --------
    >>> import numpy as np
    >>> from hephaestos.vision.gradient import Gradient
    >>> grey = np.zeros((5, 6), np.float32); grey[3:] = 10.0
    >>> gy = np.zeros_like(grey); gy[2:4] = 5.0
    >>> z = np.zeros_like(grey)
    >>> g = Gradient(z, gy, np.abs(gy), np.where(gy > 0, 270.0, 0.0).astype(np.float32))
    >>> labels = np.zeros(grey.shape, np.int32); labels[2:4, 1:5] = 1
    >>> a = measure_attributes(grey, g, labels, np.array([[1.0, 2.5, 4.0, 2.5]]))
    >>> float(a["grey_left"][0]), float(a["grey_right"][0]), float(a["region_width"][0])
    (0.0, 10.0, 2.0)
    """
    grey, labels, endpoints = _check_inputs(grey, gradient, labels, endpoints)
    n = endpoints.shape[0]
    if n == 0:
        return _no_lines()
    pixels = ActivePixels.of(labels)
    pixel_labels = labels.ravel().take(pixels.index).astype(np.int32)
    _check_every_region_has_pixels(np.bincount(pixel_labels, minlength=n + 1))
    options = dict(
        max_mos=max_mos,
        mos_pieces=mos_pieces,
        mos_min_piece_length=mos_min_piece_length,
        mos_confidence=mos_confidence,
        side_offset=side_offset,
        n_sectors=n_sectors,
        nfa_spacing=nfa_spacing,
    )
    return measure_region_pixels(grey, gradient, pixels, pixel_labels, labels, endpoints, **options)


def measure_region_pixels(
    grey: np.ndarray,
    gradient: Gradient,
    pixels: ActivePixels,
    pixel_labels: np.ndarray,
    labels: np.ndarray,
    endpoints: np.ndarray,
    *,
    pixel_values: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
    max_mos: float = 7.5,
    mos_pieces: int = 4,
    mos_min_piece_length: float = 4.0,
    mos_confidence: float = 2.0,
    side_offset: float = 1.0,
    n_sectors: int = 8,
    nfa_spacing: float = DEFAULT_NFA_SPACING,
) -> dict[str, np.ndarray | list[np.ndarray]]:
    """`measure_attributes` from the pixel list the detector already holds.

    Parameters
    ----------
    grey, gradient, endpoints
        As for `measure_attributes`.
    pixels : ActivePixels
        The labelled pixels (as `hephaestos.vision.regions.region_pixels`
        gives them), in raster order (ascending ``index``).
    pixel_labels : (m,) ndarray of int
        Their line ids 1..n, or 0 for a pixel of no line (left out); every
        id owns a pixel (not checked here).
    labels : (H, W) ndarray of int
        The same ids as an image (``pixels.image(pixel_labels)``), for the
        neighbours.
    pixel_values : tuple of four (m,) ndarrays, optional
        ``grey``, ``gradient.gx``, ``gradient.gy`` and
        ``gradient.magnitude`` at the pixels (float32), when the caller has
        gathered them already; default: taken from the images.
    max_mos, mos_pieces, mos_min_piece_length, mos_confidence, side_offset, n_sectors, nfa_spacing
        As for `measure_attributes`.

    Returns
    -------
    dict
        As `measure_attributes`.
    """
    endpoints = np.asarray(endpoints, np.float64)
    n = endpoints.shape[0]
    if n == 0:
        return _no_lines()
    grey = np.ascontiguousarray(grey, np.float32)
    if pixel_values is None:
        images = (grey, gradient.gx, gradient.gy, gradient.magnitude)
        pixel_values = tuple(np.asarray(image, np.float32).ravel().take(pixels.index) for image in images)
    x, y = np.asarray(pixels.x, np.float64), np.asarray(pixels.y, np.float64)
    pixel_labels = np.asarray(pixel_labels).astype(np.int32, copy=False)
    grey_at, gx, gy, magnitude = (np.asarray(values, np.float32) for values in pixel_values)
    counts = np.zeros(n, np.int64)
    sums = np.zeros((n, 4))  # grey, -gx, -gy, magnitude
    moments = np.zeros((n, 6))
    orientation = np.empty(n)
    frames = np.empty((n, 7))  # x1, y1, dx, dy, nx, ny, length
    extent = np.empty((n, 4), np.float32)  # t_lo, t_hi, s_lo, s_hi
    spread = np.zeros((2, n))  # summed squared grey deviations, summed |g . n|
    _region_columns(grey_at, gx, gy, magnitude, x, y, pixel_labels, np.ascontiguousarray(endpoints),
                    counts, sums, moments, orientation, frames, extent, spread)
    left, right = _side_means(grey, frames, extent, float(side_offset))
    profile = np.empty((4, n))  # mos, excess, region length, region width
    _profile(gx, gy, x, y, pixel_labels, frames, extent, sums, orientation, left, right,
             int(mos_pieces), float(mos_min_piece_length), float(mos_confidence), profile)
    starts = np.zeros(n + 1, np.int64)
    others = _neighbours(np.ascontiguousarray(labels).astype(np.int32, copy=False),
                         np.asarray(pixels.index).astype(np.int64, copy=False), x, pixel_labels, starts)
    # The rectangle's sides lie half a pixel beyond the outermost pixel centres, as region_width counts.
    sides = extent[:, 2:].astype(np.float64) + np.array([-0.5, 0.5])
    significance = _significance(gradient, frames, sides, grey.shape[::-1], int(n_sectors), float(nfa_spacing))
    grey_mean = sums[:, 0] / counts
    deviation, across = spread
    mos, excess, length, width = profile
    bounds = starts.tolist()
    return {
        "grey_mean": grey_mean,
        "grey_variance": deviation / counts,
        "orientation": orientation,
        "grey_left": left,
        "grey_right": right,
        "contrast": np.abs(left - right),
        "steepness": across / counts,
        "n_pixels": counts,
        "region_length": length,
        "region_width": width,
        "mos": mos,
        "straight": excess <= max_mos,
        "moments": moments,
        # A list of n arrays (views of one buffer), cut by mapped C calls rather than a loop.
        "neighbours": list(map(others.__getitem__, map(slice, bounds[:-1], bounds[1:]))),
        **significance,
    }


# --------------------------------------------------------------------------- input


def _no_lines() -> dict[str, np.ndarray | list[np.ndarray]]:
    """The columns of a drawing without lines."""
    out: dict[str, np.ndarray | list[np.ndarray]] = {k: np.zeros(0) for k in ATTRIBUTE_NAMES}
    out.update(n_pixels=np.zeros(0, np.int64), straight=np.zeros(0, bool), moments=np.zeros((0, 6)), neighbours=[],
               nfa_samples=np.zeros(0, np.int64), nfa_aligned=np.zeros(0, np.int64))
    return out


def _check_inputs(
    grey: np.ndarray, gradient: Gradient, labels: np.ndarray, endpoints: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate shapes and values; return grey, labels and endpoints as arrays."""
    grey = np.asarray(grey)
    labels = np.asarray(labels)
    endpoints = np.asarray(endpoints, dtype=np.float64)
    if grey.ndim != 2:
        raise ValueError(f"grey: expected a 2-D image, got shape {grey.shape}")
    for name in ("gx", "gy", "magnitude", "orientation"):
        shape = np.shape(getattr(gradient, name))
        if shape != grey.shape:
            raise ValueError(f"gradient.{name}: shape {shape} differs from grey's {grey.shape}")
    if labels.shape != grey.shape:
        raise ValueError(f"labels: shape {labels.shape} differs from grey's {grey.shape}")
    if not np.issubdtype(labels.dtype, np.integer):
        raise ValueError(f"labels: expected an integer array, got dtype {labels.dtype}")
    if endpoints.ndim != 2 or endpoints.shape[1] != 4:
        raise ValueError(f"endpoints: expected shape (n, 4), got {endpoints.shape}")
    if not np.isfinite(endpoints).all():
        row = int(np.flatnonzero(~np.isfinite(endpoints).all(axis=1))[0])
        raise ValueError(f"endpoints: row {row} (line {row + 1}) is not finite: {endpoints[row].tolist()}")
    n = endpoints.shape[0]
    lo, hi = (int(labels.min()), int(labels.max())) if labels.size else (0, 0)
    if lo < 0 or hi > n:
        raise ValueError(f"labels: ids must lie in 0..{n} (one per endpoints row), found {lo}..{hi}")
    return grey, labels, endpoints


def _check_every_region_has_pixels(counts: np.ndarray) -> None:
    """Raise when a line id owns no pixel: its attributes cannot be measured."""
    empty = np.flatnonzero(counts[1:] == 0) + 1
    if empty.size:
        shown = ", ".join(str(k) for k in empty[:10]) + (" ..." if empty.size > 10 else "")
        raise ValueError(f"labels: line ids {shown} have no pixels ({empty.size} of {counts.size - 1})")


# --------------------------------------------------------------------------- the sides of a line


def _side_means(grey: np.ndarray, frames: np.ndarray, extent: np.ndarray, offset: float) -> tuple[np.ndarray, ...]:
    """Mean grey just outside the region on the left and on the right of each line.

    Line k gets ``m = ceil(length) + 1`` points (at least 2) evenly spaced
    from endpoint 1 to endpoint 2 on each side, moved along the left normal
    to ``s_hi + offset`` (left) and ``s_lo - offset`` (right). The points
    (computed in float32) are sampled bilinearly by ``cv2.remap``, whose
    vectorised loop is several times faster than a compiled loop of scalar
    samples. Samples outside the image are left out; a side with no sample
    inside the image (a line along the border) takes its samples clamped to
    the image instead (the replicated border).
    """
    n = frames.shape[0]
    first = _side_groups(frames)
    rows = max(-(-int(first[-1]) // _REMAP_ROW), 1)
    map_x = np.zeros((rows, _REMAP_ROW), np.float32)
    map_y = np.zeros((rows, _REMAP_ROW), np.float32)
    _side_points(frames, extent, np.float32(offset), first, map_x.ravel(), map_y.ravel())
    values = cv2.remap(grey, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    means = np.empty(2 * n)
    _group_means(values.ravel(), map_x.ravel(), map_y.ravel(), first, grey.shape[0], grey.shape[1], means)
    return means[0::2].copy(), means[1::2].copy()
