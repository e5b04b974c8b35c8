"""The line attribute finder: attributes of every line-support region (seed 000, 6.7).

The thesis measures the attributes of a line from three sources: the grey
image (with its gradient images), the list of line-support regions and the
set of fitted lines. :func:`measure_attributes` takes all three at once and
returns one column per attribute, named as the fields of
:class:`hephaestos.models.LineAttributes`. Line length and the uncertainty of
the fit (6.11-6.12) are measured by the line estimator, not here.

Everything is vectorised over the labelled pixels. They are gathered once
and sorted by region (a radix sort), so that every per-region sum, minimum
and maximum is one ``ufunc.reduceat`` and every per-region value is spread
back to the pixels with ``np.repeat``; the pieces of the orientation
profile are summed with ``np.bincount``, and the samples beside each line
are one flat ragged array. No Python loop runs over pixels, regions or
lines, except the final split of the neighbour lists into one array per
line.

Geometry conventions (``shared/DESIGN.md``): x to the right, y down, origin
at the centre of the top-left pixel, angles in degrees measured from +x
toward +y. For a line from endpoint 1 ``(x1, y1)`` to endpoint 2
``(x2, y2)`` with unit direction ``d = (dx, dy)``, the *left* normal is
``n_left = (dy, -dx)``: the walker's left hand as the image is seen on a
screen (y down). Walking to the right (``d = (1, 0)``) the left side is up
(smaller y); walking down (``d = (0, 1)``) the left side is +x.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from hephaestos.vision.gradient import Gradient

__all__ = ["measure_attributes", "ATTRIBUTE_NAMES"]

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
)

# A resultant (sum of weighted unit vectors) shorter than this is no direction.
_TINY = 1e-9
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
    px = _gather_pixels(grey, gradient, labels, n)
    grey_mean, grey_variance = _grey_statistics(px)
    orientation = _circular_mean(px.sum(px.wcos), px.sum(px.wsin))  # NaN where no gradient at all
    line = _line_frames(endpoints, orientation)
    t, s, across = _project(px, line)
    t_lo, t_hi = np.minimum.reduceat(t, px.starts), np.maximum.reduceat(t, px.starts)
    s_lo, s_hi = np.minimum.reduceat(s, px.starts), np.maximum.reduceat(s, px.starts)
    grey_left, grey_right = _side_means(grey, line, s_lo, s_hi, side_offset)
    orientation = _fill_orientation(orientation, line, grey_left, grey_right)
    mos, excess = _straightness(px, t, t_lo, t_hi, orientation, mos_pieces, mos_min_piece_length, mos_confidence)
    return {
        "grey_mean": grey_mean,
        "grey_variance": grey_variance,
        "orientation": orientation,
        "grey_left": grey_left,
        "grey_right": grey_right,
        "contrast": np.abs(grey_left - grey_right),
        "steepness": px.sum(across) / px.counts,
        "n_pixels": px.counts.copy(),
        "region_length": (t_hi - t_lo + 1.0).astype(np.float64),
        "region_width": (s_hi - s_lo + 1.0).astype(np.float64),
        "mos": mos,
        "straight": excess <= max_mos,
        "moments": _moments(px),
        "neighbours": _neighbours(labels, n, px),
    }


# --------------------------------------------------------------------------- input


def _no_lines() -> dict[str, np.ndarray | list[np.ndarray]]:
    """The columns of a drawing without lines."""
    out: dict[str, np.ndarray | list[np.ndarray]] = {k: np.zeros(0) for k in ATTRIBUTE_NAMES}
    out.update(n_pixels=np.zeros(0, np.int64), straight=np.zeros(0, bool), moments=np.zeros((0, 6)), neighbours=[])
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


@dataclass(frozen=True)
class _Pixels:
    """The labelled pixels, gathered once and sorted by region (float32 columns).

    Region k (row k - 1) holds pixels ``starts[k-1] : starts[k-1] + counts[k-1]``.
    """

    starts: np.ndarray
    counts: np.ndarray
    index: np.ndarray  # flat index into the (H, W) image
    x: np.ndarray
    y: np.ndarray
    grey: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    weight: np.ndarray  # gradient magnitude
    wcos: np.ndarray  # magnitude * cos(orientation) = -gx
    wsin: np.ndarray  # magnitude * sin(orientation) = -gy

    def sum(self, values: np.ndarray) -> np.ndarray:
        """Per-region sums of a pixel column, accumulated in float64."""
        return np.add.reduceat(values, self.starts, dtype=np.float64)

    def spread(self, per_region: np.ndarray, dtype: type = np.float32) -> np.ndarray:
        """A per-region column repeated onto the region's pixels."""
        return np.repeat(per_region.astype(dtype, copy=False), self.counts)


