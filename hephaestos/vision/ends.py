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
real straight edges too), so the detector runs it where its coarse pass runs.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hephaestos.vision.gradient import Gradient

__all__ = ["DEFAULT_END_FRACTION", "DEFAULT_END_REACH", "extend_ends"]

#: An end moves out while the normal gradient stays at least this share of the
#: line's own mean: at a blurred corner, the corner point has half of it.
DEFAULT_END_FRACTION = 0.5
#: The farthest (px) an end moves, a bound only: the gradient stops it first.
#: Past a corner it falls within a few blur sigmas; across a gap of the
#: regions it carries on as far as the edge does (docs/benchmarks.md).
DEFAULT_END_REACH = 32


def extend_ends(
    gradient: Gradient, endpoints: np.ndarray, *, fraction: float = DEFAULT_END_FRACTION,
    reach: int = DEFAULT_END_REACH,
) -> np.ndarray:
    """(n, 4) ``endpoints`` with each end moved outward along its line while its edge's gradient lasts.

    The line's own strength is the mean, over samples 1 px apart along it, of
    the gradient's component along its normal toward its brighter side (on
    its left: the darker side is on the line's right); an end moves out a
    pixel at a time while that component at the next position, averaged over
    -1, 0 and +1 px across, is at least ``fraction`` of it, by at most
    ``reach`` px and not beyond the image. A line whose own mean is not positive stays.
    """
    if len(endpoints) == 0:
        return np.zeros((0, 4))
    return _extended(np.ascontiguousarray(endpoints, dtype=np.float64), gradient.gx, gradient.gy,
                     float(fraction), int(reach))


@njit(cache=True, nogil=True, error_model="numpy")
def _normal_at(gx, gy, x, y, rx, ry):
    """The gradient's component along -(rx, ry), toward the brighter side, averaged at -1, 0 and +1 px across."""
    height, width = gx.shape
    total = 0.0
    for k in range(-1, 2):
        # The nearest pixel (coordinates are at least -0.5 inside; clamped at the border).
        col = min(max(int(np.floor(x + k * rx + 0.5)), 0), width - 1)
        row = min(max(int(np.floor(y + k * ry + 0.5)), 0), height - 1)
        total -= gx[row, col] * rx + gy[row, col] * ry
    return total / 3.0


@njit(cache=True, nogil=True, error_model="numpy")
def _extended(endpoints, gx, gy, fraction, reach):
    """Compiled: a walk per end, stopped by the first weak sample (a loop, not a gather of every step)."""
    height, width = gx.shape
    out = endpoints.copy()
    for i in range(endpoints.shape[0]):
        x1, y1, x2, y2 = endpoints[i, 0], endpoints[i, 1], endpoints[i, 2], endpoints[i, 3]
        length = np.hypot(x2 - x1, y2 - y1)
        if length <= 0:
            continue
        ux, uy = (x2 - x1) / length, (y2 - y1) / length
        rx, ry = -uy, ux  # the right-hand normal (y down): toward the darker side
        count = max(int(length), 1)
        own = 0.0
        for m in range(count):
            t = (m + 0.5) * length / count
            own += _normal_at(gx, gy, x1 + t * ux, y1 + t * uy, rx, ry)
        own /= count
        if own <= 0:
            continue
        floor = fraction * own
        for end in range(2):
            sign = -1.0 if end == 0 else 1.0
            x, y = (x1, y1) if end == 0 else (x2, y2)
            moved = 0
            for step in range(1, reach + 1):
                px, py = x + sign * step * ux, y + sign * step * uy
                if px < -0.5 or py < -0.5 or px > width - 0.5 or py > height - 0.5:
                    break
                if _normal_at(gx, gy, px, py, rx, ry) < floor:
                    break
                moved = step
            out[i, 2 * end] = x + sign * moved * ux
            out[i, 2 * end + 1] = y + sign * moved * uy
    return out
