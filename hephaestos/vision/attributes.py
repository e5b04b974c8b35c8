"""The line attribute finder: attributes of every line-support region (seed 000, 6.7).

The thesis measures the attributes of a line from three sources: the grey
image (with its gradient images), the list of line-support regions and the
set of fitted lines. :func:`measure_attributes` takes all three at once and
returns one column per attribute, named as the fields of
:class:`hephaestos.models.LineAttributes`. Line length and the uncertainty of
the fit (6.11-6.12) are measured by the line estimator, not here.

Everything is vectorised over the labelled pixels: per-region sums are
``np.bincount`` with weights, per-region extremes are ``np.maximum.at``,
and the samples beside each line are one flattened ragged array built with
``np.repeat``. No Python loop runs over pixels, regions or lines, except the
final split of the neighbour lists into one array per line.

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
            standard error is ``s * sqrt(sum w^2) / sum w`` over the piece's
            magnitudes w, with ``s = sqrt(-2 ln R)`` the circular standard
            deviation within the region's pieces (R: their pooled mean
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
    The thesis notes (6.7) that steepness times width is about the contrast;
    with a gradient in grey levels per pixel and a region as wide as the
    edge's ramp the three attributes agree in that way.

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
    px = _gather_pixels(grey, gradient, labels)
    counts = np.bincount(px.lab, minlength=n + 1)
    _check_every_region_has_pixels(counts)
    counts = counts.astype(np.float64)
    counts[0] = 1.0  # row 0 (no region) is dropped from every column; keep it finite

    grey_mean, grey_variance = _grey_statistics(px, counts)
    sum_c = np.bincount(px.lab, px.wcos, minlength=n + 1)
    sum_s = np.bincount(px.lab, px.wsin, minlength=n + 1)
    orientation = _circular_mean(sum_c, sum_s)  # NaN where no gradient at all
    line = _line_frames(endpoints, orientation)

    t, s = _project(px, line)
    t_lo, t_hi = _extremes(px.lab, t, n)
    s_lo, s_hi = _extremes(px.lab, s, n)
    grey_left, grey_right = _side_means(grey, line, s_lo, s_hi, side_offset)
    orientation = _fill_orientation(orientation, line, grey_left, grey_right)

    steep = np.bincount(px.lab, np.abs(px.gx * line.nx[px.lab] + px.gy * line.ny[px.lab]), minlength=n + 1)
    mos, excess = _straightness(px, t, t_lo, t_hi, orientation, mos_pieces, mos_min_piece_length, mos_confidence)

    out: dict[str, np.ndarray | list[np.ndarray]] = {
        "grey_mean": grey_mean[1:],
        "grey_variance": grey_variance[1:],
        "orientation": orientation[1:],
        "grey_left": grey_left,
        "grey_right": grey_right,
        "contrast": np.abs(grey_left - grey_right),
        "steepness": (steep / counts)[1:],
        "n_pixels": counts[1:].astype(np.int64),
        "region_length": (t_hi - t_lo + 1.0)[1:],
        "region_width": (s_hi - s_lo + 1.0)[1:],
        "mos": mos[1:],
        "straight": excess[1:] <= max_mos,
        "moments": _moments(px, counts),
        "neighbours": _neighbours(labels, n),
    }
    return out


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
    return grey, labels.astype(np.int32, copy=False), endpoints


def _check_every_region_has_pixels(counts: np.ndarray) -> None:
    """Raise when a line id owns no pixel: its attributes cannot be measured."""
    empty = np.flatnonzero(counts[1:] == 0) + 1
    if empty.size:
        shown = ", ".join(str(k) for k in empty[:10]) + (" ..." if empty.size > 10 else "")
        raise ValueError(f"labels: line ids {shown} have no pixels ({empty.size} of {counts.size - 1})")


@dataclass(frozen=True)
class _Pixels:
    """The labelled pixels, gathered once, raster order (float32 columns)."""

    lab: np.ndarray  # region id, 1..n
    x: np.ndarray
    y: np.ndarray
    grey: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    weight: np.ndarray  # gradient magnitude
    wcos: np.ndarray  # magnitude * cos(orientation)
    wsin: np.ndarray  # magnitude * sin(orientation)


def _gather_pixels(grey: np.ndarray, gradient: Gradient, labels: np.ndarray) -> _Pixels:
    """Collect the columns of every labelled pixel with one index array."""
    flat = labels.ravel()
    idx = np.flatnonzero(flat)
    yi, xi = np.divmod(idx, labels.shape[1])
    weight = _take(gradient.magnitude, idx)
    theta = np.deg2rad(_take(gradient.orientation, idx))
    return _Pixels(
        lab=flat[idx].astype(np.intp),  # intp: bincount and take do not convert it again
        x=xi.astype(np.float32),
        y=yi.astype(np.float32),
        grey=_take(grey, idx),
        gx=_take(gradient.gx, idx),
        gy=_take(gradient.gy, idx),
        weight=weight,
        wcos=weight * np.cos(theta),
        wsin=weight * np.sin(theta),
    )


def _take(image: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Pixels ``idx`` of the flattened ``image`` as float32."""
    return np.asarray(image).ravel()[idx].astype(np.float32, copy=False)


