"""The offsets a pixel of each sector tries when the regions are labelled (seed 000, 6.5).

`hephaestos.vision._region_kernels.label` joins two pixels of one sector when
one lies at an allowed offset from the other: a neighbour, or, across a gap
of up to ``bridge`` px along the sector's line direction, a pixel a seed's
bridge reaches. This module works out those offsets once per set of
parameters (cached): for each sector, its line kernel (`_line_offsets`), the
forward offsets with the seed bits each needs (`_sector_offsets`), and, for
each pattern of the pixel's backward neighbours, only what they do not
already cover (`_uncovered`), packed for the kernel's ring of rows
(`_offset_table`).
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from hephaestos.vision import _region_kernels as kernels


@lru_cache(maxsize=32)
def _offset_table(n_sectors: int, rotations: tuple[float, ...], bridge: int, connectivity: int, width: int) -> tuple:
    """The offset tables of `kernels.label` and the sectors' line directions.

    The offsets of `_case_offsets` in the kernel's ring rows for an image
    ``width`` wide. Returns ``reach, offset_starts, offsets`` (see
    `kernels.label`) and ``cos_line, sin_line (S, n + 1)`` (for
    `kernels.measure`).
    """
    reach, starts, dy, dx, masks = _case_offsets(n_sectors, rotations, bridge, connectivity)
    ring_width = width + 2 * (reach + 1)
    packed = kernels.OFFSET_UNIT * (dy * ring_width + dx) + kernels.MASK_UNIT * masks if len(masks) else np.zeros(1, np.int64)
    # int32 for half the cache, unless an image some 200,000 px wide needs more.
    packed = packed.astype(np.int32 if np.abs(packed).max(initial=0) < 2**31 else np.int64)
    line = np.radians([_line_direction(r, n_sectors, np.arange(0, n_sectors + 1)) for r in rotations])
    return reach, starts, packed, np.cos(line), np.sin(line)


@lru_cache(maxsize=32)
def _case_offsets(n_sectors: int, rotations: tuple[float, ...], bridge: int, connectivity: int) -> tuple:
    """The offsets that a pixel of each case tries, case after case (see `kernels.label`).

    For each scheme (one per rotation) and sector: the forward offsets
    (later in raster order; the relation is symmetric) that may join two
    pixels of the sector, with the seed bits each needs (`_sector_offsets`);
    then, for each seed bit of the pixel and each pattern of its backward
    neighbours, only what none of those neighbours cover (`_uncovered`).
    Returns ``reach``, ``starts`` (cases + 1,) and the offsets' ``dy, dx``
    and masks (bit b: the pixel joins one with seed bit b there), all int64;
    sector 0 has no offsets.
    """
    if connectivity not in (4, 8):
        raise ValueError(f"connectivity must be 4 or 8, got {connectivity!r}")
    near = {(dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if connectivity == 8 or abs(dy) + abs(dx) <= 1}
    # Sectors s and s + n/2 lie on one line direction: they take the same kernel (the lower sector's).
    groups = n_sectors // 2 if n_sectors % 2 == 0 else n_sectors
    counts = [np.zeros(2 * kernels.PATTERNS, np.int64)]  # sector 0 of the first scheme
    rows: list[np.ndarray] = []
    for s, rotation in enumerate(rotations):
        if s:
            counts.append(np.zeros(2 * kernels.PATTERNS, np.int64))  # sector 0
        for sector in range(1, n_sectors + 1):
            direction = _line_direction(rotation, n_sectors, (sector - 1) % groups + 1)
            cells, needed = _uncovered(_sector_offsets(near, _line_offsets(direction, bridge)))
            case, cell = np.nonzero(needed.reshape(2 * kernels.PATTERNS, -1))  # case-major, cells in order
            counts.append(np.bincount(case, minlength=2 * kernels.PATTERNS))
            rows.append(np.column_stack([cells[cell], needed.reshape(2 * kernels.PATTERNS, -1)[case, cell]]))
    table = np.concatenate(rows) if rows else np.zeros((0, 3), np.int64)
    starts = np.concatenate([[0], np.cumsum(np.concatenate(counts))]).astype(np.int64)
    return 2 * bridge + 1, starts, table[:, 0].copy(), table[:, 1].copy(), table[:, 2].copy()


def _sector_offsets(near: set, line: set) -> dict[tuple[int, int], int]:
    """Forward offsets ``(dy, dx)`` that join two pixels of one sector, each with its seed mask.

    ``near`` is the pixel neighbourhood (with (0, 0)), ``line`` the bridge
    kernel ``L``. The rule is the connectivity of the sector's pixels after
    each seed is dilated with ``L`` (OpenCV's dilation, which reflects the
    kernel: a seed at ``a`` covers ``a - L``): a pixel ``a`` joins ``a + d``
    when both are plain and ``d`` in ``near``, when only ``a`` is a seed and
    ``d`` in ``-L + near``, only ``a + d`` and ``d`` in ``L + near``, both
    and ``d`` in ``-L + near + L``. Mask bit ``2 seed_a + seed_b`` holds.
    """
    grown = {(a + c, b + d) for a, b in line for c, d in near} | near  # L + near
    reflected = {(-a, -b) for a, b in grown}  # -L + near (near is symmetric)
    both = {(a + c, b + d) for a, b in reflected for c, d in line} | reflected | grown
    admits: dict[tuple[int, int], int] = {}
    for bit, offsets in ((0, near), (2, reflected), (1, grown), (3, both)):
        for offset in offsets:
            if offset[0] > 0 or (offset[0] == 0 and offset[1] > 0):
                admits[offset] = admits.get(offset, 0) | 1 << bit
    return admits


def _uncovered(admits: dict[tuple[int, int], int]) -> tuple[np.ndarray, np.ndarray]:
    """What a pixel of one sector must try, for each of its seed bits and backward-neighbour patterns.

    A pattern (see `kernels.BACKWARD`) tells of each backward neighbour
    ``e``: 0 not of the pixel's sector, 1 a plain pixel of it, 2 a seed.
    Such a neighbour (seed bit ``o``) whose offsets admit the pixel is
    joined to it and has joined every pixel its own offsets admit (it came
    first in raster order: by induction over the pixels, every admitted pair
    ends up in one region; with connectivity 4 a diagonal neighbour may not
    be joined). The pixel's offset ``d`` is ``d - e`` from the neighbour, so
    ``d`` is needed, for a far pixel with seed bit ``b``, only when it
    admits ``b`` (mask bit ``2 seed + b``) and no joined neighbour's ``d -
    e`` does (bit ``2 o + b``).

    Returns the cells ``(c, 2)`` (``dy, dx``, the forward offsets in raster
    order) and the masks ``(2, PATTERNS, c)`` of what is needed (bit b as
    above), per seed bit of the pixel and pattern.
    """
    cells = np.array(sorted(admits), np.int64).reshape(-1, 2)

    def mask_of(dy: np.ndarray, dx: np.ndarray) -> np.ndarray:
        return np.array([admits.get(key, 0) for key in zip(dy.tolist(), dx.tolist())], np.int64)

    own = mask_of(cells[:, 0], cells[:, 1])  # (c,)
    back = np.array(kernels.BACKWARD, np.int64)  # (4, 2)
    theirs = np.stack([mask_of(cells[:, 0] - ey, cells[:, 1] - ex) for ey, ex in back])  # (4, c)
    joins_pixel = mask_of(-back[:, 0], -back[:, 1])  # (4,): the neighbour's mask at the pixel
    states = np.array([[p // 3**e % 3 for e in range(len(back))] for p in range(kernels.PATTERNS)], np.int64)
    other = np.maximum(states - 1, 0)  # the neighbours' seed bits
    needed = np.zeros((2, kernels.PATTERNS, len(cells)), np.int64)
    for seed in (0, 1):
        joined = (states > 0) & (joins_pixel >> (2 * other + seed) & 1 == 1)  # (P, 4)
        for far in (0, 1):
            covered = (joined[:, :, None] & (theirs >> (2 * other[:, :, None] + far) & 1 == 1)).any(axis=1)
            needed[seed] |= ((own >> (2 * seed + far) & 1 == 1) & ~covered) << far
    return cells, needed


def _line_offsets(direction: float, reach: int) -> set:
    """Pixels (dy, dx) of a line ``2 reach + 1`` px long through (0, 0) along ``direction`` degrees.

    The pixels ``cv2.line`` draws between the rounded endpoints: the
    bridges' kernel ``L`` (see `region_pixels`, Notes).
    """
    if reach <= 0:
        return {(0, 0)}
    size = 2 * reach + 1
    kernel = np.zeros((size, size), np.uint8)
    dx, dy = np.cos(np.radians(direction)) * reach, np.sin(np.radians(direction)) * reach
    cv2.line(kernel, (round(reach - dx), round(reach - dy)), (round(reach + dx), round(reach + dy)), 1)
    rows, cols = np.nonzero(kernel)
    return set(zip((rows - reach).tolist(), (cols - reach).tolist()))


def _line_direction(rotation: float, n_sectors: int, sector):
    """Line direction (degrees) of ``sector``: its centre turned by 90 degrees."""
    return rotation + 90.0 + 360.0 / n_sectors * (sector - 1)
