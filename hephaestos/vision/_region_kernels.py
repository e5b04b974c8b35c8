"""Compiled kernels of the line-support regions (seed 000, 6.5); `hephaestos.vision.regions` drives them.

Three passes, each a plain loop that numba compiles (``cache=True``: the
machine code is kept on disk beside this file, so only the first run on a
machine pays the compilation):

1. `scan`: one pass over the image. A pixel is *active* when its gradient
   magnitude is above the floor and (optionally) a maximum across the edge;
   it gets the sector of each partition scheme and a *seed* bit (magnitude
   above the bridge floor). The active pixels are listed in raster order
   (typically an eighth of the image) with their codes,
   ``sector_a | seed << 7 | sector_b << 8`` (uint16; sectors 1..63).
2. `label`: union-find over the active pixels only, both schemes in the same
   loop. Two pixels of one sector are joined when their offset is in that
   sector's window with a mask that admits their two seed bits (the tables
   are made by ``regions._offset_table``). Union by the smaller rank makes
   each region's root its first pixel in raster order, so the numbering
   needs no sort. Areas and extents along the sector's line direction are
   accumulated after, by `measure`.
3. `resolve`: Burns's vote between the two schemes, the small-region drop
   and the renumbering, over the active pixels.

Only the active pixel list grows with the image; the labelling works in a
few small ring buffers that stay in the processor's caches; code on
image-sized rank and bit images waits for memory (docs/benchmarks.md,
"Line-support regions, compiled").
"""

from __future__ import annotations

import numpy as np
from numba import njit

# The in-row and previous-row neighbours (dy, dx) whose regions cover part of
# a pixel's window. Each is not of the pixel's sector (state 0), a plain pixel
# of it (1) or a seed (2); the tables have one case per pattern ``sum 3**e state_e``.
BACKWARD = ((0, -1), (-1, -1), (-1, 0), (-1, 1))
PATTERNS = 3 ** len(BACKWARD)

# An offset of `label`'s tables packs its ring offset times OFFSET_UNIT with its
# seed mask (2 bits) times MASK_UNIT, so that the mask and a ring cell's byte
# together index a table of whether they join.
OFFSET_UNIT = 1024
MASK_UNIT = 256

# Row/column step to one of the two neighbours across an edge whose gradient
# lies on axis 0..3 (0, 45, 90, 135 degrees; y down); the other is opposite.
_AXIS_DY = np.array([0, 1, 1, 1], np.int64)
_AXIS_DX = np.array([1, 1, 0, -1], np.int64)


@njit(cache=True, nogil=True)
def scan(magnitude, orientation, floor, bridge_floor, ridges, half_scale, half_shift, halves, sector_a, sector_b):
    """The active pixels and their codes (step 1).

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

    Returns
    -------
    rows, cols : (m,) int32
        Row and column of the active pixels, in raster order.
    codes : (m,) uint16
        Their codes.

    Notes
    -----
    Each image row is tested in a loop without branches, which the compiler
    turns into vector code, and its active pixels are then gathered: a
    branch per pixel on the floor or ridge test, true for a random third of
    the pixels, cost more than the tests.
    """
    height, width = magnitude.shape
    rows = np.empty(height * width, np.int32)
    cols = np.empty(height * width, np.int32)
    codes = np.empty(height * width, np.uint16)
    active = np.empty(width, np.bool_)
    m = 0
    for r in range(height):
        here = magnitude[r]
        if ridges:
            above = magnitude[max(r - 1, 0)]
            below = magnitude[min(r + 1, height - 1)]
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
            if here[c] > bridge_floor:
                value |= 128
            codes[k] = value
    return rows[:m].copy(), cols[:m].copy(), codes[:m].copy()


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
def _u(index):
    """``index`` (never negative) as an unsigned integer: numba then skips its test for negative indices."""
    return np.uint64(index)


