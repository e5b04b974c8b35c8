"""The far side of a thin bar: the edge a detected line's neighbour hides.

A bar a few pixels wide (a butt seam's dark gap, a thin bright strip) has two
antiparallel edges. Blurred, their gradients overlap and cancel in part: each
side's peak falls below a step's of the same contrast, and it moves outward,
away from the bar's middle. At low contrast the region of one side then often
breaks into noise while the other side's holds, and the bar is found as one
line. Traced on the tuning scenes of the low-contrast family, most of the
seams' missed length was such a side: the only line near it was the other
side's, on the far side of the bar (docs/benchmarks.md, "Thin bars").

Given the line of one side, the other side's position is known to within the
bar's width, and one test of a known line is far more sensitive than region
growing. For every line, the gradient across it is averaged along its length
at whole-pixel offsets on both sides; where, a few pixels away, it points the
opposite way to the line's own, and its mean along the moved line stands out
of the noise (:data:`DEFAULT_BAR_SNR`), that is the bar's other side. Its line
(the detected line moved there, reversed so that its darker side is on its
right) takes the free pixels along it whose gradient agrees as its region, is
cut where those stop or where that side was found already (one edge, one
line), and joins when its own mean stands out as well.

Both sides of such a pair are then moved back onto their edges: a blurred
step's gradient is a Gaussian of the blur's sigma, measured on the image's own
isolated strong edges (the integral of a line's profile over its peak), and
two antiparallel steps 2 h apart under that blur have their gradient peaks a
known distance apart, which is inverted for h. The blur is measured, not
assumed, so the correction follows the camera's focus and the preprocessing.

On a clear scene (no coarse pass) a rust of the clutter family's strength
breaks the weaker side's regions as low contrast does: traced on its tuning
scenes (docs/benchmarks.md, "Bars and long walks on clear scenes"), 4 % of
the truth's length was missed beside the found other side of a bar of the
other polarity, the largest share of what was missed. There the detector asks
for the clear scene's test, at less cost: only the lines of at least
`~hephaestos.vision.ends.CLEAR_MIN_LENGTH` are tested (the shorter ones held
little of the gain), each profile from
`~hephaestos.vision.ends.CLEAR_STRENGTH_SAMPLES` samples spread along it (the
edge stands well above the noise), the z-scores from samples the
significance's spacing apart, a side is found where any region of its
polarity runs, and nothing moves: the blur measured on a rusty scene's steps
is the texture's, and the moves took more recall than the sides gave.
"""

from __future__ import annotations

import dataclasses
import math
from functools import lru_cache
from typing import Any

import numpy as np
from numba import njit

from hephaestos.geometry import segment_frames
from hephaestos.vision._pixel_lists import merge_regions
from hephaestos.vision.coarse import (
    _FOUND_REACH, _samples_along, _subset, found_edges, gradient_agrees, pixels_across,
)
from hephaestos.vision.ends import CLEAR_MIN_LENGTH, CLEAR_STRENGTH_SAMPLES
from hephaestos.vision.fit import LineFit, fit_on_lines, fit_region_pixels
from hephaestos.vision.gradient import Gradient, gradient_at
from hephaestos.vision.regions import ActivePixels

__all__ = ["DEFAULT_BAR_REACH", "DEFAULT_BAR_SNR", "add_bar_sides", "bar_sides"]

#: The reach (px) of the profile across a line in which a bar's other side is
#: looked for (its peak at most a pixel less far). Beyond about three times
#: the blur two edges are resolved and each is found by itself; a camera's
#: 2 px and the preprocessing's 1.4 make 2.4, and under it a seam's or a
#: stiffener side's peaks stand 5-7 px apart. Farther, resolved edges pair
#: and are moved off (docs/benchmarks.md, "Line ends on faint scenes").
DEFAULT_BAR_REACH = 8
# Nearest offset (px) of the other side: closer, the line's own blurred edge.
_NEAREST = 2
# The other side's free pixels more than this far apart along it (px) cut it: the
# stretch between is one it shares with a line found there.
_GAP = 8.0
#: A bar's other side joins when the mean over its length of the gradient
#: across it, toward its brighter side, is at least this many standard errors
#: of the gradient's noise (samples the significance's spacing apart taken as
#: independent) above zero. The direction count of the significance test
#: misses most of a faint seam's other side (on a tuning low-contrast scene 11
#: of the 48 sides it found), a mean of the gradient itself does not; at 6 a
#: Gaussian noise's tail is about 1e-9, so the thousands of lines times offsets
#: tried in an image give no side of noise, and the rules judge the others.
DEFAULT_BAR_SNR = 6.0
# Spacing (px) of the samples along a line for its profile across: the preprocessing's
# smoothing makes neighbouring pixels' gradients nearly the same, and this is the cost of the test.
_STRIDE = 2
_ALL_SAMPLES = np.iinfo(np.int64).max
# The steps the blur is measured on: a mean gradient of at least _STEP_SNR times the
# gradient's noise, less than _STEP_END of it at the profile's ends (no other edge
# within reach), and at least _MIN_STEPS of them in the image.
_STEP_SNR = 2.0
_STEP_END = 0.1
_MIN_STEPS = 5


