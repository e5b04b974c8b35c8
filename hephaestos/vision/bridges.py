"""Two pieces of one edge joined across the gap between them: the stretch a texture turns away.

A line-support region holds the ridge pixels whose gradient direction lies in
one sector. A texture's own gradient adds to an edge's: where the two are
alike in size, the sum turns out of the edge's sector and the region ends,
and the edge is found as pieces with gaps between them. Traced on the tuning
scenes of the clutter family (rust of standard deviation 8 at scales of 6 and
20 px, docs/benchmarks.md, "Pieces of one edge bridged"), most of the missed
truth length lay between two pieces of one edge, or beyond the last one; in
those gaps the strongest gradient beside the edge was turned more than the
22.5 degrees of a sector from its normal for half the length, while its
component along the normal still stood well above the noise.

That component is what the bridge tests. Two lines are pieces of one edge
when their directions, and the direction from the end of one to the start of
the next, agree within :data:`DEFAULT_BRIDGE_ANGLE` (so the polarity too:
a line's darker side is on its right), with the next one ahead by at most
:data:`DEFAULT_BRIDGE_GAP`. The mean of the gradient's component toward the
brighter side, along the gap (1 px apart, each the mean over -1, 0 and +1 px
across, as the ends' walk reads it), is a z-score under the noise
(samples the significance's spacing apart taken as independent, as the thin
bars' test takes them); the bridge is made when it is significant a
contrario: the number of tests (one per line: its nearest next piece) times
the noise's chance of that z-score or more, below 1, so that on noise alone
fewer than one bridge per image is expected. One of the two pieces must be significant by itself (the
line significance's count on a 2 px wide rectangle, log10 NFA < 0, as the
coarse pass counts found edges): pieces of texture are short and not, and
two of them joined are the crowd of noise longer.

Each piece is carried halfway across the gap along its own direction: the
lines keep their regions, ids and fits, and the attributes measure them with
their new ends.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hephaestos.vision.gradient import Gradient, normal_gradient_at
from hephaestos.vision.significance import line_significance, z_one_in

__all__ = ["DEFAULT_BRIDGE_ANGLE", "DEFAULT_BRIDGE_GAP", "bridge_gaps"]

#: The farthest (px) the next piece of an edge may start ahead of a line's end:
#: twice the ends' walk's reach, so that each piece carries at most that far.
DEFAULT_BRIDGE_GAP = 64.0
#: The two pieces' directions, and the gap's, agree within this (degrees): the
#: matching tolerance of issue 2. Across, the next piece's start lies within
#: 1.5 px of the line (the coarse pass's band), or within this angle seen from its end.
DEFAULT_BRIDGE_ANGLE = 7.5
_ACROSS = 1.5


def bridge_gaps(
    gradient: Gradient,
    endpoints: np.ndarray,
    gradient_noise: float,
    *,
    spacing: float = 2.0,
    n_sectors: int = 8,
    max_gap: float = DEFAULT_BRIDGE_GAP,
    max_angle_deg: float = DEFAULT_BRIDGE_ANGLE,
    tests: int | None = None,
) -> np.ndarray:
    """(n, 4) ``endpoints`` with each gap between two pieces of one edge closed, each piece carried halfway.

    Parameters
    ----------
    gradient : Gradient
        The gradient the lines were found in.
    endpoints : (n, 4) ndarray
        ``x1, y1, x2, y2`` per line, the darker side on the right walking from 1 to 2.
    gradient_noise : float
        Standard deviation of one gradient component that the image's noise causes
        (`hephaestos.vision.noise.NoiseLevel.gradient`).
    spacing : float
        Spacing (px) at which the gradient's samples count as independent (the significance's).
    n_sectors : int
        The detector's sectors, for the pieces' own significance.
    max_gap, max_angle_deg : float
        See :data:`DEFAULT_BRIDGE_GAP` and :data:`DEFAULT_BRIDGE_ANGLE`.
    tests : int, optional
        The number of tests the count of false alarms is made for (default: one per line).

    Returns
    -------
    (n, 4) ndarray of float64
        A line's second end moves forward and its partner's first end back, each
        by half the gap; every other end stays.
    """
    endpoints = np.ascontiguousarray(endpoints, dtype=np.float64).reshape(-1, 4)
    out = endpoints.copy()
    if len(endpoints) < 2:
        return out
    first, second, gap, z = bridge_candidates(gradient, endpoints, gradient_noise, spacing=spacing,
                                              max_gap=max_gap, max_angle_deg=max_angle_deg)
    # A contrario: one test per line (its nearest next piece), times the noise's one-sided tail of z, below 1.
    keep = z >= z_one_in(len(endpoints) if tests is None else tests)
    first, second, gap = first[keep], second[keep], gap[keep]
    if len(first) == 0:
        return out
    pieces = np.concatenate([first, second])
    nfa = line_significance(gradient, endpoints[pieces], np.tile([-1.0, 1.0], (len(pieces), 1)),
                            n_sectors=n_sectors, spacing=spacing)["log10_nfa"]
    keep = np.minimum(nfa[: len(first)], nfa[len(first):]) < 0
    first, second, gap = first[keep], second[keep], gap[keep]
    d = endpoints[:, 2:] - endpoints[:, :2]
    unit = d / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)[:, None]
    out[first, 2:] += 0.5 * gap[:, None] * unit[first]
    out[second, :2] -= 0.5 * gap[:, None] * unit[second]
    return out


def bridge_candidates(
    gradient: Gradient, endpoints: np.ndarray, gradient_noise: float, *, spacing: float = 2.0,
    max_gap: float = DEFAULT_BRIDGE_GAP, max_angle_deg: float = DEFAULT_BRIDGE_ANGLE,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Each line's nearest next piece of its edge: ``first``, ``second`` (line rows), the gap (px) and its z-score.

    The z-score is the gap's mean normal gradient (toward the brighter side)
    times ``sqrt(gap / spacing)`` over ``gradient_noise``.
    """
    endpoints = np.ascontiguousarray(endpoints, dtype=np.float64).reshape(-1, 4)
    partner, gap = _partners(endpoints, math.radians(max_angle_deg), float(max_gap))
    first = np.flatnonzero(partner >= 0)
    z = _gap_z(endpoints, first, partner[first], gap[first], gradient.gx, gradient.gy, float(spacing),
               float(gradient_noise))
    return first, partner[first], gap[first], z