@njit(cache=True, nogil=True)
def label(rows, cols, codes, width, n_schemes, n_sectors, reach, offset_starts, offsets):
    """Regions of each scheme over the active pixels (step 2).

    Parameters
    ----------
    rows, cols, codes
        From `scan`; ``width`` is the image's.
    n_schemes, n_sectors : int
        1 or 2 schemes (the sector of scheme ``s`` is byte ``s`` of the
        code) of ``n_sectors`` sectors.
    reach : int
        Largest ``|dx|`` and ``dy`` of an offset.
    offset_starts, offsets : (cases + 1,) int64, (L,) int32
        The offsets a pixel tries in each *case*: per scheme, sector, seed
        bit of the pixel and pattern of its backward neighbours (see
        `BACKWARD`; this order, flattened). Those of a case are at
        ``offset_starts[case]`` up to the next case's: ``OFFSET_UNIT (dy (width + 2 (reach + 1)) + dx) +
        MASK_UNIT mask`` (in the padded ring rows), the mask's bit 0 set where the
        pixel (with the case's seed bit) joins a plain pixel there, bit 1
        where it joins a seed. All in one short array, so that the
        cases in use stay in the fastest cache.

    Returns
    -------
    parent : (n_schemes * m,) int32
        The union-find forests, scheme ``s``'s at ``s m .. s m + m - 1`` (ranks
        plus ``s m``); every root is its region's first pixel. `measure`
        turns them into regions.

    Notes
    -----
    The image rows from one above the current pixel to ``reach`` below it
    are kept in rings of the pixels' sectors and seed bits (one byte, a
    ring per scheme) and ranks, each ring row twice
    (at ``rr`` and ``rr + ring``) so that those rows lie in one piece and an
    offset is one add. A pixel whose backward neighbours have its sector
    is already joined to them and, through them, to every pixel their
    offsets admit; so it only tries the offsets that none of theirs cover
    (on a chain of ridge pixels, the front of the window, a few offsets
    against some 50). The case is the whole pattern of the four
    neighbours, so that where two of them have the sector neither one's
    cover is tried and no search picks one of them; the offsets are int32,
    for half the cache. That is faster than a case keyed on the one
    neighbour that covers most, for the same regions.

    Everything in the loops is indexed in whole flat arrays: an array view
    made per pixel, or a helper function taking an array, costs numba two
    atomic reference counts each time. What else was measured against this
    kernel and dropped (bit rows of words, a seeds-only search, borrowed
    cover, Rem's union), and where its time goes: docs/benchmarks.md,
    "Line-support regions, compiled".
    """
    m = rows.shape[0]
    pad = reach + 1
    padded_width = width + 2 * pad
    ring = 1
    while ring < reach + 2:
        ring *= 2
    ranks = np.empty(2 * ring * padded_width, np.int32)
    # Per scheme s, at s (2 ring padded_width): the pixel's sector in that scheme | seed << 7.
    ring_size = 2 * ring * padded_width
    ring_codes = np.zeros(n_schemes * ring_size, np.uint8)
    found_at = np.empty(offsets.shape[0], np.int64)
    # Backward neighbours (0, -1), (-1, -1), (-1, 0), (-1, 1) in the ring.
    back = np.array([-1, -padded_width - 1, -padded_width, -padded_width + 1], np.int64)
    # Parents of scheme s at s m .. s m + m - 1 (a rank plus s m).
    parent = np.empty(n_schemes * m, np.int32)
    for k in range(n_schemes * m):
        parent[k] = k
    # Whether a pixel of sector `sector` joins the ring cell of byte `other`
    # (its sector | seed << 7) at an offset with seed mask `mask`: at
    # sector * 4 MASK_UNIT + MASK_UNIT mask + other. One read in the loop below
    # in place of testing the sector and the mask's bit there.
    joins_table = np.zeros((n_sectors + 1) * 4 * MASK_UNIT, np.uint8)
    for of_sector in range(1, n_sectors + 1):
        for mask in range(4):
            for other in range(256):
                joins_table[(of_sector * 4 + mask) * MASK_UNIT + other] = ((other & 63) == of_sector) & (
                    (mask >> (other >> 7)) & 1
                )
    ahead = 0
    built = -1
    for k in range(m):
        r = np.int64(rows[_u(k)])
        while built < r + reach:
            # Bring image row built + 1 into the ring, over row built + 1 - ring (no longer needed).
            built += 1
            for rr in (built & (ring - 1), (built & (ring - 1)) + ring):
                for s in range(n_schemes):
                    for i in range(s * ring_size + rr * padded_width, s * ring_size + rr * padded_width + padded_width):
                        ring_codes[_u(i)] = 0
            while ahead < m and rows[_u(ahead)] == built:
                own = codes[_u(ahead)]
                for rr in (built & (ring - 1), (built & (ring - 1)) + ring):
                    at = rr * padded_width + np.int64(cols[_u(ahead)]) + pad
                    ranks[_u(at)] = ahead
                    for s in range(n_schemes):
                        ring_codes[_u(s * ring_size + at)] = ((own >> (8 * s)) & 63) | (own & 128)
                ahead += 1
        own = codes[_u(k)]
        seed = (own >> 7) & 1
        # Ring position of the pixel: its row's copy whose row above lies just before it.
        pixel_at = (((r - 1) & (ring - 1)) + 1) * padded_width + np.int64(cols[_u(k)]) + pad
        for s in range(n_schemes):
            sector = (own >> (8 * s)) & 63
            here = s * ring_size + pixel_at
            # Each neighbour's state (0 other sector, 1 plain, 2 seed), without branches.
            pattern = 0
            for e in range(3, -1, -1):
                other = np.int64(ring_codes[_u(here + back[e])])
                pattern = 3 * pattern + ((other & 63) == sector) * (1 + (other >> 7))
            case = ((s * (n_sectors + 1) + sector) * 2 + seed) * PATTERNS + pattern
            # The ring positions of the pixels this one joins, gathered first and
            # joined below in one place: a helper function taking the parent array
            # would cost numba two atomic reference counts per call. Their ranks are
            # read there, for the few offsets that join (about one in sixteen).
            n_found = 0
            table = sector * 4 * MASK_UNIT
            for j in range(offset_starts[_u(case)], offset_starts[_u(case + 1)]):
                packed = np.int64(offsets[_u(j)])
                at = pixel_at + (packed >> 10)  # packed // OFFSET_UNIT
                other = np.int64(ring_codes[_u(s * ring_size + at)])
                # Without branches (whether a pixel joins is a coin toss to the predictor):
                # always store, count only a join.
                joins = np.int64(joins_table[_u(table + (packed & (3 * MASK_UNIT)) + other)])
                found_at[_u(n_found)] = at
                n_found += joins
            if n_found == 0:
                continue
            base = s * m
            # Union by the smaller rank: a region's root is its first pixel. Only this
            # loop joins k now, so its root a changes only here.
            a = base + k
            while parent[_u(a)] != a:
                a = parent[_u(a)]
            for j in range(n_found):
                b = base + ranks[_u(found_at[_u(j)])]
                while parent[_u(b)] != b:
                    parent[_u(b)] = parent[_u(parent[_u(b)])]  # path halving
                    b = parent[_u(b)]
                if a < b:
                    parent[_u(b)] = a
                elif b < a:
                    parent[_u(a)] = b
                    a = b
    return parent