def bar_sides(
    gradient: Gradient, grey: np.ndarray, fit: LineFit, taken: np.ndarray, found: np.ndarray,
    parameters: dict[str, Any], gradient_noise: float, *, clear: bool = False,
) -> tuple[np.ndarray, tuple[ActivePixels, np.ndarray, int, LineFit, tuple[np.ndarray, ...]]]:
    """The lines of ``fit`` with the bars' sides moved onto their edges, and the bars' other sides as new regions.

    Returns the (n, 4) endpoints of ``fit``'s lines, moved where they are a
    bar's side, and the new regions: their pixels (raster order), ids 1..n,
    n, fit and ``gradient_at`` of the pixels, as `coarse_regions` gives them.
    ``clear``: the clear scene's test (module notes): only the lines of at
    least `CLEAR_MIN_LENGTH` are tested, each profile from at most
    `CLEAR_STRENGTH_SAMPLES` samples, and nothing moves.
    """
    tested = np.flatnonzero(segment_frames(fit.endpoints)[0] >= CLEAR_MIN_LENGTH) if clear else slice(None)
    offset, owner, profile = _other_side(gradient, fit.endpoints[tested], DEFAULT_BAR_REACH,
                                         CLEAR_STRENGTH_SAMPLES if clear else _ALL_SAMPLES)
    if clear:
        owner = tested[owner]
    # The whole side first: where its runs stand out, so does it (the found stretches are strong too).
    side = _moved(fit.endpoints[owner], offset)
    stride = parameters["nfa_spacing"] if clear else 1.0  # the clear scene's z-scores from independent samples only
    bar = _snr_along(gradient, side, parameters["nfa_spacing"], stride) >= DEFAULT_BAR_SNR * gradient_noise
    offset, owner, lines = offset[bar], owner[bar], side[bar]
    moved = fit.endpoints.copy()
    if not clear:
        move, offset = _on_edges(profile, owner, offset, gradient_noise)
        moved[owner] += np.tile(move[:, None] * segment_frames(fit.endpoints[owner])[2], 2)
        lines = _moved(fit.endpoints[owner], offset)
    pixels, labels, n, runs = (_clear_side_pixels if clear else _side_pixels)(lines, taken, found, gradient, parameters)
    values = gradient_at(grey, pixels.x, pixels.y)
    weights = np.square(values[3], dtype=np.float64) if parameters["weighted_fit"] else None
    fitted = fit_region_pixels(pixels, labels, n, gradient, weights=weights, pixel_gradient=values[1:3])
    placed = fit_on_lines(fitted, runs, pixels, labels, weights)
    strong = _snr_along(gradient, runs, parameters["nfa_spacing"], stride) >= DEFAULT_BAR_SNR * gradient_noise
    return moved, _subset(pixels, labels, placed, values, strong)


def _found(
    lines: np.ndarray, owner: np.ndarray, t: np.ndarray, unit: np.ndarray, right: np.ndarray, found: np.ndarray,
    gradient: Gradient, n_sectors: int,
) -> np.ndarray:
    """(m,) whether a pixel of ``found`` of the line's polarity lies within ``_FOUND_REACH`` px of each sample.

    Across the line at whole-pixel offsets (the nearest pixel), about each
    sample (``owner``'s line, ``t`` px along it); a pixel is of the line's
    polarity when its gradient agrees with the line (`gradient_agrees`): that side
    of the bar was found there.
    """
    steps = np.arange(-_FOUND_REACH, _FOUND_REACH + 1, dtype=np.float64)
    index = pixels_across(lines, unit, right, owner, t, steps, found.shape).ravel()
    near = found.ravel()[index]
    sample = np.repeat(np.arange(len(owner)), len(steps))
    near[near] = gradient_agrees(gradient, index[near], right[owner[sample[near]]], n_sectors)
    return np.bincount(sample[near], minlength=len(owner)) > 0


