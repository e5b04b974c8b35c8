"""A line's ends carried out to where its edge's gradient fades: the ends blur takes off.

A region of gradient pixels stops where the gradient's direction leaves the
line's sector or its magnitude falls below the floor. On a faint or blurred
scene both happen before the edge ends: at a corner the blurred gradient
turns toward the other edge's over a few blur sigmas, and along a faint edge
noise drops runs of pixels below the floor, so that one edge is found as
pieces with gaps between them. Traced on the tuning scenes of the blur family
(docs/benchmarks.md, "Line ends on faint scenes"), most of the missed truth
length lay there: beside a line along the edge that stopped short of it.

The edge itself says how far it goes: the gradient's component along the
line's normal. A blurred half-plane cut off by a straight corner has, at the
corner point itself, half the gradient it has along the edge's middle, and
beyond it the gradient falls off within the blur. So each end is moved
outward a pixel at a time while that component there (the mean over -1, 0
and +1 px across) stays at least half the line's own mean: the line's own
strength sets the threshold, and the reach follows the image's blur and the
edge's gaps without measuring either. No other floor: the detector's
gradient floor as a second bound held back the faint edges the walk is for.

On clear scenes the walk follows texture edges as well as a part's (they are
real straight edges too), and there the detector asks for it at less cost
(docs/benchmarks.md, "The ends' first walk at 5 %"): the line's own mean
from :data:`CLEAR_STRENGTH_SAMPLES` samples spread along it (the edge
stands well above the noise, so a few samples set half its strength as
well as one a pixel; the mean over every pixel was most of the walk's
reads), and only the ends of lines at least :data:`CLEAR_MIN_LENGTH` long
(half the reach: the shorter lines, about two fifths of a scene's, held a
tenth of the recall the walk gained, and its reads are per line and end).

Given the image's noise, a second, longer walk follows: along a faint edge
(contrast near the noise) single samples fall below half the line's mean
every few pixels, and the first of them stopped the walk above, so that
stretches of 40 px and more of an edge held no line at all. The long walk
sums the normal gradient less that floor a pixel at a time and puts the end
where the sum is largest (Page's change point: beyond the edge's end the sum
only falls), stopping when it has fallen :data:`DEFAULT_LONG_GAP` px worth of
the floor below its best. A step counts only where the line lies on its
edge's crest (the normal gradient at the line no less than
:data:`_CREST` px to either side), so that a line beside a blurred edge does
not run along it. Three bounds keep it to the line's own edge:

- its reach: no farther than where the line's own direction, good to its
  fit's ``sigma_slope``, could stray 1 px (:data:`_DRIFT`) from it;
- the stretch's mean normal gradient is significant under the noise, a
  z-score as `hephaestos.vision.bridges` makes it (samples the
  significance's spacing apart taken as independent), one test per end;
- and its gradient directions agree with the line a contrario (the
  significance's count on a 2 px wide rectangle), for one test per end and
  per length the walk looked at (a sample spacing apart): a texture's or
  shading's gradient is strong but turned every way, and a noise line is
  not made significant by choosing its best continuation.

On clear scenes the long walk runs too (since session 15), for the lines of
:data:`CLEAR_MIN_LENGTH` or more, reading the gradient every
:data:`CLEAR_LONG_STRIDE` px and giving up after :data:`CLEAR_LONG_GAP` px
worth of the floor: under the clutter family's rust, as along a faint edge,
single samples fall below half the line's mean every few pixels, and the
first walk stopped at them (docs/benchmarks.md, "Bars and long walks on
clear scenes").
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hephaestos.vision.gradient import Gradient, normal_gradient_at, normal_gradient_px
from hephaestos.vision.significance import line_significance, log10_binomial_tail, z_one_in

__all__ = [
    "CLEAR_LONG_GAP", "CLEAR_LONG_STRIDE", "CLEAR_MIN_LENGTH", "CLEAR_STRENGTH_SAMPLES", "DEFAULT_END_FRACTION",
    "DEFAULT_END_REACH", "DEFAULT_LONG_GAP", "DEFAULT_LONG_REACH", "extend_ends",
]

#: An end moves out while the normal gradient stays at least this share of the
#: line's own mean: at a blurred corner, the corner point has half of it.
DEFAULT_END_FRACTION = 0.5
#: The farthest (px) an end moves, a bound only: the gradient stops it first.
#: Past a corner it falls within a few blur sigmas; across a gap of the
#: regions it carries on as far as the edge does (docs/benchmarks.md).
DEFAULT_END_REACH = 32
#: The long walk's bound (px; the drift bound and the gradient stop it first)
#: and the fall of its sum, in px worth of the floor, at which it gives up:
#: an edge may fade for that long and carry on (docs/benchmarks.md, "Faint
#: edges followed past their weak samples").
DEFAULT_LONG_REACH = 512
DEFAULT_LONG_GAP = 32.0
#: On clear scenes (the detector's step 5d there): the samples of a line's own
#: mean, and the least length (px) of a line whose ends walk (module notes).
CLEAR_STRENGTH_SAMPLES = 4
CLEAR_MIN_LENGTH = DEFAULT_END_REACH / 2
#: On clear scenes the long walk reads the gradient every this many pixels and
#: gives up after this many px worth of the floor (module notes): the edge
#: stands well above the noise, so that readings twice the significance's
#: spacing apart follow it, and a shorter fade says it has ended.
CLEAR_LONG_STRIDE = 4
CLEAR_LONG_GAP = 16.0
# How far (px) the line's direction may stray across over the long walk, and
# the offsets (px) across at which the crest test compares the normal gradient.
_DRIFT = 1.0
_CREST = 2.0


def extend_ends(
    gradient: Gradient, endpoints: np.ndarray, *, fraction: float = DEFAULT_END_FRACTION,
    reach: int = DEFAULT_END_REACH, gradient_noise: float | None = None, sigma_slope: np.ndarray | None = None,
    spacing: float = 2.0, n_sectors: int = 8, long_reach: int = DEFAULT_LONG_REACH, gap: float = DEFAULT_LONG_GAP,
    strength_samples: int | None = None, min_length: float = 0.0, long_stride: int = 1,
) -> np.ndarray:
    """(n, 4) ``endpoints`` with each end moved outward along its line while its edge's gradient lasts.

    The line's own strength is the mean, over samples 1 px apart along it, of
    the gradient's component along its normal toward its brighter side (on
    its left: the darker side is on the line's right); an end moves out a
    pixel at a time while that component at the next position, averaged over
    -1, 0 and +1 px across, is at least ``fraction`` of it, by at most
    ``reach`` px and not beyond the image. A line whose own mean is not positive stays.

    Given ``gradient_noise`` (`hephaestos.vision.noise.NoiseLevel.gradient`),
    each end moves as far as the longer of that walk and the long walk of the
    module notes (by at most ``long_reach`` px, giving up after ``gap`` px
    worth of the floor), whose stretch must be significant; ``sigma_slope``
    (the fit's, per line) bounds its reach, ``spacing`` and ``n_sectors`` are
    the significance's.

    ``strength_samples`` (default: one a pixel) takes the line's own mean
    from at most that many samples evenly spread along it; neither walk moves
    the ends of lines shorter than ``min_length`` (px). ``long_stride`` (px,
    default 1) is the long walk's step: it reads the gradient every that many
    pixels and counts each reading for that many.
    """
    if len(endpoints) == 0:
        return np.zeros((0, 4))
    endpoints = np.ascontiguousarray(endpoints, dtype=np.float64)
    length = np.hypot(endpoints[:, 2] - endpoints[:, 0], endpoints[:, 3] - endpoints[:, 1])
    if gradient_noise is None:
        reaches, noise, z_min = np.zeros(len(endpoints), np.int64), 1.0, math.inf
    else:
        reaches = np.full(len(endpoints), int(long_reach), np.int64)
        if sigma_slope is not None:
            sigma = np.asarray(sigma_slope, np.float64)
            # From the line's centre, t px out its direction strays t sigma: _DRIFT at _DRIFT / sigma.
            room = np.where(sigma > 0, _DRIFT / np.maximum(sigma, 1e-12) - 0.5 * length,
                            np.where(sigma == 0, long_reach, 0))
            reaches = np.clip(np.nan_to_num(room, nan=0.0), 0, long_reach).astype(np.int64)
        noise, z_min = float(gradient_noise), z_one_in(2 * len(endpoints))
    walks = length >= min_length
    first_reach = np.where(walks, int(reach), 0).astype(np.int64)
    reaches = np.where(walks, reaches, 0)
    samples = np.iinfo(np.int64).max if strength_samples is None else max(int(strength_samples), 1)
    moves = _extended(endpoints, gradient.gx, gradient.gy, float(fraction), first_reach, reaches, float(gap), noise,
                      float(spacing), z_min, samples, max(int(long_stride), 1))
    short, long, scanned = moves[:, :, 0], moves[:, :, 1], moves[:, :, 2]
    line, end = np.nonzero(long > short)
    if len(line):
        unit = (endpoints[:, 2:] - endpoints[:, :2]) / np.maximum(length, 1e-12)[:, None]
        # The long stretches' gradient directions a contrario, on 2 px wide rectangles oriented as their lines
        # (from the end nearer endpoint 1): one test per end and per length it looked at (a spacing apart).
        first = end == 0
        base = np.where(first[:, None], endpoints[line, :2], endpoints[line, 2:])
        sign = np.where(first, -1.0, 1.0)[:, None] * unit[line]
        near, far = base + short[line, end][:, None] * sign, base + long[line, end][:, None] * sign
        counts = line_significance(gradient, np.where(first[:, None], np.c_[far, near], np.c_[near, far]),
                                   np.tile([-1.0, 1.0], (len(line), 1)), n_sectors=n_sectors, spacing=spacing)
        tests = 2 * len(endpoints) * np.maximum(scanned[line, end] / spacing, 1.0)
        log10_nfa = np.log10(tests) + log10_binomial_tail(counts["nfa_samples"], counts["nfa_aligned"], 1.0 / n_sectors)
        refused = log10_nfa >= 0
        long[line[refused], end[refused]] = 0
    return _moved_out(endpoints, np.maximum(short, long))


@njit(cache=True, nogil=True, error_model="numpy")
def _moved_out(endpoints, moved):
    """Compiled: ``endpoints`` with end 1 of line i moved ``moved[i, 0]`` px back along it, end 2 ``moved[i, 1]`` on.

    One pass: the same sums as numpy's on (n, 2) slices, which cost more in
    their calls than in their arithmetic on a drawing's thousand lines.
    """
    out = endpoints.copy()
    for i in range(endpoints.shape[0]):
        dx, dy = endpoints[i, 2] - endpoints[i, 0], endpoints[i, 3] - endpoints[i, 1]
        length = max(np.hypot(dx, dy), 1e-12)
        ux, uy = dx / length, dy / length
        out[i, 0] -= moved[i, 0] * ux
        out[i, 1] -= moved[i, 0] * uy
        out[i, 2] += moved[i, 1] * ux
        out[i, 3] += moved[i, 1] * uy
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def _extended(endpoints, gx, gy, fraction, reach, long_reach, gap, noise, spacing, z_min, samples, stride):
    """Compiled: (n, 2, 3) per line and end (first, second) how far (px) the first walk and the long walk move it,
    and how far the long walk looked.

    The first walk (by at most ``reach[i]`` px) stops at the first weak
    sample (a loop, not a gather of every step); the long one is
    `_long_walk`, 0 when its stretch's z-score is below ``z_min``. The
    line's own mean takes one sample a pixel, at most ``samples``; a line
    that neither walk may move is not read at all.
    """
    height, width = gx.shape
    moves = np.zeros((endpoints.shape[0], 2, 3))
    for i in range(endpoints.shape[0]):
        x1, y1, x2, y2 = endpoints[i, 0], endpoints[i, 1], endpoints[i, 2], endpoints[i, 3]
        length = np.hypot(x2 - x1, y2 - y1)
        if length <= 0 or (reach[i] == 0 and long_reach[i] == 0):
            continue
        ux, uy = (x2 - x1) / length, (y2 - y1) / length
        rx, ry = -uy, ux  # the right-hand normal (y down): toward the darker side
        count = max(min(int(length), samples), 1)
        own = 0.0
        for m in range(count):
            t = (m + 0.5) * length / count
            own += normal_gradient_at(gx, gy, x1 + t * ux, y1 + t * uy, rx, ry)
        own /= count
        if own <= 0:
            continue
        floor = fraction * own
        for end in range(2):
            sign = -1.0 if end == 0 else 1.0
            x, y = (x1, y1) if end == 0 else (x2, y2)
            moved = 0
            for step in range(1, reach[i] + 1):
                px, py = x + sign * step * ux, y + sign * step * uy
                if px < -0.5 or py < -0.5 or px > width - 0.5 or py > height - 0.5:
                    break
                if normal_gradient_at(gx, gy, px, py, rx, ry) < floor:
                    break
                moved = step
            moves[i, end, 0] = moved
            if long_reach[i] > moved:
                moves[i, end, 1], moves[i, end, 2] = _long_walk(
                    gx, gy, x, y, sign * ux, sign * uy, rx, ry, floor, long_reach[i], gap, noise, spacing, z_min,
                    stride)
    return moves


@njit(cache=True, nogil=True, error_model="numpy")
def _long_walk(gx, gy, x, y, ux, uy, rx, ry, floor, reach, gap, noise, spacing, z_min, stride):
    """Compiled: how far (px) the long walk moves the end at (x, y) along (ux, uy), 0 when not significant, and
    how far it looked.

    Each step adds its normal gradient (0 off the edge's crest) less
    ``floor``; the end goes where the sum is largest. The stretch to there
    counts when its mean normal gradient times ``sqrt(steps / spacing)``
    over ``noise`` is at least ``z_min``.
    """
    height, width = gx.shape
    total, best, best_step, best_sum, looked = 0.0, 0.0, 0, 0.0, 0
    for step in range(stride, reach + 1, stride):
        px, py = x + step * ux, y + step * uy
        if px < -0.5 or py < -0.5 or px > width - 0.5 or py > height - 0.5:
            break
        looked = step
        value = normal_gradient_at(gx, gy, px, py, rx, ry) if _on_crest(gx, gy, px, py, rx, ry) else 0.0
        total += (value - floor) * stride
        if total > best:
            best, best_step, best_sum = total, step, total + floor * step
        elif best - total > gap * floor:
            break
    if best_step == 0 or best_sum / best_step * math.sqrt(best_step / spacing) / noise < z_min:
        return 0, looked
    return best_step, looked


@njit(cache=True, nogil=True, error_model="numpy")
def _on_crest(gx, gy, x, y, rx, ry):
    """Compiled: the normal gradient at the pixel nearest (x, y) is no less than at :data:`_CREST` px to either side."""
    here = normal_gradient_px(gx, gy, x, y, rx, ry)
    return (here >= normal_gradient_px(gx, gy, x - _CREST * rx, y - _CREST * ry, rx, ry)
            and here >= normal_gradient_px(gx, gy, x + _CREST * rx, y + _CREST * ry, rx, ry))