@njit(cache=True, nogil=True)
def measure(parent, rows, cols, codes, cos_line, sin_line, labels, n_regions, areas, lengths):
    """Region numbers, areas and lengths of each scheme from `label`'s union-find forests (step 2, end).

    ``parent`` holds scheme ``s``'s forest at ``s m .. s m + m - 1``, as
    ranks plus ``s m``. Writes, for each scheme ``s``: ``labels[s]`` (m,),
    the region 1..n_s of each pixel, numbered in raster order of the
    regions' first pixels; ``n_regions[s]``; ``areas[s, 1..n_s]`` (pixels
    per region) and ``lengths[s, 1..n_s]`` (extent along the sector's line
    direction + 1). ``areas`` and ``lengths`` need ``m + 1`` columns and
    zeros in the first; the caller allocates everything, because numba
    takes longer to compile a kernel that returns a tuple of arrays.
    """
    n_schemes, m = labels.shape
    top = np.empty(m + 1)
    bottom = np.empty(m + 1)
    for s in range(n_schemes):
        base = s * m
        n = 0
        for k in range(m):
            root = parent[_u(base + k)]
            if root == base + k:
                n += 1
                region = n
                top[region] = -np.inf
                bottom[region] = np.inf
                areas[s, _u(region)] = 0
            else:
                # A parent has a smaller rank, so it was visited and points at its root now.
                root = parent[_u(root)]
                parent[_u(base + k)] = root
                region = labels[s, _u(root - base)]
            labels[s, _u(k)] = region
            areas[s, _u(region)] += 1
            sector = (codes[_u(k)] >> (8 * s)) & 63
            # In float64 from the integer coordinates, as the reference's pixel lists had them.
            along = np.float64(cols[_u(k)]) * cos_line[s, sector]
            along += np.float64(rows[_u(k)]) * sin_line[s, sector]
            top[region] = max(top[region], along)
            bottom[region] = min(bottom[region], along)
        n_regions[s] = n
        for region in range(1, n + 1):
            lengths[s, region] = top[region] - bottom[region] + 1.0