def _gather_pixels(grey: np.ndarray, gradient: Gradient, labels: np.ndarray, n: int) -> _Pixels:
    """Collect the columns of every labelled pixel, sorted by region, with one index array."""
    flat = labels.ravel()
    idx = np.flatnonzero(flat != 0)  # on a boolean image: several times faster than on int32
    lab = flat.take(idx)
    counts = np.bincount(lab, minlength=n + 1)
    _check_every_region_has_pixels(counts)
    idx = idx.take(_region_order(lab, n))
    # Integer division is several times faster in 32 bits.
    small = idx.astype(np.int32) if labels.size < 1 << 31 else idx
    yi = small // labels.shape[1]
    xi = small - yi * labels.shape[1]
    counts = counts[1:].astype(np.int64)
    # Gradient's orientation is the direction of (-gx, -gy) and its magnitude
    # their length, so magnitude * (cos, sin)(orientation) is (-gx, -gy).
    gx, gy = _take(gradient.gx, idx), _take(gradient.gy, idx)
    return _Pixels(
        starts=np.cumsum(counts) - counts,
        counts=counts,
        index=idx,
        x=xi.astype(np.float32),
        y=yi.astype(np.float32),
        grey=_take(grey, idx),
        gx=gx,
        gy=gy,
        weight=_take(gradient.magnitude, idx),
        wcos=-gx,
        wsin=-gy,
    )


def _region_order(lab: np.ndarray, n: int) -> np.ndarray:
    """Stable order of the pixels by region id.

    numpy sorts 16-bit keys by radix (linear time); ids above 65535 are
    sorted by their low 16 bits and then, stably, by their high bits.
    """
    if n < 1 << 16:
        return np.argsort(lab.astype(np.uint16), kind="stable")
    low = np.argsort((lab & 0xFFFF).astype(np.uint16), kind="stable")
    high = np.argsort((lab.take(low) >> 16).astype(np.uint16), kind="stable")
    return low.take(high)


