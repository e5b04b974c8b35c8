"""A second, coarser scale for the detector: the edges that the fine scale breaks into noise.

At the preprocessing's scale (a Gaussian of sigma 1.4) the ridge of a faint,
blurred or noisy edge wanders in orientation by more than a sector, so its
line-support regions break into pieces smaller than the smallest region, or
into pieces with gaps between them, and the edge is lost in part or whole.
Halving the image (a 5-tap Gaussian, then every second pixel) averages the
gradient over four times the area: the noise's gradient falls faster with
the smoothing than a blurred step's, the orientations agree along more of
the edge and its region grows whole. The coarse scale alone finds less
(neighbouring edges merge, short ones vanish), so it only adds to the fine
one: each coarse region is carried back to the full image as the full-size
gradient ridge pixels near its line that no fine region holds, and, when
enough of them remain, fitted there; its line is the more significant of
that fit (stretched to the coarse line's reach: the fine regions hold the
rest of the edge's pixels) and the coarse line itself, cut where the
full-size gradient beside it stops agreeing with it (it ran on beyond its
edge). The detector then measures its attributes and significance on the
full image with the others; only lines significant beyond the fine scale's
bound join (:data:`DEFAULT_COARSE_LOG10_NFA`), because the coarse scale is
a second round of tests.

The pass costs about as much as the fine detection, so the detector runs it
only on scenes whose strong edges stand near the noise (:func:`edge_snr`):
faint, noisy or blurred ones (`hephaestos.vision.detector.detect_lines`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np

from hephaestos.geometry import segment_frames
from hephaestos.vision.fit import LineFit, fit_on_lines, fit_region_pixels
from hephaestos.vision._pixel_lists import merge_regions
from hephaestos.vision.gradient import Gradient, gradient_at, magnitude_rank
from hephaestos.vision.regions import ActivePixels
from hephaestos.vision.significance import line_significance

if TYPE_CHECKING:
    from hephaestos.vision.detector import Detection

__all__ = [
    "DEFAULT_COARSE_BAND", "DEFAULT_COARSE_BRIDGE", "DEFAULT_COARSE_EDGE_SNR", "DEFAULT_COARSE_FLOOR_FACTOR",
    "DEFAULT_COARSE_LOG10_NFA", "add_coarse_regions", "coarse_regions", "edge_snr", "found_edges", "gradient_agrees",
    "pixels_across",
]

#: The coarse pass runs when the scene's strong edges (`edge_snr`: the 99th
#: percentile of the gradient magnitude at 512x512) stand less than this
#: many times the gradient's noise above zero: faint, noisy or blurred
#: scenes. Set on the tuning seeds, between the blurred family and the
#: default one, so that scenes whose edges the fine scale finds pay nothing;
#: the margin is thin (docs/benchmarks.md, "Scene families").
DEFAULT_COARSE_EDGE_SNR = 10.5

#: The image side (px) up to which the strong edges are the top 1 % of the
#: pixels (`edge_snr`): the size the threshold was set at.
_STRONG_EDGE_SIDE = 512.0

#: Half-width (px, full image) of the band about a coarse line from which its
#: full-size region is taken: the coarse line is good to about a coarse
#: pixel's half-width, and a fine ridge lies within a pixel of its edge.
DEFAULT_COARSE_BAND = 1.5
#: A coarse line joins only when its full-size significance is below this
#: log10 NFA, an expected false alarm per thousand images rather than per
#: image: the coarse scale is a second round of tests, and its smoothing
#: correlates the orientations over more than the significance's spacing.
DEFAULT_COARSE_LOG10_NFA = -3.0

#: The coarse scale's own gradient floor (times its median gradient magnitude)
#: and bridge (coarse px), looser than the fine scale's 1.3 and 4: its lines
#: are candidates that the full-size significance test decides on, so it can
#: afford to grow them generously. A faint edge's coarse region still breaks
#: at gaps of a few coarse pixels (6 = 12 full px) and at pixels near the
#: noise; on the tuning seeds raw recall was flat for floors 1.0-1.2 and
#: bridges 5-7 (docs/benchmarks.md, "The detector's coarse pass").
DEFAULT_COARSE_FLOOR_FACTOR = 1.1
DEFAULT_COARSE_BRIDGE = 6

# A coarse line is an edge the fine scale found when more than _MAX_FOUND of
# its length runs within _FOUND_REACH px (the scoring's tolerance) of the
# pixels of significant fine lines (see `coarse_regions`' ``found``).
_MAX_FOUND = 0.8
_FOUND_REACH = 2
# A coarse line is cut where no sample of the full-size gradient beside it
# agrees with it over more than _RUN_GAP px (`_aligned_runs`). On noise,
# three samples disagree together with probability (7/8)^3 = 0.67, so a gap
# of 16 is unlikely there (0.67^16 = 0.002 per position); such gaps mark
# where the line has left its edge, into shading (whose gradient turns all
# one way) or across another part. The longer lines of the looser coarse
# growth ran on there: on the tuning seeds, high-noise rules F1 0.883 ->
# 0.897 (mean of its scenes), raw recall of the faint families within 0.006.
_RUN_GAP = 16.0

# The detector's parameters the coarse pass shares (its floor and bridge are its own).
_COARSE_PARAMETERS = (
    "n_sectors", "rotation", "min_region_pixels", "two_schemes", "ridges", "bridge_factor", "weighted_fit",
    "end_extension", "split_rms",
)
# The full-size pixels each coarse pixel stands for: pyrDown centres coarse
# pixel i on full pixel 2 i, so it reaches from 2 i - 1 to 2 i + 1.
_SPREAD = np.array([(dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1)])


def edge_snr(gradient: Gradient, gradient_noise: float) -> float:
    """The gradient magnitude of the strong edges' rank over the gradient's noise (every fourth pixel and row).

    How far the scene's strong edges stand above the noise at the fine
    scale: high when the fine scale is enough, low when the noise, a low
    contrast or blur brings the edges near the noise. The rank is the 99th
    percentile in images up to 512x512 pixels. In larger ones the top share
    shrinks with the side (:data:`_STRONG_EDGE_SIDE`): a view's edges grow in
    pixels with its side, the image with its square, so a fixed percentile of
    a view seen at four times the resolution reads the texture between its
    edges, and the scene seems faint.
    """
    side = math.sqrt(gradient.magnitude.size)
    fraction = 1.0 - 0.01 * min(1.0, _STRONG_EDGE_SIDE / side)
    return magnitude_rank(gradient, fraction) / max(float(gradient_noise), 1e-12)


def coarse_regions(
    grey: np.ndarray,
    taken: np.ndarray,
    found: np.ndarray,
    gradient: Gradient,
    parameters: dict[str, Any],
    *,
    band: float | None = None,
    max_log10_nfa: float | None = None,
) -> tuple[ActivePixels, np.ndarray, int, LineFit, tuple[np.ndarray, ...]]:
    """The full-size regions of the coarse scale's lines on the pixels the fine regions leave free.

    Parameters
    ----------
    grey : (H, W) float32
        The image the fine scale saw.
    taken : (H, W) bool
        The pixels of the fine regions (a pixel belongs to one region).
    found : (H, W) bool
        The pixels of the fine regions whose lines are significant: a coarse
        line that runs along them for more than :data:`_MAX_FOUND` of its
        length is an edge the fine scale found, and is left out (two lines
        of one edge would mislead what reads the drawing, such as a tracker).
    gradient : Gradient
        The full image's gradient.
    parameters : dict
        The detector's checked parameters; the coarse pass uses the same,
        with its own automatic floor.
    band, max_log10_nfa
        See :data:`DEFAULT_COARSE_BAND`, :data:`DEFAULT_COARSE_LOG10_NFA`.

    Returns
    -------
    pixels, labels, n, fit, values
        The new regions' pixels (raster order), their ids 1..n, n, their
        fit, and ``gradient_at`` of the pixels.
    """
    from hephaestos.vision.detector import detect_lines  # the detector calls this module

    band = DEFAULT_COARSE_BAND if band is None else band
    max_log10_nfa = DEFAULT_COARSE_LOG10_NFA if max_log10_nfa is None else max_log10_nfa
    options = {k: parameters[k] for k in _COARSE_PARAMETERS}
    coarse = detect_lines(
        cv2.pyrDown(grey), attributes=False, coarse=False, bars=False, floor_factor=DEFAULT_COARSE_FLOOR_FACTOR,
        bridge=DEFAULT_COARSE_BRIDGE, ends=False, **options,  # the half-size lines as they were: no ends walk
    )
    endpoints = coarse.endpoints * 2.0
    pixels, labels, n, source = _band_pixels(
        coarse.labels, endpoints, taken, gradient, band, parameters["min_region_pixels"]
    )
    values = gradient_at(grey, pixels.x, pixels.y)
    weights = np.square(values[3], dtype=np.float64) if parameters["weighted_fit"] else None
    fit = fit_region_pixels(
        pixels, labels, n, gradient, weights=weights, extend=parameters["end_extension"], pixel_gradient=values[1:3]
    )
    across = np.tile([-band - 0.5, band + 0.5], (n, 1))
    counting = {"n_sectors": parameters["n_sectors"], "spacing": parameters["nfa_spacing"]}
    fit, log10_nfa = _better_line(
        gradient, across, counting, fit, _on_coarse_lines(fit, coarse, source, pixels, labels, weights),
    )
    # Only lines significant as a whole are cut at their gaps: the cut is for lines that ran on
    # beyond their edge, and sampling every candidate along its length would cost more time.
    pixels, labels, n, fit, values = _subset(pixels, labels, fit, values, log10_nfa < max_log10_nfa)
    weights = np.square(values[3], dtype=np.float64) if parameters["weighted_fit"] else None
    labels, fit = _cut_at_gaps(fit, pixels, labels, weights, gradient, parameters, _RUN_GAP)
    across = np.tile([-band - 0.5, band + 0.5], (len(fit.n_pixels), 1))
    significance = line_significance(gradient, fit.endpoints, across, **counting)
    keep = significance["log10_nfa"] < max_log10_nfa
    keep[keep] = _share_along(fit.endpoints[keep], found) <= _MAX_FOUND
    return _subset(pixels, labels, fit, values, keep)


def _better_line(
    gradient: Gradient, across: np.ndarray, options: dict[str, Any], fit: LineFit, coarse_fit: LineFit,
) -> tuple[LineFit, np.ndarray]:
    """Per region, the more significant of its two lines (a tie keeps the coarse line), and its log10 NFA.

    The two candidates: the coarse line at full size (`_on_coarse_lines`),
    and the line fitted to the region's full-size pixels, reaching as far as
    the coarse line. The coarse region follows the whole edge, but its line
    can tilt by a coarse pixel over its length, off the edge at one end; the
    full-size pixels are only the free ridge pixels of the band, often a
    tenth of the length in a few runs, and a line through them can tilt
    too. The same a-contrario count over the same band decides which one
    lies along more of the edge (tuning seeds, before the cut at gaps, raw
    recall of low-contrast: 0.726 with the coarse line alone, 0.732 with the full-size fit
    stretched alone, 0.731 with the choice, which also keeps single faint
    edges like that of `tests/vision/test_coarse.py` that either loses
    alone in some noise draws).
    """
    stretched = _stretched(fit, coarse_fit.endpoints)
    first = line_significance(gradient, coarse_fit.endpoints, across, **options)
    second = line_significance(gradient, stretched.endpoints, across, **options)
    pick = second["log10_nfa"] < first["log10_nfa"]
    return LineFit(**{
        name: np.where(
            pick.reshape((-1,) + (1,) * (getattr(fit, name).ndim - 1)), getattr(stretched, name),
            getattr(coarse_fit, name),
        )
        for name in LineFit.__dataclass_fields__
    }), np.minimum(first["log10_nfa"], second["log10_nfa"])


def _aligned_runs(
    endpoints: np.ndarray, gradient: Gradient, n_sectors: int, gap: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The runs along each line where the gradient agrees with it, cut at gaps longer than ``gap`` px.

    Sampled every pixel along the line, at -1, 0 and 1 px across it (the
    nearest pixel); a sample agrees when one of the three gradients points
    within half a sector of the line's normal, the darker side on its right.
    Returns (m,) the line (0-based) of each run and its first and last
    sample's position along the line (px from endpoint 1), ordered by line
    and position.
    """
    length, unit, right = segment_frames(endpoints)
    owner, t, _ = _samples_along(length)
    t = np.minimum(t, length[owner])
    steps = np.array([-1.0, 0.0, 1.0])
    index = pixels_across(endpoints, unit, right, owner, t, steps, gradient.gx.shape)
    agrees = gradient_agrees(gradient, index.ravel(), right[np.repeat(owner, len(steps))], n_sectors)
    agrees = agrees.reshape(index.shape).any(axis=1)
    owner, t = owner[agrees], t[agrees]
    if len(owner) == 0:
        return owner, t, t
    first = np.flatnonzero(np.r_[True, (owner[1:] != owner[:-1]) | (np.diff(t) > gap)])
    last = np.r_[first[1:] - 1, len(owner) - 1]
    return owner[first], t[first], t[last]