@njit(cache=True, nogil=True)
def resolve(la, lb, n_a, n_b, areas_a, areas_b, lengths_a, lengths_b, min_pixels, rows, cols, width, index, xy, counts):
    """Burns's vote between two schemes, the small-region drop and the renumbering (steps 3-5).

    A pixel votes for the longer of its two regions (the first scheme wins
    ties); a region with more than half of its pixels' votes is kept; a
    pixel goes to its voted-for region if kept, else to its other one if
    kept. With ``lb`` empty the first scheme's regions are taken as they
    are. Then regions of fewer than ``min_pixels`` pixels are dropped.

    Writes the ``k`` pixels in a final region, in raster order: their flat
    indices (image ``width`` wide) into ``index[:k]`` (int64), their columns
    and rows into ``xy[:, :k]`` (float64), their regions 1..n (numbered in
    raster order of the regions' first pixels) into ``la[:k]``, which it
    overwrites; and ``k``, ``n`` into ``counts``. The caller allocates,
    because numba takes longer to compile a kernel that returns five values.
    """
    m = la.shape[0]
    final = np.empty(m, np.int32)
    # Branch-free where the outcome is a coin toss per pixel (a vote, a kept region).
    if lb.shape[0] == m:
        votes_a = np.empty(m, np.bool_)
        support_a = np.zeros(n_a + 1, np.int64)
        support_b = np.zeros(n_b + 1, np.int64)
        for k in range(m):
            vote = lengths_a[la[k]] >= lengths_b[lb[k]]
            votes_a[k] = vote
            support_a[la[k]] += vote
            support_b[lb[k]] += not vote
        # Numbers before renumbering: 1..n_a for the first scheme, n_a + 1.. for the second; 0 not kept.
        kept_a = np.zeros(n_a + 1, np.int32)
        kept_b = np.zeros(n_b + 1, np.int32)
        for region in range(1, n_a + 1):
            kept_a[region] = region if 2 * support_a[region] > areas_a[region] else 0
        for region in range(1, n_b + 1):
            kept_b[region] = n_a + region if 2 * support_b[region] > areas_b[region] else 0
        for k in range(m):
            a = kept_a[la[k]]
            b = kept_b[lb[k]]
            voted = a if votes_a[k] else b
            final[k] = voted if voted > 0 else a + b - voted
    else:
        for k in range(m):
            final[k] = la[k]
    size = np.zeros(n_a + n_b + 1, np.int64)
    for k in range(m):
        size[final[k]] += 1
    size[0] = 0
    number = np.zeros(n_a + n_b + 1, np.int32)
    n = 0
    kept = 0
    for k in range(m):
        f = final[k]
        if number[f] == 0 and size[f] >= min_pixels:
            # The first pixel of a kept region (rare: one per region).
            n += 1
            number[f] = n
        la[kept] = number[f]
        index[kept] = np.int64(rows[k]) * width + cols[k]
        xy[0, kept] = cols[k]
        xy[1, kept] = rows[k]
        kept += number[f] > 0
    counts[0] = kept
    counts[1] = n