@njit(cache=True, nogil=True, error_model="numpy")
def _partners(endpoints, tol, max_gap):
    """Compiled: per line the nearest line ahead on its edge (-1: none) and the gap along it.

    A line's candidates are the lines within +-tol of its direction whose
    start lies within reach of its end: the starts are binned in square cells
    of that reach (:func:`_start_grid`), each cell's lines in the order of
    their directions, so a line looks at the few cells about its end and, in
    each, binary-searches the window of directions. The cost follows the
    lines, not their square.

    The directions' window is that of the directions sorted and laid out
    three times (-2 pi, 0, +2 pi, so that no window wraps): copy ``k`` of
    line ``j`` is a candidate when ``angle[j] + (k - 1) 2 pi`` lies within
    ``angle[i] -+ tol``. Of the candidates at the least gap the last in that
    layout's order (copy, then rank of direction) is taken.
    """
    n = endpoints.shape[0]
    length = np.empty(n)
    unit = np.zeros((n, 2))
    angle = np.empty(n)
    for i in range(n):
        dx, dy = endpoints[i, 2] - endpoints[i, 0], endpoints[i, 3] - endpoints[i, 1]
        length[i] = math.hypot(dx, dy)
        if length[i] > 0:
            unit[i, 0], unit[i, 1] = dx / length[i], dy / length[i]
        angle[i] = math.atan2(dy, dx)
    order = np.argsort(angle)
    rank = np.empty(n, np.int64)
    for m in range(n):
        rank[order[m]] = m
    slope = math.tan(tol)
    # A candidate's start lies within `reach` of the end: ahead by at most max_gap, across by at most `allowed`.
    across = max(_ACROSS, max_gap * slope)
    x0, y0, cell, nx, ny, finite, cell_start, binned, binned_angle = _start_grid(
        endpoints, angle, order, math.hypot(max_gap, across) + 1.0)
    partner = np.full(n, -1, np.int64)
    gaps = np.zeros(n)
    for i in range(n):
        if length[i] <= 0:
            continue
        ex, ey, ux, uy = endpoints[i, 2], endpoints[i, 3], unit[i, 0], unit[i, 1]
        lowest, highest = angle[i] - tol, angle[i] + tol
        best, best_gap, best_key = -1, max_gap, -1
        cx0, cx1, cy0, cy1 = 0, 0, 0, 0
        if finite:
            # The cells under the box of the rectangle ahead (0 .. max_gap along, -+ across), 1 px wider.
            ax, ay = abs(uy) * across, abs(ux) * across
            left, right = ex + min(0.0, max_gap * ux) - ax - 1.0, ex + max(0.0, max_gap * ux) + ax + 1.0
            top, bottom = ey + min(0.0, max_gap * uy) - ay - 1.0, ey + max(0.0, max_gap * uy) + ay + 1.0
            cx0 = max(int(math.floor(max((left - x0) / cell, -1.0))), 0)
            cx1 = min(int(math.floor(min((right - x0) / cell, nx))), nx - 1)
            cy0 = max(int(math.floor(max((top - y0) / cell, -1.0))), 0)
            cy1 = min(int(math.floor(min((bottom - y0) / cell, ny))), ny - 1)
        for k in range(3):
            shift = (k - 1) * 2.0 * math.pi
            # The window with a margin (the directions lie in -pi .. pi); each candidate is then
            # tested as the layout tests it.
            below, above = lowest - shift - 1e-9, highest - shift + 1e-9
            if above < -4.0 or below > 4.0:
                continue
            for cy in range(cy0, cy1 + 1):
                for cx in range(cx0, cx1 + 1):
                    c = cy * nx + cx
                    b, last = _window(binned_angle, cell_start[c], cell_start[c + 1], below, above)
                    for b in range(b, last):
                        j = binned[b]
                        ahead = angle[j] + shift
                        if ahead < lowest or ahead > highest:
                            continue
                        sx, sy = endpoints[j, 0] - ex, endpoints[j, 1] - ey
                        gap = sx * ux + sy * uy
                        if gap <= 0.5 or gap > best_gap:
                            continue
                        key = k * n + rank[j]
                        if gap == best_gap and key < best_key:
                            continue
                        allowed = max(_ACROSS, gap * slope)
                        if abs(sy * ux - sx * uy) > allowed or abs(sy * unit[j, 0] - sx * unit[j, 1]) > allowed:
                            continue
                        if j != i and length[j] > 0:
                            best, best_gap, best_key = j, gap, key
        if best >= 0:
            partner[i], gaps[i] = best, best_gap
    return partner, gaps