def _on_edges(
    profile: np.ndarray, owner: np.ndarray, offset: np.ndarray, gradient_noise: float
) -> tuple[np.ndarray, np.ndarray]:
    """Where each bar side ``owner`` and its other side lie (px to its right), on their edges by the image's blur.

    The blur is the median over the isolated strong steps (no bar, a mean
    gradient of at least ``_STEP_SNR`` noise sigmas, and little gradient at
    the profile's ends) of their profile's integral over its peak divided by
    sqrt(2 pi): a Gaussian's sigma. The bar's middle is halfway between its
    sides' gradient peaks (the line's own refined like the other's), its
    half-width the inverse of `_bar_peaks`. With fewer than ``_MIN_STEPS``
    steps nothing moves. Returns the line's move and the other side's offset.
    """
    reach = (profile.shape[1] - 1) // 2
    own = -profile[:, reach]
    step = (own >= _STEP_SNR * gradient_noise) & (np.abs(profile[:, [0, -1]]).max(axis=1) < _STEP_END * own)
    step[owner] = False
    if step.sum() < _MIN_STEPS:
        return np.zeros(len(owner)), offset
    lobe = np.clip(-profile[step], 0.0, None).sum(axis=1)
    sigma = float(np.median(lobe / (own[step] * np.sqrt(2.0 * np.pi))))
    own_peak = _vertex(-profile[owner], np.full(len(owner), reach))
    middle, half = 0.5 * (own_peak + offset), 0.5 * np.abs(offset - own_peak)
    peaks, widths = _bar_peaks()
    edge = np.minimum(sigma * np.interp(half / sigma, peaks, widths), half)
    side = np.sign(offset)
    return middle - side * edge, middle + side * edge


def _vertex(profile: np.ndarray, best: np.ndarray) -> np.ndarray:
    """(m,) the offset (px, from the profile's middle) of the parabola through each row's ``best`` sample and
    its neighbours, within half a pixel of it (``best`` itself where the three do not curve down)."""
    rows = np.arange(len(profile))
    before, at, after = profile[rows, best - 1], profile[rows, best], profile[rows, best + 1]
    curvature = before - 2.0 * at + after
    shift = np.where(curvature < 0, 0.5 * (before - after) / np.where(curvature < 0, curvature, -1.0), 0.0)
    return best - (profile.shape[1] - 1) // 2 + np.clip(shift, -0.5, 0.5)


@lru_cache(maxsize=1)
def _bar_peaks() -> tuple[np.ndarray, np.ndarray]:
    """Where the gradient of a bar of half-width h peaks under a blur of sigma 1, for h from 0 to 5: (peak, h).

    The bar's two antiparallel steps at +-h give ``g(x) = G(x - h) - G(x + h)``;
    it peaks beyond h (at sigma itself as h goes to 0), so the peaks stand
    farther apart than the edges. Every sigma scales the same table.
    """
    h = np.linspace(0.01, 5.0, 500)[:, None]
    x = np.linspace(0.0, 7.0, 1401)[None, :]
    g = np.exp(-0.5 * (x - h) ** 2) - np.exp(-0.5 * (x + h) ** 2)
    return x[0, np.argmax(g, axis=1)], h[:, 0]


def _snr_along(gradient: Gradient, endpoints: np.ndarray, spacing: float, stride: float = 1.0) -> np.ndarray:
    """(n,) the mean gradient along each line's normal toward its brighter side (samples ``stride`` px apart),
    times sqrt(length / spacing).

    Divided by the gradient's noise, this is the mean's z-score under the
    noise alone: samples ``spacing`` px apart are about independent after the
    preprocessing's smoothing (`hephaestos.vision.significance`).
    """
    length = segment_frames(endpoints)[0]
    mean = _profiles(endpoints, gradient.gx, gradient.gy, np.zeros(1), stride, _ALL_SAMPLES)[:, 0]
    return -mean * np.sqrt(length / spacing)


