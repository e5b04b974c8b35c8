"""Line-support regions from gradient-orientation sectors (seed 000, 6.5).

The pipeline, after Burns, Hanson and Riseman, with two additions that the
measurements on low-contrast scenes asked for (marked *):

1. Sectors: each pixel gets the number of the orientation sector its
   gradient falls in (eq. 6.3, `sector_image`), none where the gradient is
   not above a floor. (*) Only pixels on a gradient-magnitude ridge
   (`ridge_mask`, a non-maximum suppression across the edge) take part, so
   that two parallel edges of one polarity a few pixels apart, or an edge and
   the noise beside it, do not melt into one region.
2. Labelling (`label_sectors`): a line-support region is a set of
   8-connected pixels of one sector. (*) A region may jump a gap of a few
   pixels along its sector's line direction (``bridge``) from pixels above
   a bridge floor, so that a faint edge broken by noise stays one region.
3. Steps 1-2 run for two partition schemes offset by half a sector, so that a
   line whose gradient lies on a border of one scheme lies mid-sector in the
   other.
4. Resolution (`resolve_schemes`): each pixel votes for the longer of its
   two regions; a region is kept when more than half of its pixels vote for
   it, and each pixel goes to the kept region it voted for (or else to its
   other region if that one is kept).
5. Regions smaller than a minimum size (default 9 pixels, seed 000, 6.6.1)
   are dropped.

``region_pixels`` runs all of it and returns the labelled pixels as a list;
``line_support_regions`` returns the label image. The work is done by three
compiled passes (`hephaestos.vision._region_kernels`): one over the image
that finds the active pixels (ridge, above the floor) with both schemes'
sectors, a union-find over those pixels only (both schemes in one loop),
and the vote with the renumbering. Regions are numbered in raster order of
their first pixel.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from hephaestos.vision import _region_kernels as kernels
from hephaestos.vision.gradient import Gradient

__all__ = [
    "ActivePixels",
    "SectorRegions",
    "label_sectors",
    "line_support_regions",
    "region_pixels",
    "resolve_schemes",
    "ridge_mask",
    "sector_image",
]


@dataclass(frozen=True)
class ActivePixels:
    """The pixels that have a sector (gradient above the floor), in raster order.

    Attributes
    ----------
    index : (m,) ndarray of intp
        Flat (row-major) indices into the (H, W) image, ascending.
    x, y : (m,) ndarray of float64
        Column and row of each pixel.
    shape : tuple of int
        (H, W).
    """

    index: np.ndarray
    x: np.ndarray
    y: np.ndarray
    shape: tuple[int, int]

    @classmethod
    def of(cls, mask: np.ndarray) -> "ActivePixels":
        """The nonzero pixels of ``mask`` (H, W)."""
        index = np.flatnonzero(mask.astype(bool, copy=False))  # several times faster on a boolean image than on int32
        # Integer division is several times faster in 32 bits.
        small = index.astype(np.int32) if mask.size < 1 << 31 else index
        row = small // mask.shape[1]
        col = small - row * mask.shape[1]
        return cls(index=index, x=col.astype(np.float64), y=row.astype(np.float64), shape=mask.shape)

    def image(self, values: np.ndarray, dtype=np.int32) -> np.ndarray:
        """An (H, W) image holding ``values`` at these pixels and 0 elsewhere."""
        out = np.zeros(self.shape[0] * self.shape[1], dtype)
        out[self.index] = values
        return out.reshape(self.shape)


@dataclass(frozen=True)
class SectorRegions:
    """The line-support regions of one partition scheme, over its active pixels.

    Attributes
    ----------
    pixels : ActivePixels
        The pixels that have a sector.
    labels : (m,) ndarray of intp
        Region number 1..n of each of those pixels.
    areas : (n + 1,) ndarray of int64
        Pixels per region; ``areas[0]`` is 0.
    lengths : (n + 1,) ndarray of float64
        Length of each region: the extent of its pixels along the line
        direction of its sector (perpendicular to the sector's centre), plus
        one pixel. ``lengths[0]`` is -1 so that "no region" never wins a vote.
    """

    pixels: ActivePixels
    labels: np.ndarray
    areas: np.ndarray
    lengths: np.ndarray

    @property
    def n_regions(self) -> int:
        """Number of regions (labels 1..n)."""
        return len(self.areas) - 1

    def image(self) -> np.ndarray:
        """The (H, W) int32 label image, 0 for no region."""
        return self.pixels.image(self.labels)


def sector_image(
    gradient: Gradient, *, n_sectors: int = 4, rotation: float = 0.0, min_gradient: float = 0.0
) -> np.ndarray:
    """Sector number of every pixel (seed 000, 6.5, eq. 6.3, figure 6.9).

    Parameters
    ----------
    gradient : Gradient
        Gradient images of shape (H, W).
    n_sectors : int
        Number of equal sectors the 360 degrees of orientation are cut into
        (2..63).
    rotation : float
        Centre of sector 1 in degrees: sector ``i`` holds the orientations
        within ``180 / n_sectors`` of ``rotation + (i - 1) * 360 / n_sectors``
        (its lower border included, its upper one not). Eq. 6.3's initial
        rotation theta (a sector's lower border) is ``rotation - 180 / n_sectors``.
    min_gradient : float
        Pixels whose gradient magnitude is not above this (grey levels per
        pixel) get sector 0, as do pixels with no gradient at all.

    Returns
    -------
    (H, W) ndarray of uint8
        Sector numbers 1..n_sectors, 0 for no sector.

    Examples
    --------
    >>> import numpy as np
    >>> from hephaestos.vision.gradient import compute_gradient
    >>> g = compute_gradient(np.tile(np.arange(8.0), (5, 1)))  # darker to the left
    >>> int(sector_image(g, n_sectors=4)[2, 3])  # 180 degrees: sector III
    3
    """
    rows, cols, codes = _scan(gradient, n_sectors, rotation, max(float(min_gradient), 0.0), ridges=False)
    sectors = np.zeros(gradient.magnitude.shape, np.uint8)
    sectors[rows, cols] = codes & 63
    return sectors


def ridge_mask(gradient: Gradient) -> np.ndarray:
    """Pixels whose gradient magnitude is a maximum across the edge (non-maximum suppression).

    The gradient direction is rounded to one of four axes (0, 45, 90 or 135
    degrees; half-way cases to the even multiple of 45); a pixel is on a
    ridge when its magnitude is not below that of either neighbour along its
    axis. Border pixels compare with a replicated border.

    Parameters
    ----------
    gradient : Gradient
        Gradient images of shape (H, W).

    Returns
    -------
    (H, W) ndarray of uint8
        255 on a ridge, 0 elsewhere.

    Notes
    -----
    Restricting the line-support regions to ridge pixels keeps two parallel
    edges of the same polarity a few pixels apart in two regions (the
    thesis's "first problem", seed 000, 6.5) and keeps noise pixels beside an
    edge out of its region, where they would pull the fit. `region_pixels`
    makes the same test in the pass that finds the sectors.
    """
    rows, cols, _ = _scan(gradient, 4, 0.0, -np.inf, ridges=True)
    mask = np.zeros(gradient.magnitude.shape, np.uint8)
    mask[rows, cols] = 255
    return mask


def _scan(
    gradient: Gradient,
    n_sectors: int,
    rotation: float,
    floor: float,
    *,
    ridges: bool,
    bridge_gradient: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`kernels.scan` with the tables of ``n_sectors`` sectors at ``rotation`` and the scheme half a sector on.

    The half-sector of a pixel is found over two turns, so that no angle
    needs a modulo before the truncation: half-sector 0 starts at the lower
    border of sector 1 of the first scheme; sector ``i`` of that scheme is
    half-sectors ``2i - 2`` and ``2i - 1``, sector ``i`` of the second scheme
    half-sectors ``2i - 1`` and ``2i``. Pixels not above ``floor`` are
    inactive; the thresholds are compared in float32, as the magnitudes are.
    """
    _check_sectors(n_sectors)
    halves = 2 * int(n_sectors)
    shift = (180.0 / n_sectors - rotation) % 360.0
    steps = np.arange(halves)
    first = (steps // 2 + 1).astype(np.uint16)
    second = ((steps - 1) % halves // 2 + 1).astype(np.uint16)
    seeds = np.float32(-np.inf) if bridge_gradient is None else np.float32(bridge_gradient)
    return kernels.scan(
        gradient.magnitude,
        gradient.orientation,
        np.float32(floor),
        seeds,
        bool(ridges),
        np.float32(halves / 360.0),
        np.float32(shift * halves / 360.0),
        halves,
        first,
        second,
    )


def label_sectors(
    sectors: np.ndarray,
    n_sectors: int,
    *,
    rotation: float = 0.0,
    connectivity: int = 8,
    bridge: int = 0,
) -> SectorRegions:
    """Line-support regions: connected pixels of one sector (seed 000, 6.5).

    Parameters
    ----------
    sectors : (H, W) ndarray of uint8
        Output of `sector_image`.
    n_sectors : int
        Number of sectors used to make it.
    rotation : float
        Its rotation (centre of sector 1, degrees): it gives each sector's
        line direction, for the region lengths and the bridges.
    connectivity : {8, 4}
        Pixel neighbourhood of a region.
    bridge : int
        Also join pixels of a sector across gaps of up to about ``bridge``
        px along the sector's line direction (0: only neighbours), so that
        a faint edge broken by noise stays one region; the rule is that of
        `region_pixels` with every pixel a seed.

    Returns
    -------
    SectorRegions
        Regions numbered in raster order of their first pixel.
    """
    _check_sectors(n_sectors)
    sectors = np.asarray(sectors, np.uint8)
    pixels = ActivePixels.of(sectors)
    rows, cols = pixels.y.astype(np.int32), pixels.x.astype(np.int32)
    codes = np.take(sectors, pixels.index).astype(np.uint16) | 128  # every pixel a seed
    *windows, cos_line, sin_line = _offset_table(
        int(n_sectors), (float(rotation),), int(bridge), int(connectivity), sectors.shape[1]
    )
    parent = kernels.label(rows, cols, codes, sectors.shape[1], 1, int(n_sectors), *windows)
    labels, n_regions, areas, lengths = _measured(parent, 1, rows, cols, codes, cos_line, sin_line)
    n = int(n_regions[0])
    return SectorRegions(pixels=pixels, labels=labels[0].astype(np.intp), areas=areas[0, : n + 1], lengths=lengths[0, : n + 1])


def _measured(
    parent: np.ndarray, n_schemes: int, rows: np.ndarray, cols: np.ndarray, codes: np.ndarray, cos_line: np.ndarray,
    sin_line: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`kernels.measure` into fresh arrays: labels (S, m), counts (S,), areas and lengths (S, n + 1)."""
    m = len(rows)
    labels = np.empty((n_schemes, m), np.int32)
    counts = np.zeros(n_schemes, np.int64)
    # Zero pages: only the columns of real regions get touched.
    areas = np.zeros((n_schemes, m + 1), np.int64)
    lengths = np.zeros((n_schemes, m + 1))
    kernels.measure(parent, rows, cols, codes, cos_line, sin_line, labels, counts, areas, lengths)
    most = int(counts.max(initial=0)) + 1
    areas, lengths = areas[:, :most], lengths[:, :most]
    lengths[:, 0] = -1.0  # "no region" never wins a vote
    return labels, counts, areas, lengths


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
    packed = (4 * (dy * ring_width + dx) + masks if len(masks) else np.zeros(1, np.int64)).astype(np.int32)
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


def resolve_schemes(first: SectorRegions, second: SectorRegions) -> tuple[np.ndarray, int]:
    """Resolve two partition schemes into one set of regions (Burns et al. 1986).

    Every active pixel belongs to one region of each scheme. It votes for
    the longer of the two (the first scheme wins ties). A region is kept when
    more than half of its pixels voted for it. A pixel then goes to the
    region it voted for when that region is kept, otherwise to its other
    region when that one is kept, otherwise to none.

    Parameters
    ----------
    first, second : SectorRegions
        The regions of the two schemes, over the same active pixels.

    Returns
    -------
    labels : (m,) ndarray of int32
        Final region of each active pixel, 0 for none; numbered 1..k in
        raster order of the regions' first pixels.
    n_regions : int
        Number of kept regions.

    References
    ----------
    seed 000, 6.5 ("two partition schemes"); Burns, Hanson and Riseman,
    "Extracting straight lines", IEEE PAMI 8(4), 1986, section III-B.
    """
    if first.labels.shape != second.labels.shape:
        raise ValueError("the two schemes must cover the same active pixels")
    pixels = first.pixels
    kept_labels, index, _, counts = _resolve(
        first.labels.astype(np.int32), second.labels.astype(np.int32), first.n_regions, second.n_regions,
        first.areas.astype(np.int64), second.areas.astype(np.int64), first.lengths.astype(np.float64),
        second.lengths.astype(np.float64), 1, pixels.y.astype(np.int32), pixels.x.astype(np.int32), pixels.shape[1],
    )
    labels = np.zeros(len(pixels.index), np.int32)
    labels[np.searchsorted(pixels.index, index)] = kept_labels
    return labels, int(counts[1])


def line_support_regions(gradient: Gradient, **options) -> tuple[np.ndarray, int]:
    """Final line-support regions of one image as a label image (seed 000, 6.5).

    Parameters
    ----------
    gradient : Gradient
        Gradient images.
    **options
        Those of `region_pixels`.

    Returns
    -------
    labels : (H, W) ndarray of int32
        0 for no region, 1..n for the regions.
    n_regions : int
        Number of regions.
    """
    pixels, lab, n_regions = region_pixels(gradient, **options)
    return pixels.image(lab), n_regions


def region_pixels(
    gradient: Gradient,
    *,
    n_sectors: int = 8,
    rotation: float = 0.0,
    min_gradient: float = 0.0,
    min_region_pixels: int = 9,
    two_schemes: bool = True,
    ridges: bool = True,
    bridge: int = 4,
    bridge_gradient: float | None = None,
    connectivity: int = 8,
) -> tuple[ActivePixels, np.ndarray, int]:
    """Final line-support regions of one image as a pixel list (seed 000, 6.5).

    Parameters
    ----------
    gradient : Gradient
        Gradient images.
    n_sectors, rotation, min_gradient
        See `sector_image`; the second scheme uses ``rotation + 180 / n_sectors``.
    min_region_pixels : int
        Smallest region kept (seed 000, 6.6.1: the thesis fits lines only
        through regions of more than 9 pixels; here a region must have at
        least ``min_region_pixels`` after the resolution).
    two_schemes : bool
        False uses the first scheme alone (the thesis's single partition),
        which fragments lines whose gradient lies on a sector border.
    ridges : bool
        Only pixels on a gradient-magnitude ridge (`ridge_mask`) get a sector.
    bridge : int
        Gap along the line direction that a region may jump (see Notes).
    bridge_gradient : float, optional
        Only pixels with a gradient magnitude above this (*seeds*) start a
        bridge (default: every pixel of the region).
    connectivity : {8, 4}
        Pixel neighbourhood of a region.

    Returns
    -------
    pixels : ActivePixels
        The pixels that belong to a region, in raster order.
    labels : (m,) ndarray of int32
        Their region numbers 1..n, numbered in raster order of each region's
        first pixel.
    n_regions : int
        Number of regions.

    Notes
    -----
    Two pixels of one sector are in one region when a chain of these joins
    links them, where ``L`` is the line of ``2 bridge + 1`` px through the
    origin along the sector's line direction (as ``cv2.line`` draws it) and
    ``N`` the pixel neighbourhood:

    - any two pixels whose offset is in ``N``;
    - a seed at ``a`` and any pixel at ``a + d``, ``d`` in ``-L + N``;
    - two seeds whose offset is in ``-L + N + L``.

    That is the connectivity of the sector's pixels after each seed ``a``
    is dilated to ``a - L`` (OpenCV's dilation reflects its kernel), the
    definition the defaults were tuned on, with three differences. Each
    sector is labelled alone: two pieces of one sector never join through
    pixels of the opposite sector ``s + n / 2``, whose line is the same
    (docs/benchmarks.md says what that changed). Near the image border a
    join is made even where two dilated pieces would meet only outside the
    image. With ``connectivity=4`` a dilated piece counts as one whole,
    where 4-connected labelling of the dilated mask would cut it at its
    diagonal steps.
    """
    _check_sectors(n_sectors)
    active = _active_pixels(gradient, int(n_sectors), rotation, min_gradient, ridges, int(bridge), bridge_gradient)
    schemes = _label_schemes(active, int(n_sectors), rotation, two_schemes, int(bridge), int(connectivity))
    return _resolved(active, schemes, min_region_pixels)


@dataclass(frozen=True)
class _Active:
    """Step 1 of `region_pixels`: the active pixels (`kernels.scan`'s results) and the image shape."""

    rows: np.ndarray
    cols: np.ndarray
    codes: np.ndarray
    shape: tuple[int, int]


def _active_pixels(
    gradient: Gradient, n_sectors: int, rotation: float, min_gradient: float, ridges: bool, bridge: int,
    bridge_gradient: float | None,
) -> _Active:
    """Step 1 of `region_pixels`: ridges, floor, both schemes' sectors and the seed bits, in one pass."""
    rows, cols, codes = _scan(
        gradient, n_sectors, rotation, max(float(min_gradient), 0.0), ridges=ridges,
        bridge_gradient=bridge_gradient if bridge > 0 else None,
    )
    return _Active(rows, cols, codes, gradient.magnitude.shape)


def _label_schemes(
    active: _Active, n_sectors: int, rotation: float, two_schemes: bool, bridge: int, connectivity: int
) -> tuple[np.ndarray, ...]:
    """Step 2 of `region_pixels`: `kernels.label` for one scheme or both (the second turned by half a sector)."""
    rotations = (float(rotation), float(rotation) + 180.0 / n_sectors) if two_schemes else (float(rotation),)
    *windows, cos_line, sin_line = _offset_table(n_sectors, rotations, bridge, connectivity, active.shape[1])
    parent = kernels.label(active.rows, active.cols, active.codes, active.shape[1], len(rotations), n_sectors, *windows)
    return _measured(parent, len(rotations), active.rows, active.cols, active.codes, cos_line, sin_line)


def _resolved(active: _Active, schemes: tuple[np.ndarray, ...], min_region_pixels: int) -> tuple[ActivePixels, np.ndarray, int]:
    """Steps 3-5 of `region_pixels`: the vote, the small-region drop, the pixel list of the kept regions."""
    labels, counts, areas, lengths = schemes
    second = 1 if len(counts) == 2 else 0  # a single scheme votes against nothing
    final, index, xy, kept = _resolve(
        labels[0], labels[second, : labels.shape[1] * second], int(counts[0]), int(counts[second]) * second,
        areas[0], areas[second], lengths[0], lengths[second], min_region_pixels, active.rows, active.cols,
        active.shape[1],
    )
    return ActivePixels(index=index, x=xy[0], y=xy[1], shape=tuple(active.shape)), final, int(kept[1])


def _resolve(la, lb, n_a, n_b, areas_a, areas_b, lengths_a, lengths_b, min_pixels, rows, cols, width) -> tuple:
    """`kernels.resolve` into fresh arrays: the kept pixels' labels, flat indices, (x, y) and ``(k, n)``."""
    m = len(la)
    labels, index, xy, counts = la.copy(), np.empty(m, np.int64), np.empty((2, m)), np.zeros(2, np.int64)
    kernels.resolve(
        labels, lb, n_a, n_b, areas_a, areas_b, lengths_a, lengths_b, max(int(min_pixels), 1), rows, cols, width,
        index, xy, counts,
    )
    k = int(counts[0])
    return labels[:k], index[:k], xy[:, :k], counts


def _check_sectors(n_sectors: int) -> None:
    if isinstance(n_sectors, bool) or int(n_sectors) != n_sectors or not 2 <= int(n_sectors) <= 63:
        raise ValueError(f"n_sectors must be an integer from 2 to 63, got {n_sectors!r}")