@njit(cache=True, nogil=True, error_model="numpy")
def _start_grid(endpoints, angle, order, reach):
    """Compiled: the lines binned by the cell of their start, in each cell in the order of their directions.

    Cells are squares of side ``reach``, doubled until there are at most
    about 4 n + 16 of them however far apart the starts lie; where the ends
    or the reach are not finite there is one cell of infinite side (every
    line a candidate by direction alone). Returns the grid's origin ``x0,
    y0``, its ``cell`` side, ``nx, ny``, whether it is ``finite``, and the
    bins: ``binned[cell_start[c]:cell_start[c + 1]]`` are the lines of cell
    ``c = cy nx + cx``, with their directions in ``binned_angle``.
    """
    n = endpoints.shape[0]
    x0, y0, x1, y1 = 0.0, 0.0, 0.0, 0.0
    if n > 0:
        x0, x1 = endpoints[:, 0].min(), endpoints[:, 0].max()
        y0, y1 = endpoints[:, 1].min(), endpoints[:, 1].max()
    cell = reach
    finite = np.isfinite(endpoints).all() and math.isfinite(reach) and x1 - x0 < 1e15 and y1 - y0 < 1e15
    if not finite:
        cell = np.inf
    else:
        while (math.floor((x1 - x0) / cell) + 1.0) * (math.floor((y1 - y0) / cell) + 1.0) > 4.0 * n + 16.0:
            cell *= 2.0
    nx = int(math.floor((x1 - x0) / cell)) + 1 if finite else 1
    ny = int(math.floor((y1 - y0) / cell)) + 1 if finite else 1
    of_cell = np.zeros(n, np.int64)
    if finite:
        for i in range(n):
            cx = min(int(math.floor((endpoints[i, 0] - x0) / cell)), nx - 1)
            cy = min(int(math.floor((endpoints[i, 1] - y0) / cell)), ny - 1)
            of_cell[i] = cy * nx + cx
    # A counting sort of `order` by cell keeps each cell's lines in the order of their directions.
    cell_start = np.zeros(nx * ny + 1, np.int64)
    for i in range(n):
        cell_start[of_cell[i] + 1] += 1
    for c in range(nx * ny):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    binned = np.empty(n, np.int64)
    binned_angle = np.empty(n)
    for m in range(n):
        j = order[m]
        c = of_cell[j]
        binned[fill[c]] = j
        binned_angle[fill[c]] = angle[j]
        fill[c] += 1
    return x0, y0, cell, nx, ny, finite, cell_start, binned, binned_angle


@njit(cache=True, nogil=True, error_model="numpy")
def _gap_z(endpoints, first, second, gaps, gx, gy, spacing, noise):
    """Compiled: per pair the z-score of the mean normal gradient from the end of ``first`` to the start of ``second``.

    Sampled 1 px apart along the straight way between them (at least one
    sample), each across that way's own direction; ``gaps`` (px along
    ``first``) counts the independent samples.
    """
    zs = np.zeros(first.shape[0])
    for p in range(first.shape[0]):
        i, j = first[p], second[p]
        ex, ey = endpoints[i, 2], endpoints[i, 3]
        bx, by = endpoints[j, 0] - ex, endpoints[j, 1] - ey
        span = math.hypot(bx, by)
        bux, buy = bx / span, by / span
        count = max(int(span), 1)
        total = 0.0
        for m in range(count):
            t = (m + 0.5) * span / count
            total += normal_gradient_at(gx, gy, ex + t * bux, ey + t * buy, -buy, bux)
        zs[p] = total / count * math.sqrt(gaps[p] / spacing) / noise
    return zs


@njit(cache=True, nogil=True, inline="always")
def _window(values, begin, end, below, above):
    """``begin + searchsorted(values[begin:end], below)`` and the same of ``above`` (side right), without a view."""
    lo, hi = begin, end
    while lo < hi:
        mid = (lo + hi) >> 1
        if values[mid] < below:
            lo = mid + 1
        else:
            hi = mid
    first = lo
    hi = end
    while lo < hi:
        mid = (lo + hi) >> 1
        if values[mid] <= above:
            lo = mid + 1
        else:
            hi = mid
    return first, lo