def pixels_across(lines: np.ndarray, unit: np.ndarray, right: np.ndarray, owner: np.ndarray, t: np.ndarray,
                  steps: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(m, k) the flat index of the nearest pixel to each sample (line ``owner``, ``t`` px from its first
    endpoint) at each of ``steps`` px along the line's right-hand normal ``right``, clipped to the image."""
    height, width = shape
    x = (lines[owner, 0] + t * unit[owner, 0])[:, None] + steps[None, :] * right[owner, 0][:, None]
    y = (lines[owner, 1] + t * unit[owner, 1])[:, None] + steps[None, :] * right[owner, 1][:, None]
    col = np.clip(np.rint(x), 0, width - 1).astype(np.intp)
    row = np.clip(np.rint(y), 0, height - 1).astype(np.intp)
    return row * width + col


def gradient_agrees(gradient: Gradient, index: np.ndarray, right: np.ndarray, n_sectors: int) -> np.ndarray:
    """(m,) bool: the gradient at the pixels ``index`` (flat) points within half a sector of the normal ``right``
    turned round: the darker side lies on the line's right."""
    gx, gy = gradient.gx.ravel()[index], gradient.gy.ravel()[index]
    # -(gx, gy) points to the darker side, which lies along the right-hand normal.
    toward = -(gx * right[:, 0] + gy * right[:, 1])
    return toward > np.cos(np.pi / n_sectors) * np.hypot(gx, gy)


def _cut_at_gaps(
    fit: LineFit, pixels: ActivePixels, labels: np.ndarray, weights: np.ndarray | None, gradient: Gradient,
    parameters: dict[str, Any], gap: float,
) -> tuple[np.ndarray, LineFit]:
    """Each line cut into its aligned runs (`_aligned_runs`), as the new labels of the pixels and the runs' fit.

    A run reaches half a pixel and ``end_extension`` beyond its first and
    last agreeing sample, like a fitted line beyond its pixels; its region
    is its line's pixels within that reach (the others get label 0), and a
    run of fewer than ``min_region_pixels`` pixels is dropped. A run keeps
    its line's direction and uncertainties; ``n_pixels`` and ``fit_rms`` are
    counted on its own pixels.
    """
    line, lo, hi = _aligned_runs(fit.endpoints, gradient, parameters["n_sectors"], gap)
    extend = parameters["end_extension"]
    lo, hi = lo - 0.5 - extend, hi + 0.5 + extend
    start = fit.endpoints[:, :2]
    unit = segment_frames(fit.endpoints)[1]
    k = labels - 1
    along = (pixels.x - start[k, 0]) * unit[k, 0] + (pixels.y - start[k, 1]) * unit[k, 1]
    # A pixel's run: the last run of its line starting before it, if the pixel lies before its end.
    span = float(np.max(hi - lo, initial=0.0)) + np.max(np.abs(along), initial=0.0) + 1.0
    keys = line * span * 4 + lo
    run = np.searchsorted(keys, k * span * 4 + along, side="right") - 1
    if len(line):
        at = np.maximum(run, 0)
        valid = (run >= 0) & (line[at] == k) & (along <= hi[at])
    else:
        valid = np.zeros(len(k), bool)
    counts = np.bincount(run[valid], minlength=len(line))
    alive = counts >= parameters["min_region_pixels"]
    renumber = np.zeros(len(line) + 1, np.int64)
    renumber[1:][alive] = np.arange(1, int(alive.sum()) + 1)
    new_labels = np.where(valid, renumber[run + 1], 0)
    line, lo, hi = line[alive], lo[alive], hi[alive]
    endpoints = np.concatenate([start[line] + lo[:, None] * unit[line], start[line] + hi[:, None] * unit[line]], axis=1)
    on = new_labels > 0
    m = len(line)
    j = new_labels[on] - 1
    offset = (pixels.x[on] - endpoints[j, 0]) * unit[line][j, 1] - (pixels.y[on] - endpoints[j, 1]) * unit[line][j, 0]
    w = np.ones(len(j)) if weights is None else weights[on]
    return new_labels, dataclasses.replace(
        fit.take(line), endpoints=endpoints, n_pixels=counts[alive].astype(np.int64),
        fit_rms=np.sqrt(np.bincount(j, w * offset**2, m) / np.maximum(np.bincount(j, w, m), 1e-300)),
    )


def _stretched(fit: LineFit, endpoints: np.ndarray) -> LineFit:
    """The lines of ``fit`` reaching from and to the projections of ``endpoints`` onto them."""
    start = fit.endpoints[:, :2]
    unit = segment_frames(fit.endpoints)[1]
    t1 = ((endpoints[:, :2] - start) * unit).sum(1)
    t2 = ((endpoints[:, 2:] - start) * unit).sum(1)
    return dataclasses.replace(fit, endpoints=np.c_[start + t1[:, None] * unit, start + t2[:, None] * unit])


def _on_coarse_lines(fit: LineFit, coarse: Detection, source: np.ndarray, pixels: ActivePixels, labels: np.ndarray,
                     weights: np.ndarray | None) -> LineFit:
    """The full-size regions' fit with each line replaced by its coarse line ``source`` (0-based), scaled by 2
    (`hephaestos.vision.fit.fit_on_lines`)."""
    return fit_on_lines(fit, coarse.endpoints[source] * 2.0, pixels, labels, weights)


def _share_along(endpoints: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(k,) the share of each line's length that runs within the scoring's 2 px of a pixel of ``mask``."""
    if len(endpoints) == 0:
        return np.zeros(0)
    height, width = mask.shape
    reach = 2 * _FOUND_REACH + 1
    near = cv2.dilate(mask.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (reach, reach))) > 0
    owner, position, count = _samples_along(segment_frames(endpoints)[0])
    t = position / count[owner]
    col = np.clip(np.rint(endpoints[owner, 0] + t * (endpoints[owner, 2] - endpoints[owner, 0])), 0, width - 1)
    row = np.clip(np.rint(endpoints[owner, 1] + t * (endpoints[owner, 3] - endpoints[owner, 1])), 0, height - 1)
    return np.bincount(owner, near[row.astype(np.intp), col.astype(np.intp)], len(endpoints)) / count


def _samples_along(length: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples a pixel apart along lines of ``length``: each sample's line, its position (px, the first at
    0.5) and each line's number of samples (at least 1)."""
    count = np.maximum(np.ceil(length), 1).astype(np.int64)
    owner = np.repeat(np.arange(len(length)), count)
    return owner, np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count) + 0.5, count


def _band_pixels(
    coarse_labels: np.ndarray, endpoints: np.ndarray, taken: np.ndarray, gradient: Gradient, band: float,
    min_pixels: int,
) -> tuple[ActivePixels, np.ndarray, int, np.ndarray]:
    """Each coarse region's free full-size ridge pixels within ``band`` of its line; regions of too few dropped.

    Returns the pixels, their region ids 1..n, n, and the coarse line (0-based) of each region.
    """
    height, width = taken.shape
    rows, cols = np.nonzero(coarse_labels)
    owner = np.repeat(coarse_labels[rows, cols], len(_SPREAD))
    row = (2 * rows[:, None] + _SPREAD[:, 0]).ravel()
    col = (2 * cols[:, None] + _SPREAD[:, 1]).ravel()
    inside = (row >= 0) & (row < height) & (col >= 0) & (col < width)
    owner, index = owner[inside], (row * width + col)[inside]
    free = ~taken.ravel()[index]
    owner, index = owner[free], index[free]
    # One pixel, one region (the last coarse pixel to reach it), in raster order.
    image = np.zeros(height * width, np.int32)
    image[index] = owner
    marked = np.zeros(height * width, bool)  # flatnonzero is several times faster on a boolean image
    marked[index] = True
    index = np.flatnonzero(marked)
    owner = image[index]
    row, col = np.divmod(index, width)
    # Each line's frame once, then per pixel: the distance across it and the position along it.
    delta = endpoints[:, 2:] - endpoints[:, :2]
    length = np.maximum(np.hypot(delta[:, 0], delta[:, 1]), 1e-9)
    unit = delta / length[:, None]
    k = owner - 1
    rel_x, rel_y = col - endpoints[k, 0], row - endpoints[k, 1]
    across = np.abs(rel_x * unit[k, 1] - rel_y * unit[k, 0])
    along = rel_x * unit[k, 0] + rel_y * unit[k, 1]
    keep = (across <= band) & (along >= -1.0) & (along <= length[k] + 1.0)
    keep[keep] = _on_ridge(gradient, index[keep], width)
    counts = np.bincount(owner[keep], minlength=len(endpoints) + 1)
    alive = counts >= min_pixels
    alive[0] = False
    renumber = np.zeros(len(alive), np.int64)
    renumber[alive] = np.arange(1, int(alive.sum()) + 1)
    keep &= alive[owner]
    pixels = ActivePixels(
        index=index[keep], x=col[keep].astype(np.float64), y=row[keep].astype(np.float64), shape=taken.shape
    )
    return pixels, renumber[owner[keep]], int(alive.sum()), np.flatnonzero(alive) - 1


def _on_ridge(gradient: Gradient, index: np.ndarray, width: int) -> np.ndarray:
    """(m,) bool: the pixels (flat ``index``) whose magnitude is not below either neighbour's across the edge.

    The test of `hephaestos.vision._sectors.ridge_mask` (the gradient's
    direction rounded to one of four axes; outside the image a pixel is its
    own neighbour), made at the given pixels only.
    """
    magnitude = gradient.magnitude.ravel()
    gx, gy = gradient.gx.ravel()[index], gradient.gy.ravel()[index]
    # The nearest of the axes 0, 45, 90 and 135 degrees: tan(22.5 degrees) bounds each.
    tan = np.float32(np.tan(np.pi / 8))
    ax, ay = np.abs(gx), np.abs(gy)
    axis = np.where(ay <= tan * ax, 0, np.where(ax <= tan * ay, 2, np.where((gx > 0) == (gy > 0), 1, 3)))
    step_x, step_y = np.array([1, 1, 0, -1])[axis], np.array([0, 1, 1, 1])[axis]
    row, col = np.divmod(index, width)
    height = magnitude.size // width
    ahead = np.clip(row + step_y, 0, height - 1) * width + np.clip(col + step_x, 0, width - 1)
    behind = np.clip(row - step_y, 0, height - 1) * width + np.clip(col - step_x, 0, width - 1)
    here = magnitude[index]
    return (here >= magnitude[ahead]) & (here >= magnitude[behind])


def _subset(
    pixels: ActivePixels, labels: np.ndarray, fit: LineFit, values: tuple[np.ndarray, ...], keep: np.ndarray
) -> tuple[ActivePixels, np.ndarray, int, LineFit, tuple[np.ndarray, ...]]:
    """The regions of ``keep`` (by id - 1) alone, renumbered 1..n in their order."""
    renumber = np.zeros(len(keep) + 1, np.int64)
    renumber[1:][keep] = np.arange(1, int(keep.sum()) + 1)
    new = renumber[labels]
    on = new > 0
    kept = ActivePixels(index=pixels.index[on], x=pixels.x[on], y=pixels.y[on], shape=pixels.shape)
    return kept, new[on], int(keep.sum()), fit.take(keep), tuple(v[on] for v in values)


def found_edges(gradient: Gradient, pixels: ActivePixels, labels: np.ndarray, fit: LineFit,
                parameters: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The image's pixels the regions hold (``taken``) and those of the lines significant by themselves (``found``).

    The significance is counted on a 2 px wide rectangle (rough, for this
    choice only; the attributes measure it on each region's extent): where
    such a line runs, its edge was found, and a pass that adds lines leaves
    that edge alone.
    """
    taken = pixels.image(labels > 0, dtype=bool)
    significant = line_significance(
        gradient, fit.endpoints, np.tile([-1.0, 1.0], (len(fit.n_pixels), 1)), n_sectors=parameters["n_sectors"],
        spacing=parameters["nfa_spacing"],
    )["log10_nfa"] < 0
    return taken, pixels.image(np.r_[False, significant][labels], dtype=bool)


def add_coarse_regions(
    grey: np.ndarray,
    gradient: Gradient,
    pixels: ActivePixels,
    labels: np.ndarray,
    values: tuple[np.ndarray, ...],
    fit: LineFit,
    parameters: dict[str, Any],
) -> tuple[ActivePixels, np.ndarray, tuple[np.ndarray, ...], LineFit]:
    """The detector's step 5c: the coarse scale's new lines as regions after the fine ones, which keep their ids and fit."""
    if min(grey.shape) < 6:  # the half-size image would be below the detector's 3x3
        return pixels, labels, values, fit
    taken, found = found_edges(gradient, pixels, labels, fit, parameters)
    added, added_labels, n_added, added_fit, added_values = coarse_regions(grey, taken, found, gradient, parameters)
    if n_added == 0:
        return pixels, labels, values, fit
    n_fine = len(fit.n_pixels)
    pixels, labels, values = merge_regions((pixels, labels, values), (added, added_labels + n_fine, added_values))
    return pixels, labels, values, fit.join(added_fit)