@njit(cache=True, nogil=True, error_model="numpy")
def _profiles(endpoints, gx, gy, offsets, stride, samples):
    """(n, k) per line the mean over its samples (``stride`` px apart, the first 0.5 px from endpoint 1; the
    nearest pixel) of the gradient's component along its right-hand normal, at each of ``offsets`` (px) to its right;
    a line of more samples than ``samples`` takes that many, spread evenly along it.

    Compiled: the gathers of every sample at every offset were most of the
    cost of the bar test when written with numpy arrays.
    """
    height, width = gx.shape
    n, k = endpoints.shape[0], offsets.size
    out = np.zeros((n, k))
    for i in range(n):
        dx, dy = endpoints[i, 2] - endpoints[i, 0], endpoints[i, 3] - endpoints[i, 1]
        length = np.hypot(dx, dy)
        if length <= 0:
            continue
        ux, uy = dx / length, dy / length
        rx, ry = -uy, ux
        count = max(int(np.ceil(length / stride)), 1)
        spread = count > samples  # at most ``samples``, evenly spread
        if spread:
            count = samples
        for m in range(count):
            t = (m + 0.5) * length / count if spread else min(m * stride + 0.5, length)
            cx, cy = endpoints[i, 0] + t * ux, endpoints[i, 1] + t * uy
            for j in range(k):
                # The nearest pixel (coordinates are at least -0.5, so truncation rounds).
                col = min(max(int(cx + offsets[j] * rx + 0.5), 0), width - 1)
                row = min(max(int(cy + offsets[j] * ry + 0.5), 0), height - 1)
                out[i, j] += gx[row, col] * rx + gy[row, col] * ry
        for j in range(k):
            out[i, j] /= count
    return out