def _take(image: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Pixels ``idx`` of the flattened ``image`` as float32."""
    return np.asarray(image).ravel().take(idx).astype(np.float32, copy=False)


# --------------------------------------------------------------------------- grey and orientation


def _grey_statistics(px: _Pixels) -> tuple[np.ndarray, np.ndarray]:
    """Mean and population variance of grey per region."""
    mean = px.sum(px.grey) / px.counts
    # Second pass on the deviations: no cancellation of large squares.
    dev = px.grey - px.spread(mean)
    return mean, px.sum(dev * dev) / px.counts


def _circular_mean(sum_c: np.ndarray, sum_s: np.ndarray) -> np.ndarray:
    """Angle (degrees, [0, 360)) of resultants; NaN where a resultant vanishes."""
    ang = np.degrees(np.arctan2(sum_s, sum_c)) % 360.0
    ang[np.hypot(sum_c, sum_s) <= _TINY] = np.nan
    return ang


def _fill_orientation(
    orientation: np.ndarray, line: "_Frames", grey_left: np.ndarray, grey_right: np.ndarray
) -> np.ndarray:
    """Give a region without gradient the line normal toward its darker side."""
    missing = np.flatnonzero(np.isnan(orientation))
    if missing.size:
        sign = np.where(grey_left[missing] <= grey_right[missing], 1.0, -1.0)
        orientation = orientation.copy()
        orientation[missing] = np.degrees(np.arctan2(sign * line.ny[missing], sign * line.nx[missing])) % 360.0
    return orientation


# --------------------------------------------------------------------------- geometry


@dataclass(frozen=True)
class _Frames:
    """Per-line frame (row k - 1 = line k): origin, unit direction, left normal, length."""

    x1: np.ndarray
    y1: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    nx: np.ndarray
    ny: np.ndarray
    length: np.ndarray


def _line_frames(endpoints: np.ndarray, orientation: np.ndarray) -> _Frames:
    """Unit direction and left normal of each line.

    A line of zero length takes the region's mean orientation turned by
    +90 degrees as its direction, so that its left normal is the mean
    orientation; a region without an orientation either takes the +x axis.
    """
    x1, y1, x2, y2 = endpoints.T
    vx, vy = x2 - x1, y2 - y1
    length = np.hypot(vx, vy)
    degenerate = length <= _TINY
    theta = np.deg2rad(np.nan_to_num(orientation, nan=90.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        dx = np.where(degenerate, -np.sin(theta), vx / length)
        dy = np.where(degenerate, np.cos(theta), vy / length)
    return _Frames(x1, y1, dx, dy, dy, -dx, length)


def _project(px: _Pixels, line: _Frames) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per pixel: coordinates along (t) and across (s, + on the left) its line, and ``|g . n|``."""
    ox = px.x - px.spread(line.x1)
    oy = px.y - px.spread(line.y1)
    dx, dy = px.spread(line.dx), px.spread(line.dy)
    t = ox * dx + oy * dy
    s = ox * dy - oy * dx  # (ox, oy) . n_left with n_left = (dy, -dx)
    across = np.abs(px.gx * dy - px.gy * dx)
    return t, s, across


# --------------------------------------------------------------------------- grey beside the line


def _side_means(
    grey: np.ndarray, line: _Frames, s_lo: np.ndarray, s_hi: np.ndarray, offset: float
) -> tuple[np.ndarray, np.ndarray]:
    """Mean grey just outside the region on the left and on the right of each line.

    Line k gets ``m = ceil(length) + 1`` points (at least 2) evenly spaced
    from endpoint 1 to endpoint 2 on each side, moved along the left normal
    to ``s_hi + offset`` (left) and ``s_lo - offset`` (right). The sides are
    groups ``0..n-1`` (left of lines 1..n) and ``n..2n-1`` (right); each
    group is a start point and a step, expanded into one flat ragged array
    of samples with ``np.repeat`` and sampled bilinearly by ``cv2.remap``.
    """
    n = line.length.size
    m = np.tile(np.maximum(np.ceil(line.length).astype(np.intp) + 1, 2), 2)
    side = np.concatenate([s_hi + offset, s_lo - offset])
    x1, y1, dx, dy, nx, ny = (np.tile(v, 2) for v in (line.x1, line.y1, line.dx, line.dy, line.nx, line.ny))
    step = np.tile(line.length, 2) / (m - 1)
    j = (np.arange(m.sum()) - np.repeat(np.cumsum(m) - m, m)).astype(np.float32)  # sample number in its group
    x = np.repeat((x1 + side * nx).astype(np.float32), m) + j * np.repeat((step * dx).astype(np.float32), m)
    y = np.repeat((y1 + side * ny).astype(np.float32), m) + j * np.repeat((step * dy).astype(np.float32), m)
    h, w = grey.shape
    inside = (x >= 0) & (x <= w - 1) & (y >= 0) & (y <= h - 1)
    values = _bilinear(grey, x, y)
    # The samples are grouped in order, every group non-empty: sums are reduceat.
    first = np.cumsum(m) - m
    sum_all = np.add.reduceat(values, first, dtype=np.float64)
    sum_in = np.add.reduceat(np.where(inside, values, 0.0), first, dtype=np.float64)
    n_in = np.add.reduceat(inside, first, dtype=np.intp)
    # A side with no sample inside the image (a line along the border) takes
    # its samples clamped to the image instead.
    means = np.where(n_in > 0, sum_in / np.maximum(n_in, 1), sum_all / m)
    return means[:n], means[n:]


def _bilinear(image: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``image`` at (x, y); points outside are clamped to the image.

    ``cv2.remap`` needs 2-D maps shorter than 32767 in both directions, so the
    points are laid out in rows of ``_REMAP_ROW``. Replicating the border
    makes a point outside the image read the nearest border pixel, exactly as
    clamping its coordinates would.
    """
    size = x.size
    rows = -(-size // _REMAP_ROW)
    map_x = np.zeros(rows * _REMAP_ROW, np.float32)
    map_y = np.zeros(rows * _REMAP_ROW, np.float32)
    map_x[:size], map_y[:size] = x, y
    shape = (rows, _REMAP_ROW)
    image = np.ascontiguousarray(image, dtype=np.float32)
    out = cv2.remap(
        image, map_x.reshape(shape), map_y.reshape(shape), cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )
    return out.ravel()[:size]


# --------------------------------------------------------------------------- straightness


def _straightness(
    px: _Pixels,
    t: np.ndarray,
    t_lo: np.ndarray,
    t_hi: np.ndarray,
    orientation: np.ndarray,
    pieces: int,
    min_piece_length: float,
    confidence: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Orientation profile along each line: MOS and excess deviation (seed 000, 6.7, fig. 6.14).

    Region k's extent along its line, ``[t_lo, t_hi]``, is cut into
    ``nb = clip(floor((t_hi - t_lo + 1) / min_piece_length), 1, pieces)``
    equal pieces numbered from the beginning of the line; a pixel at ``t``
    is in piece ``floor((t - t_lo) nb / (t_hi - t_lo + 1))``, which is below
    ``nb`` because of the ``+ 1``. The pieces are one (n, pieces) table;
    unused cells stay empty. Per piece: the magnitude-weighted circular mean
    orientation, its deviation ``dev`` from the region's mean, and the
    standard error ``se`` of that mean, ``s / sqrt(n_eff)`` with
    ``s = sqrt(-2 ln R)`` the circular standard deviation of the
    orientations *within* the region's pieces (pooled mean resultant length
    R) and ``n_eff`` the piece's pixel count.

    Returns
    -------
    mos, excess : (n,) ndarray
        ``max(dev)`` and ``max(dev - confidence * se)`` per region, degrees.
    """
    n = t_lo.size
    span = t_hi.astype(np.float64) - t_lo + 1.0
    nb = np.clip(np.floor(span / min_piece_length), 1, pieces)
    local = ((t - px.spread(t_lo)) * px.spread(nb / span)).astype(np.intp)  # >= 0, so truncation is floor
    np.minimum(local, pieces - 1, out=local)  # guard against rounding at the far end
    cell = px.spread(np.arange(0, n * pieces, pieces), np.intp)
    cell += local
    c, s = (np.bincount(cell, v, minlength=n * pieces).reshape(n, pieces) for v in (px.wcos, px.wsin))
    count = np.bincount(cell, minlength=n * pieces).reshape(n, pieces)
    resultant = np.hypot(c, s)
    with np.errstate(invalid="ignore", divide="ignore"):
        pooled = resultant.sum(axis=1) / px.sum(px.weight)
        spread = np.degrees(np.sqrt(-2.0 * np.log(np.clip(pooled, _TINY, 1.0))))
        se = np.where(count > 0, spread[:, None] / np.sqrt(np.maximum(count, 1)), 0.0)
    diff = np.degrees(np.arctan2(s, c)) - orientation[:, None]
    has_direction = resultant > _TINY
    dev = np.where(has_direction, np.abs((diff + 180.0) % 360.0 - 180.0), 0.0)
    excess = np.where(has_direction, dev - confidence * se, 0.0)
    return dev.max(axis=1), excess.max(axis=1)


# --------------------------------------------------------------------------- list of regions


def _moments(px: _Pixels) -> np.ndarray:
    """``[n, sx, sy, sxx, sxy, syy]`` of each region's pixel centres, (n, 6), float64.

    Products of coordinates below 4096 are integers below 2**24, exact in
    float32; larger images multiply in float64. Sums accumulate in float64.
    """
    x, y = px.x, px.y
    if x.size and max(float(x.max()), float(y.max())) >= 4096:
        x, y = x.astype(np.float64), y.astype(np.float64)
    cols = [px.counts.astype(np.float64)] + [px.sum(v) for v in (x, y, x * x, x * y, y * y)]
    return np.stack(cols, axis=1)


def _neighbours(labels: np.ndarray, n: int, px: _Pixels) -> list[np.ndarray]:
    """Sorted ids of the regions 8-adjacent to each region.

    Compares every labelled pixel with its right, lower, lower-right and
    lower-left neighbour (the other four directions are the same pairs seen
    from the other end), keeps the pairs of two different regions and makes
    them symmetric. Only the labelled pixels are visited (a tenth of the
    image or less), each neighbour read from the label image padded with a
    zero column on both sides and a zero row below, so that in the
    flattened image a neighbour is a fixed offset and a row's end never
    pairs with the next row's start.
    """
    h, w = labels.shape
    # 16-bit labels when they fit: half the memory traffic of the reads.
    padded = np.zeros((h + 1, w + 2), np.int16 if n < 1 << 15 else np.int32)
    padded[:h, 1 : w + 1] = labels
    flat = padded.ravel()
    wp = w + 2
    # Index in the padded image of each labelled pixel (row y moves by 2 more per row), and its id.
    at = px.index + 2 * px.y.astype(np.intp) + 1
    own = np.repeat(np.arange(1, n + 1, dtype=np.int64), px.counts)
    codes = []
    for offset in (1, wp, wp + 1, wp - 1):  # four directions, not a loop over pixels
        other = flat.take(at + offset)
        where = np.flatnonzero((other != 0) & (other != own))
        pa, pb = own.take(where), other.take(where).astype(np.int64)
        code = np.minimum(pa, pb)
        code *= n + 1
        code += np.maximum(pa, pb)
        codes.append(code)
    # Sorting and dropping repeats is much faster here than np.unique's hashing;
    # // and - instead of np.divmod, which is several times slower.
    k = n + 1
    code = np.sort(np.concatenate(codes))
    code = code[np.r_[True, code[1:] != code[:-1]]] if code.size else code
    lo = code // k
    # (lo, hi) pairs are unique with lo < hi, so both orders together are unique too: sort suffices.
    both = np.sort(np.concatenate([code, (code - lo * k) * k + lo]))
    owner = both // k
    other = both - owner * k
    ends = np.cumsum(np.bincount(owner, minlength=k)[1:]).tolist()
    # The one loop over lines: the result is a list of n arrays (views of one buffer).
    return [other[a:b] for a, b in zip([0] + ends[:-1], ends)]