# --------------------------------------------------------------------------- grey and orientation


def _grey_statistics(px: _Pixels, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and population variance of grey per region (index 0 unused)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        g = px.grey.astype(np.float64)
        mean = np.bincount(px.lab, g, minlength=counts.size) / counts
        # Centred second pass: sum of squared deviations, no cancellation.
        dev = g - mean[px.lab]
        var = np.bincount(px.lab, dev * dev, minlength=counts.size) / counts
    return mean, var


def _circular_mean(sum_c: np.ndarray, sum_s: np.ndarray) -> np.ndarray:
    """Angle (degrees, [0, 360)) of resultants; NaN where a resultant vanishes."""
    ang = np.degrees(np.arctan2(sum_s, sum_c)) % 360.0
    ang[np.hypot(sum_c, sum_s) <= _TINY] = np.nan
    return ang


def _fill_orientation(
    orientation: np.ndarray, line: "_Frames", grey_left: np.ndarray, grey_right: np.ndarray
) -> np.ndarray:
    """Give a region without gradient the line normal toward its darker side."""
    missing = np.flatnonzero(np.isnan(orientation[1:])) + 1
    if missing.size:
        toward_left = grey_left[missing - 1] <= grey_right[missing - 1]
        sign = np.where(toward_left, 1.0, -1.0)
        nx, ny = sign * line.nx[missing], sign * line.ny[missing]
        orientation = orientation.copy()
        orientation[missing] = np.degrees(np.arctan2(ny, nx)) % 360.0
    return orientation


# --------------------------------------------------------------------------- geometry


@dataclass(frozen=True)
class _Frames:
    """Per-line frame, index 0 unused: origin, unit direction, left normal, length."""

    x1: np.ndarray
    y1: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    nx: np.ndarray
    ny: np.ndarray
    length: np.ndarray


def _line_frames(endpoints: np.ndarray, orientation: np.ndarray) -> _Frames:
    """Unit direction and left normal of each line, with a row 0 for label 0.

    A line of zero length takes the region's mean orientation turned by
    +90 degrees as its direction, so that its left normal is the mean
    orientation; a region without an orientation either takes the +x axis.
    """
    ep = np.vstack([np.zeros((1, 4)), endpoints])
    vx, vy = ep[:, 2] - ep[:, 0], ep[:, 3] - ep[:, 1]
    length = np.hypot(vx, vy)
    degenerate = length <= _TINY
    theta = np.deg2rad(np.nan_to_num(orientation, nan=90.0))
    # Perpendicular to the gradient: rotate the orientation by +90 degrees.
    fallback_x, fallback_y = -np.sin(theta), np.cos(theta)
    with np.errstate(invalid="ignore", divide="ignore"):
        dx = np.where(degenerate, fallback_x, vx / length)
        dy = np.where(degenerate, fallback_y, vy / length)
    return _Frames(ep[:, 0], ep[:, 1], dx, dy, dy, -dx, length)


def _project(px: _Pixels, line: _Frames) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates of every pixel along (t) and across (s, + on the left) its line."""
    ox = px.x - line.x1[px.lab].astype(np.float32)
    oy = px.y - line.y1[px.lab].astype(np.float32)
    dx, dy = line.dx[px.lab].astype(np.float32), line.dy[px.lab].astype(np.float32)
    t = ox * dx + oy * dy
    s = ox * dy - oy * dx  # (ox, oy) . n_left with n_left = (dy, -dx)
    return t, s


def _extremes(lab: np.ndarray, v: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-region minimum and maximum of ``v`` (float64, index 0 unused)."""
    # Same dtype for target and values: ufunc.at has a fast path only then.
    lo = np.full(n + 1, np.inf, dtype=v.dtype)
    hi = np.full(n + 1, -np.inf, dtype=v.dtype)
    np.minimum.at(lo, lab, v)
    np.maximum.at(hi, lab, v)
    lo[0] = hi[0] = 0.0
    return lo.astype(np.float64), hi.astype(np.float64)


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
    of samples with ``np.repeat``, block by block (see `_group_blocks`).
    """
    n = line.length.size - 1
    length = line.length[1:]
    m = np.tile(np.maximum(np.ceil(length).astype(np.intp) + 1, 2), 2)
    side = np.concatenate([s_hi[1:] + offset, s_lo[1:] - offset])
    x1, y1, dx, dy, nx, ny = (np.tile(v[1:], 2) for v in (line.x1, line.y1, line.dx, line.dy, line.nx, line.ny))
    step = np.tile(length, 2) / (m - 1)
    start_x, start_y = x1 + side * nx, y1 + side * ny
    step_x, step_y = step * dx, step * dy
    image = _padded_to_two(np.asarray(grey, dtype=np.float32))
    h, w = grey.shape
    sum_in = np.zeros(2 * n)
    n_in = np.zeros(2 * n)
    sum_all = np.zeros(2 * n)
    for g0, g1 in _group_blocks(m):  # blocks of ~2**16 samples bound the temporaries, not a loop over lines
        group = np.repeat(np.arange(g0, g1), m[g0:g1])
        j = (np.arange(group.size) - (np.cumsum(m[g0:g1]) - m[g0:g1] - 0)[group - g0]).astype(np.float32)
        x = start_x.astype(np.float32)[group] + j * step_x.astype(np.float32)[group]
        y = start_y.astype(np.float32)[group] + j * step_y.astype(np.float32)[group]
        inside = (x >= 0) & (x <= w - 1) & (y >= 0) & (y <= h - 1)
        values = _bilinear(image, np.clip(x, 0, w - 1, out=x), np.clip(y, 0, h - 1, out=y))
        sum_all += np.bincount(group, values, minlength=2 * n)
        sum_in += np.bincount(group, np.where(inside, values, 0), minlength=2 * n)
        n_in += np.bincount(group, inside, minlength=2 * n)
    # A side with no sample inside the image (a line along the border) takes its clamped samples.
    means = np.where(n_in > 0, sum_in / np.maximum(n_in, 1), sum_all / m)
    return means[:n], means[n:]


def _group_blocks(sizes: np.ndarray, block: int = 1 << 16) -> list[tuple[int, int]]:
    """Consecutive ranges of groups holding about ``block`` samples each."""
    ends = np.cumsum(sizes)
    cuts = np.searchsorted(ends, np.arange(block, int(ends[-1]), block), side="right") if sizes.size else []
    bounds = np.unique(np.r_[0, cuts, sizes.size]).tolist()
    return list(zip(bounds[:-1], bounds[1:]))


def _padded_to_two(image: np.ndarray) -> np.ndarray:
    """``image`` repeated at its edge to at least 2x2, so a 2x2 cell always exists."""
    if min(image.shape) < 2:
        image = np.pad(image, ((0, int(image.shape[0] < 2)), (0, int(image.shape[1] < 2))), mode="edge")
    return image


def _bilinear(image: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of a float32 ``image`` (at least 2x2) at points inside it.

    The top-left pixel of the 2x2 cell is clamped one short of the last row
    and column, so its partners always exist; the weight then reaches 1 at
    the border.
    """
    h, w = image.shape
    x0 = np.minimum(x.astype(np.intp), w - 2)  # x >= 0, so truncation is floor
    y0 = np.minimum(y.astype(np.intp), h - 2)
    fx, fy = x - x0.astype(np.float32), y - y0.astype(np.float32)
    flat = image.ravel()
    i = y0 * w + x0
    top = flat.take(i) * (1 - fx) + flat.take(i + 1) * fx
    bottom = flat.take(i + w) * (1 - fx) + flat.take(i + w + 1) * fx
    return top * (1 - fy) + bottom * fy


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
    equal pieces numbered from the beginning of the line; the pieces of all
    regions are one flat array (region k's from ``first[k]``). Per piece: the
    magnitude-weighted circular mean orientation, its deviation ``dev`` from
    the region's mean, and the standard error ``se`` of that mean,
    ``s / sqrt(n_eff)`` with ``s = sqrt(-2 ln R)`` the circular standard
    deviation of the orientations *within* the region's pieces (pooled mean
    resultant length R) and ``n_eff = (sum w)^2 / sum w^2``.

    Returns
    -------
    mos, excess : (n + 1,) ndarray
        ``max(dev)`` and ``max(dev - confidence * se)`` per region, degrees
        (index 0 unused).
    """
    n = t_lo.size - 1
    span = t_hi - t_lo + 1.0
    nb = np.clip(np.floor(span / min_piece_length), 1, pieces).astype(np.intp)
    nb[0] = 1
    first = np.cumsum(nb) - nb
    lab = px.lab
    # piece = first + floor((t - t_lo) * nb / span), capped at the region's last piece.
    scale = nb / span
    shift = first - t_lo * scale
    piece = np.floor(t * scale[lab] + shift[lab]).astype(np.intp)
    np.minimum(piece, (first + nb - 1)[lab], out=piece)
    total = int(first[-1] + nb[-1])
    c = np.bincount(piece, px.wcos, minlength=total)
    s = np.bincount(piece, px.wsin, minlength=total)
    w = np.bincount(piece, px.weight, minlength=total)
    w2 = np.bincount(piece, px.weight * px.weight, minlength=total)
    owner = np.repeat(np.arange(n + 1), nb)
    resultant = np.hypot(c, s)
    with np.errstate(invalid="ignore", divide="ignore"):
        pooled = np.bincount(owner, resultant, minlength=n + 1) / np.bincount(owner, w, minlength=n + 1)
        spread = np.degrees(np.sqrt(-2.0 * np.log(np.clip(pooled, _TINY, 1.0))))
        se = spread[owner] * np.sqrt(w2) / w
    diff = np.degrees(np.arctan2(s, c)) - orientation[owner]
    has_direction = resultant > _TINY
    dev = np.where(has_direction, np.abs((diff + 180.0) % 360.0 - 180.0), 0.0)
    excess = np.where(has_direction, dev - confidence * np.nan_to_num(se), 0.0)
    return np.maximum.reduceat(dev, first), np.maximum.reduceat(excess, first)


# --------------------------------------------------------------------------- list of regions


def _moments(px: _Pixels, counts: np.ndarray) -> np.ndarray:
    """``[n, sx, sy, sxx, sxy, syy]`` of each region's pixel centres, (n, 6)."""
    x, y = px.x.astype(np.float64), px.y.astype(np.float64)
    size = counts.size
    cols = [counts] + [np.bincount(px.lab, w, minlength=size) for w in (x, y, x * x, x * y, y * y)]
    return np.stack(cols, axis=1)[1:]


def _neighbours(labels: np.ndarray, n: int) -> list[np.ndarray]:
    """Sorted ids of the regions 8-adjacent to each region.

    Compares every pixel with its right, lower, lower-right and lower-left
    neighbour (the other four directions are the same pairs seen from the
    other end), keeps the pairs of two different regions and makes them
    symmetric. The image is padded with a zero column on both sides and a
    zero row below, so that in the flattened image a neighbour is a fixed
    offset and a row's end never pairs with the next row's start.
    """
    h, w = labels.shape
    padded = np.zeros((h + 1, w + 2), np.int32)
    padded[:h, 1 : w + 1] = labels
    flat = padded.ravel()
    wp = w + 2
    codes = []
    for offset in (1, wp, wp + 1, wp - 1):  # four directions, not a loop over pixels
        a, b = flat[:-offset], flat[offset:]
        touch = a != b
        touch &= a > 0
        touch &= b > 0
        where = np.flatnonzero(touch)
        pa, pb = a.take(where), b.take(where)
        code = np.minimum(pa, pb).astype(np.int64)
        code *= n + 1
        code += np.maximum(pa, pb)
        codes.append(code)
    # Sorting and dropping repeats is much faster here than np.unique's hashing.
    code = np.sort(np.concatenate(codes))
    code = code[np.r_[True, code[1:] != code[:-1]]] if code.size else code
    lo, hi = np.divmod(code, n + 1)
    # (lo, hi) pairs are unique with lo < hi, so both orders together are unique too: sort suffices.
    both = np.sort(np.concatenate([code, hi * (n + 1) + lo]))
    owner, other = np.divmod(both, n + 1)
    ends = np.cumsum(np.bincount(owner, minlength=n + 1)[1:]).tolist()
    # The one loop over lines: the result is a list of n arrays (views of one buffer).
    return [other[a:b] for a, b in zip([0] + ends[:-1], ends)]