def _other_side(gradient: Gradient, endpoints: np.ndarray, reach: int,
                samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per line with a bar's other side within ``reach``: its offset (px, + on the right) and the line (0-based).

    The mean over the line's samples (``_STRIDE`` px apart, the nearest pixel) of the
    gradient's component along the line's right-hand normal, at each whole
    offset from -reach to reach: the line's own edge gives a negative mean
    about 0 (its gradient points to the brighter side, on the left), an
    antiparallel edge a positive one. The other side is the offset of the
    positive maximum at least ``_NEAREST`` px away, a maximum inside the
    profile, refined by a parabola through it and its neighbours. Also
    returns the profiles, (n, 2 reach + 1). A line of more than ``samples``
    samples takes that many, spread evenly along it.
    """
    offsets = np.arange(-reach, reach + 1, dtype=np.float64)
    profile = _profiles(endpoints, gradient.gx, gradient.gy, offsets, _STRIDE, samples)
    own = -profile[:, reach]
    far = np.abs(offsets) >= _NEAREST
    far[[0, -1]] = False  # a maximum at the profile's end may lie beyond it
    best = np.where(far[None, :], profile, -np.inf).argmax(axis=1)
    rows = np.arange(len(endpoints))
    peak = profile[rows, best]
    inside = (own > 0) & (peak > 0)
    inside &= (peak >= profile[rows, best - 1]) & (peak >= profile[rows, np.minimum(best + 1, len(offsets) - 1)])
    rows = rows[inside]
    return _vertex(profile[rows], best[inside]), rows, profile


def _moved(endpoints: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """The lines moved ``offset`` px to their right and reversed: the other side's darker side is on its right."""
    right = segment_frames(endpoints)[2]
    moved = endpoints + np.tile(offset[:, None] * right, 2)
    return moved[:, [2, 3, 0, 1]]


def _side_pixels(
    lines: np.ndarray, taken: np.ndarray, found: np.ndarray, gradient: Gradient, parameters: dict[str, Any],
) -> tuple[ActivePixels, np.ndarray, int, np.ndarray]:
    """The free pixels within a pixel of each line whose gradient agrees with it, where no region pixel of
    its polarity lies within ``_FOUND_REACH`` px (`_found`), cut into runs at ``_GAP``.

    Not only the ridge's pixels: on a faint side the ridge wanders off the
    line, and the band is what the line's attributes are measured on. Returns
    the pixels (raster order), their run ids 1..n, n and each run's line: the
    line between its pixels' extreme projections, lengthened by half a pixel
    and ``end_extension`` at both ends, as a fitted line.
    """
    height, width = taken.shape
    length, unit, right = segment_frames(lines)
    owner, t, _ = _samples_along(length)
    t = np.minimum(t, length[owner])
    # Only where the side was not found already: one edge, one line, as for the coarse pass's lines.
    alone = ~_found(lines, owner, t, unit, right, found, gradient, parameters["n_sectors"])
    owner, t = owner[alone], t[alone]
    steps = np.array([-1.0, 0.0, 1.0])
    index = pixels_across(lines, unit, right, owner, t, steps, taken.shape).ravel()
    line = np.repeat(owner, len(steps))
    keep = ~taken.ravel()[index] & gradient_agrees(gradient, index, right[line], parameters["n_sectors"])
    line, index = line[keep], index[keep]
    # One pixel, one line: the last sample written to a pixel owns it.
    writer = np.empty(height * width, np.intp)
    writer[index] = np.arange(len(index))
    own = writer[index] == np.arange(len(index))
    line, index = line[own], index[own]
    row, col = np.divmod(index, width)
    along = (col - lines[line, 0]) * unit[line, 0] + (row - lines[line, 1]) * unit[line, 1]
    return _runs(lines, unit, line, index, along, taken.shape, parameters)


def _clear_side_pixels(
    lines: np.ndarray, taken: np.ndarray, found: np.ndarray, gradient: Gradient, parameters: dict[str, Any],
) -> tuple[ActivePixels, np.ndarray, int, np.ndarray]:
    """`_side_pixels` in one compiled pass over the samples, as the clear scene's test takes them."""
    index, line, along = _free_agreeing(lines, taken, found, gradient.gx, gradient.gy,
                                        math.cos(math.pi / parameters["n_sectors"]))
    # One pixel, one line: the last sample to reach a pixel owns it.
    _, last = np.unique(index[::-1], return_index=True)
    own = np.sort(len(index) - 1 - last)
    return _runs(lines, segment_frames(lines)[1], line[own], index[own], along[own], taken.shape, parameters)


@njit(cache=True, nogil=True, error_model="numpy")
def _free_agreeing(lines, taken, found, gx, gy, cos_half):
    """Compiled: `_side_pixels`' pixels of each line, 1 px apart along it, before one pixel is given one line.

    At each sample where no pixel of ``found`` of the line's polarity lies
    within `_FOUND_REACH` px across, the pixels at -1, 0 and +1 px across that
    are not ``taken`` and whose gradient agrees with the line (within half a
    sector of its normal, ``cos_half``, the darker side on its right): their
    flat index, line and position along it.
    """
    width = taken.shape[1]
    total = 0
    for i in range(lines.shape[0]):
        total += 3 * (int(math.ceil(math.hypot(lines[i, 2] - lines[i, 0], lines[i, 3] - lines[i, 1]))) + 1)
    index, owner, along = np.empty(total, np.int64), np.empty(total, np.int64), np.empty(total)
    count = 0
    for i in range(lines.shape[0]):
        x1, y1 = lines[i, 0], lines[i, 1]
        length = math.hypot(lines[i, 2] - x1, lines[i, 3] - y1)
        if length <= 0:
            continue
        ux, uy = (lines[i, 2] - x1) / length, (lines[i, 3] - y1) / length
        rx, ry = -uy, ux
        for m in range(max(int(math.ceil(length)), 1)):
            t = min(m + 0.5, length)
            cx, cy = x1 + t * ux, y1 + t * uy
            alone = True
            for step in range(-_FOUND_REACH, _FOUND_REACH + 1):
                row, col, agrees = _across(gx, gy, cx, cy, step, rx, ry, cos_half)
                if found[row, col] and agrees:
                    alone = False
                    break
            if not alone:
                continue
            for step in range(-1, 2):
                row, col, agrees = _across(gx, gy, cx, cy, step, rx, ry, cos_half)
                if not taken[row, col] and agrees:
                    index[count], owner[count] = row * width + col, i
                    along[count] = (col - x1) * ux + (row - y1) * uy
                    count += 1
    return index[:count], owner[:count], along[:count]


@njit(cache=True, nogil=True, error_model="numpy")
def _across(gx, gy, cx, cy, step, rx, ry, cos_half):
    """Compiled: the pixel nearest ``step`` px across from (cx, cy) along (rx, ry), clamped to the image, and
    whether its gradient agrees with the line there (within ``cos_half`` of its normal, the darker side right)."""
    height, width = gx.shape
    col = min(max(int(math.floor(cx + step * rx + 0.5)), 0), width - 1)
    row = min(max(int(math.floor(cy + step * ry + 0.5)), 0), height - 1)
    g1, g2 = gx[row, col], gy[row, col]
    return row, col, -(g1 * rx + g2 * ry) > cos_half * math.hypot(g1, g2)


def _runs(
    lines: np.ndarray, unit: np.ndarray, line: np.ndarray, index: np.ndarray, along: np.ndarray,
    shape: tuple[int, int], parameters: dict[str, Any],
) -> tuple[ActivePixels, np.ndarray, int, np.ndarray]:
    """Each line's pixels cut into runs where they lie more than ``_GAP`` apart along it; small runs dropped."""
    if len(line) == 0:
        return ActivePixels(index=index, x=along, y=along, shape=shape), line, 0, np.zeros((0, 4))
    # By line, then along it: positions lie within a line's length of 0, and a key per line apart.
    span = 2.0 * float(np.abs(along).max()) + 1.0
    order = np.argsort(line * span + along)
    line, index, along = line[order], index[order], along[order]
    start = np.concatenate(([True], (line[1:] != line[:-1]) | (np.diff(along) > _GAP)))
    run = np.cumsum(start) - 1
    counts = np.bincount(run, minlength=int(start.sum()))
    alive = counts >= parameters["min_region_pixels"]
    renumber = np.concatenate(([0], np.cumsum(alive))) * np.concatenate(([0], alive))
    labels = renumber[run + 1]
    on = labels > 0
    n = int(alive.sum())
    first = np.flatnonzero(start)[alive]
    last = np.concatenate((np.flatnonzero(start)[1:] - 1, [len(line) - 1]))[alive]
    reach = 0.5 + parameters["end_extension"]
    k = line[first]
    lo, hi = along[first] - reach, along[last] + reach
    runs = np.concatenate((lines[k, :2] + lo[:, None] * unit[k], lines[k, :2] + hi[:, None] * unit[k]), axis=1)
    # Raster order, as the fit and the merge with the other regions expect.
    index, labels = index[on], labels[on]
    order = np.argsort(index, kind="stable")
    index, labels = index[order], labels[order]
    row, col = np.divmod(index, shape[1])
    pixels = ActivePixels(index=index, x=col.astype(np.float64), y=row.astype(np.float64), shape=shape)
    return pixels, labels, n, runs


def add_bar_sides(
    grey: np.ndarray, gradient: Gradient, pixels: ActivePixels, labels: np.ndarray, values: tuple[np.ndarray, ...],
    fit: LineFit, parameters: dict[str, Any], gradient_noise: float, *, clear: bool = False,
) -> tuple[ActivePixels, np.ndarray, tuple[np.ndarray, ...], LineFit]:
    """The detector's regions with the bars' sides moved and their other sides added after them (`bar_sides`).

    The regions already there keep their ids. ``clear``: the clear scene's
    test, which moves nothing, and where a side was found is where any region
    of its polarity runs (module notes).
    """
    if clear:
        taken = found = pixels.image(labels > 0, dtype=bool)
    else:  # where a line significant by itself runs, its side of a bar was found
        taken, found = found_edges(gradient, pixels, labels, fit, parameters)
    moved, (added, added_labels, n_added, added_fit, added_values) = bar_sides(
        gradient, grey, fit, taken, found, parameters, gradient_noise, clear=clear
    )
    if not clear:
        fit = _placed_on(fit, moved, pixels, labels, values, parameters)
    if n_added == 0:
        return pixels, labels, values, fit
    n = len(fit.n_pixels)
    pixels, labels, values = merge_regions((pixels, labels, values), (added, added_labels + n, added_values))
    return pixels, labels, values, fit.join(added_fit)


def _placed_on(fit: LineFit, moved: np.ndarray, pixels: ActivePixels, labels: np.ndarray,
               values: tuple[np.ndarray, ...], parameters: dict[str, Any]) -> LineFit:
    """``fit`` with its lines at ``moved``.

    The moved lines keep their region's scatter about the fitted line (the
    move is the blur's, not the pixels'), so that fit_rms means what it
    means for every line.
    """
    on = labels > 0
    own = ActivePixels(index=pixels.index[on], x=pixels.x[on], y=pixels.y[on], shape=pixels.shape)
    weights = np.square(values[3][on], dtype=np.float64) if parameters["weighted_fit"] else None
    return dataclasses.replace(fit_on_lines(fit, moved, own, labels[on], weights), fit_rms=fit.fit_rms)
