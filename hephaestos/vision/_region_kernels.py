"""Compiled kernels of the line-support regions (seed 000, 6.5); `hephaestos.vision.regions` drives them.

Three passes, each a plain loop that numba compiles (``cache=True``: the
machine code is kept on disk beside this file, so only the first run on a
machine pays the compilation):

1. `scan`: one pass over the image. A pixel is *active* when its gradient
   magnitude is above the floor and (optionally) a maximum across the edge;
   it gets the sector of each partition scheme and a *seed* bit (magnitude
   above the bridge floor). The active pixels' flat indices are collected in
   raster order: typically an eighth of the image.
2. `label`: union-find over the active pixels only, both schemes in the same
   loop. Two pixels of one sector are joined when their offset is in that
   sector's offset table with a mask that admits the two seed bits (the
   tables are made by ``regions._offset_table``). Union by the smaller rank
   makes each region's root its first pixel in raster order, so the
   numbering needs no sort. Areas and extents along the sector's line
   direction are accumulated on the way.
3. `resolve`: Burns's vote between the two schemes, the small-region drop
   and the renumbering, over the active pixels.

Layout: the code and rank images have a blank border of ``pad`` pixels on
every side, wider than the longest offset, so that no offset needs a bounds
test. A pixel's code is ``sector_a | seed << 7 | sector_b << 8`` (uint16;
sectors 1..63, 0 for an inactive pixel).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.cpython.unsafe.numbers import trailing_zeros

# The in-row and previous-row neighbours (dy, dx) that a pixel may take as its
# predecessor, in the order of the tables' predecessor axis; entry 4 of that
# axis is "none".
BACKWARD = ((0, -1), (-1, -1), (-1, 0), (-1, 1))

# Row/column step to one of the two neighbours across an edge whose gradient
# lies on axis 0..3 (0, 45, 90, 135 degrees; y down); the other is opposite.
_AXIS_DY = np.array([0, 1, 1, 1], np.int64)
_AXIS_DX = np.array([1, 1, 0, -1], np.int64)


@njit(cache=True, nogil=True)
def scan(magnitude, orientation, floor, bridge_floor, ridges, half_scale, half_shift, halves, sector_a, sector_b, pad):
    """Active pixels, their codes and ranks (step 1).

    Parameters
    ----------
    magnitude, orientation : (H, W) float32
        The gradient.
    floor, bridge_floor : float32
        A pixel is active above ``floor``; a seed above ``bridge_floor``.
    ridges : bool
        Also require a maximum of the magnitude across the edge: the gradient
        direction rounded to 0, 45, 90 or 135 degrees (half-way cases to the
        even multiple, as OpenCV's rounding does), both neighbours along it
        not above the pixel (replicated border).
    half_scale, half_shift : float32
        ``orientation * half_scale + half_shift`` truncated, modulo
        ``halves``, is the pixel's half-sector (the sum is below ``2 halves``).
    sector_a, sector_b : (halves,) uint16
        Sector of each half-sector in the two schemes.
    pad : int
        Blank border of the code and rank images.

    Returns
    -------
    code : (H + 2 pad, W + 2 pad) uint16
        0 for inactive pixels.
    rank : (H + 2 pad, W + 2 pad) int32
        Position of each active pixel in ``rows`` (undefined elsewhere).
    rows, cols : (m,) int32
        Row and column of the active pixels, in raster order.

    Notes
    -----
    Each image row is tested in a loop without branches, which the compiler
    turns into vector code, and its active pixels are then gathered: a
    branch per pixel on the floor or ridge test, true for a random third of
    the pixels, cost more than the tests.
    """
    height, width = magnitude.shape
    code = np.zeros((height + 2 * pad, width + 2 * pad), np.uint16)
    rank = np.empty((height + 2 * pad, width + 2 * pad), np.int32)
    rows = np.empty(height * width, np.int32)
    cols = np.empty(height * width, np.int32)
    active = np.empty(width, np.bool_)
    m = 0
    for r in range(height):
        up = max(r - 1, 0)
        down = min(r + 1, height - 1)
        if ridges:
            here = magnitude[r]
            above = magnitude[up]
            below = magnitude[down]
            turn = orientation[r]
            active[0] = _on_ridge(magnitude, orientation, floor, r, 0)
            for c in range(1, width - 1):
                g = here[c]
                axis = np.int32(np.rint(turn[c] * np.float32(1.0 / 45.0))) & 3
                # Boolean algebra, not a choice of float maxima: the compiler vectorises only this form.
                on_0 = (g >= here[c + 1]) & (g >= here[c - 1]) & (axis == 0)
                on_1 = (g >= below[c + 1]) & (g >= above[c - 1]) & (axis == 1)
                on_2 = (g >= below[c]) & (g >= above[c]) & (axis == 2)
                on_3 = (g >= below[c - 1]) & (g >= above[c + 1]) & (axis == 3)
                active[c] = (g > floor) & (on_0 | on_1 | on_2 | on_3)
            active[width - 1] = _on_ridge(magnitude, orientation, floor, r, width - 1)
        else:
            here = magnitude[r]
            for c in range(width):
                active[c] = here[c] > floor
        start = m
        for c in range(width):
            cols[m] = c
            m += active[c]
        for k in range(start, m):
            c = cols[k]
            rows[k] = r
            half = np.int64(orientation[r, c] * half_scale + half_shift)
            if half >= halves:
                half -= halves
            value = sector_a[half] | (sector_b[half] << 8)
            if magnitude[r, c] > bridge_floor:
                value |= 128
            code[r + pad, c + pad] = value
            rank[r + pad, c + pad] = k
    return code, rank, rows[:m], cols[:m]


@njit(cache=True, nogil=True, inline="always")
def _on_ridge(magnitude, orientation, floor, r, c):
    """The floor and ridge test of `scan` for one pixel, with the replicated border."""
    height, width = magnitude.shape
    g = magnitude[r, c]
    axis = np.int32(np.rint(orientation[r, c] * np.float32(1.0 / 45.0))) & 3
    dy = _AXIS_DY[axis]
    dx = _AXIS_DX[axis]
    ahead = magnitude[min(max(r + dy, 0), height - 1), min(max(c + dx, 0), width - 1)]
    behind = magnitude[min(max(r - dy, 0), height - 1), min(max(c - dx, 0), width - 1)]
    return g > floor and g >= max(ahead, behind)


@njit(cache=True, nogil=True, inline="always")
def _find(parent, k):
    """Root of ``k``, halving the path on the way."""
    while parent[k] != k:
        parent[k] = parent[parent[k]]
        k = parent[k]
    return k


@njit(cache=True, nogil=True)
def label(code, rank, rows, cols, pad, n_schemes, n_sectors, reach, costs, window_rows, patterns, cos_line, sin_line):
    """Regions of each scheme over the active pixels (step 2).

    Parameters
    ----------
    code, rank, rows, cols
        From `scan`; ``pad`` is the border.
    n_schemes, n_sectors : int
        1 or 2 schemes (the sector of scheme ``s`` is byte ``s`` of the
        code) of ``n_sectors`` sectors.
    reach : int
        Largest ``|dx|`` of an offset: window rows are ``2 reach + 1`` bits.
    costs : (n_schemes * (n_sectors + 1) * 5 * 2 * 2,) int64
        Per scheme, sector, predecessor (`BACKWARD` index, 4 for none), seed
        bit of the pixel and of that predecessor (this order, flattened: a
        *case*): the work of the offsets the pixel must try (0: none).
    window_rows : (cases, R) int64
        The ``dy`` of the window rows that hold such offsets, -1 after the last.
    patterns : (cases, R, chunks, 2) uint64
        Per such row, the offsets ``dx + reach`` as bits, in 64-bit chunks:
        those that join a plain pixel (last index 0) and a seed (1).
    cos_line, sin_line : (n_schemes, n_sectors + 1) float64
        Line direction of each sector, for the region lengths.

    Returns
    -------
    labels : (n_schemes, m) int32
        Region 1..n_s of each pixel in each scheme, numbered in raster order
        of the regions' first pixels.
    n_regions : (n_schemes,) int64
        Number of regions per scheme.
    areas : (n_schemes, m + 1) int64
        Pixels per region (index 0 unused: 0).
    lengths : (n_schemes, m + 1) float64
        Extent along the line direction + 1 per region; -1 where no region.

    Notes
    -----
    The pixels of each scheme and sector are also kept as bit rows (plain
    and seeds apart), so that a window row is tested with a few word
    operations and only the pixels it admits are visited. A pixel whose
    backward neighbour ``e`` has its sector is already joined to it and,
    through it, to every pixel that neighbour's window admits; so it only
    tries what its window admits and the neighbour's does not (the tables
    for ``e``: on a chain of ridge pixels, the front of the window). The
    neighbour with the cheapest table is taken.

    Everything in the loops is indexed in whole flat arrays: an array view
    made per pixel costs numba two atomic reference counts, which took more
    time than the work.
    """
    padded_height, padded_width = code.shape
    flat_code = code.ravel()
    flat_rank = rank.ravel()
    back = np.array([-1, -padded_width - 1, -padded_width, -padded_width + 1], np.int64)
    m = rows.shape[0]
    chunks = patterns.shape[2]
    words = (padded_width + 63) // 64 + chunks
    plane = padded_height * words
    # Bit plane (scheme, sector, seed bit) starts at ((s (n + 1) + sector) 2 + seed) plane.
    bits = np.zeros(n_schemes * (n_sectors + 1) * 2 * plane, np.uint64)
    # Parents of scheme s at s m .. s m + m - 1 (a rank within the scheme plus s m).
    parent = np.empty(n_schemes * m, np.int32)
    for k in range(n_schemes * m):
        parent[k] = k
    one = np.uint64(1)
    for k in range(m):
        row0 = rows[k] + pad
        column = cols[k] + pad
        own = flat_code[row0 * padded_width + column]
        for s in range(n_schemes):
            at = ((s * (n_sectors + 1) + ((own >> (8 * s)) & 63)) * 2 + ((own >> 7) & 1)) * plane
            bits[at + row0 * words + (column >> 6)] |= one << np.uint64(column & 63)
    for k in range(m):
        row0 = rows[k] + pad
        column = cols[k] + pad
        pp = row0 * padded_width + column
        own = flat_code[pp]
        seed = (own >> 7) & 1
        left = column - reach
        word0 = left >> 6
        shift_lo = np.uint64(left & 63)
        shift_hi = np.uint64(64 - (left & 63))
        for s in range(n_schemes):
            sector = (own >> (8 * s)) & 63
            case0 = ((s * (n_sectors + 1) + sector) * 5) * 4
            best = case0 + 4 * 4 + seed * 2
            best_cost = costs[best]
            for e in range(4):
                other = flat_code[pp + back[e]]
                if (other >> (8 * s)) & 63 == sector:
                    case = case0 + e * 4 + seed * 2 + ((other >> 7) & 1)
                    if costs[case] < best_cost:
                        best, best_cost = case, costs[case]
            if best_cost == 0:
                continue
            base = s * m
            plain = ((s * (n_sectors + 1) + sector) * 2) * plane
            seeds = plain + plane
            # Only this loop joins k now, so its root changes only here: find it once.
            a = _find(parent, base + k)
            for i in range(window_rows.shape[1]):
                dy = window_rows[best, i]
                if dy < 0:
                    break
                row = row0 + dy
                for chunk in range(chunks):
                    w = row * words + word0 + chunk
                    if shift_lo == 0:
                        window_plain = bits[plain + w]
                        window_seeds = bits[seeds + w]
                    else:
                        window_plain = (bits[plain + w] >> shift_lo) | (bits[plain + w + 1] << shift_hi)
                        window_seeds = (bits[seeds + w] >> shift_lo) | (bits[seeds + w + 1] << shift_hi)
                    found = (window_plain & patterns[best, i, chunk, 0]) | (window_seeds & patterns[best, i, chunk, 1])
                    while found:
                        t = np.int64(trailing_zeros(found))
                        found &= found - one
                        b = _find(parent, base + flat_rank[row * padded_width + left + 64 * chunk + t])
                        # The smaller rank is the root: a region's root is its first pixel.
                        if a < b:
                            parent[b] = a
                        elif b < a:
                            parent[a] = b
                            a = b
    return _measure(parent, n_schemes, code, rows, cols, pad, cos_line, sin_line)


@njit(cache=True, nogil=True)
def _measure(parent, n_schemes, code, rows, cols, pad, cos_line, sin_line):
    """Region numbers, areas and lengths of each scheme from its union-find forest (see `label`).

    ``parent`` holds scheme ``s``'s forest at ``s m .. s m + m - 1``, as
    ranks plus ``s m``.
    """
    m = rows.shape[0]
    padded_width = code.shape[1]
    flat_code = code.ravel()
    labels = np.empty((n_schemes, m), np.int32)
    n_regions = np.zeros(n_schemes, np.int64)
    areas = np.zeros((n_schemes, m + 1), np.int64)
    lengths = np.full((n_schemes, m + 1), -1.0)
    top = np.empty(m + 1)
    bottom = np.empty(m + 1)
    for s in range(n_schemes):
        base = s * m
        n = 0
        for k in range(m):
            root = parent[base + k]
            if root == base + k:
                n += 1
                region = n
                top[region] = -np.inf
                bottom[region] = np.inf
            else:
                # A parent has a smaller rank, so it was visited and points at its root now.
                root = parent[root]
                parent[base + k] = root
                region = labels[s, root - base]
            labels[s, k] = region
            areas[s, region] += 1
            r = rows[k]
            c = cols[k]
            sector = (flat_code[(r + pad) * padded_width + c + pad] >> (8 * s)) & 63
            # In float64 from the integer coordinates, as the reference's pixel lists had them.
            along = np.float64(c) * cos_line[s, sector]
            along += np.float64(r) * sin_line[s, sector]
            top[region] = max(top[region], along)
            bottom[region] = min(bottom[region], along)
        n_regions[s] = n
        for region in range(1, n + 1):
            lengths[s, region] = top[region] - bottom[region] + 1.0
    return labels, n_regions, areas, lengths


@njit(cache=True, nogil=True)
def resolve(la, lb, n_a, n_b, areas_a, areas_b, lengths_a, lengths_b, min_pixels):
    """Burns's vote between two schemes, the small-region drop and the renumbering (steps 3-5).

    A pixel votes for the longer of its two regions (the first scheme wins
    ties); a region with more than half of its pixels' votes is kept; a
    pixel goes to its voted-for region if kept, else to its other one if
    kept. With ``lb`` empty the first scheme's regions are taken as they
    are. Then regions of fewer than ``min_pixels`` pixels are dropped.

    Returns
    -------
    labels : (m,) int32
        Final region 1..n of each pixel, 0 for none; numbered in raster
        order of the regions' first pixels.
    n : int
        Number of final regions.
    """
    m = la.shape[0]
    final = np.empty(m, np.int32)
    if lb.shape[0] == m:
        votes_a = np.empty(m, np.bool_)
        support_a = np.zeros(n_a + 1, np.int64)
        support_b = np.zeros(n_b + 1, np.int64)
        for k in range(m):
            vote = lengths_a[la[k]] >= lengths_b[lb[k]]
            votes_a[k] = vote
            if vote:
                support_a[la[k]] += 1
            else:
                support_b[lb[k]] += 1
        for k in range(m):
            # Numbers before renumbering: 1..n_a for the first scheme, n_a + 1.. for the second.
            a = la[k] if la[k] > 0 and 2 * support_a[la[k]] > areas_a[la[k]] else 0
            b = n_a + lb[k] if lb[k] > 0 and 2 * support_b[lb[k]] > areas_b[lb[k]] else 0
            if votes_a[k]:
                final[k] = a if a > 0 else b
            else:
                final[k] = b if b > 0 else a
    else:
        for k in range(m):
            final[k] = la[k]
    size = np.zeros(n_a + n_b + 1, np.int64)
    for k in range(m):
        size[final[k]] += 1
    number = np.zeros(n_a + n_b + 1, np.int32)
    n = 0
    for k in range(m):
        f = final[k]
        if f == 0 or size[f] < min_pixels:
            final[k] = 0
            continue
        if number[f] == 0:
            n += 1
            number[f] = n
        final[k] = number[f]
    return final, n
