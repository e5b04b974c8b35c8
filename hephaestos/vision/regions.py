"""Line-support regions from gradient-orientation sectors (seed 000, 6.5).

The pipeline, after Burns, Hanson and Riseman, with two additions that the
measurements on low-contrast scenes asked for (marked *):

1. ``sector_image``: each pixel gets the number of the orientation sector its
   gradient falls in (eq. 6.3), 0 where the gradient is below a floor.
   (*) Only pixels on a gradient-magnitude ridge (``ridge_mask``, a
   non-maximum suppression across the edge) take part, so that two parallel
   edges of one polarity a few pixels apart, or an edge and the noise beside
   it, do not melt into one region.
2. ``label_sectors``: a line-support region is a set of 8-connected pixels of
   one sector, labelled with OpenCV's connected components. (*) A region may
   jump a gap of a few pixels along its sector's line direction
   (``bridge``), so that a faint edge broken by noise stays one region.
3. Steps 1-2 run for two partition schemes offset by half a sector, so that a
   line whose gradient lies on a border of one scheme lies mid-sector in the
   other.
4. ``resolve_schemes``: each pixel votes for the longer of its two regions;
   a region is kept when more than half of its pixels vote for it, and each
   pixel goes to the kept region it voted for (or else to its other region
   if that one is kept).
5. Regions smaller than a minimum size (default 9 pixels, seed 000, 6.6.1)
   are dropped.

``region_pixels`` runs all of it and returns the labelled pixels as a list;
``line_support_regions`` returns the label image.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from hephaestos.vision.gradient import Gradient

__all__ = [
    "ActivePixels",
    "SectorRegions",
    "sector_image",
    "label_sectors",
    "resolve_schemes",
    "drop_small_regions",
    "gradient_floor",
    "line_support_regions",
    "region_pixels",
    "ridge_mask",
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
        index = np.flatnonzero(mask.astype(bool, copy=False))
        row = index // mask.shape[1]
        col = index - row * mask.shape[1]
        return cls(index=index, x=col.astype(np.float64), y=row.astype(np.float64), shape=mask.shape)

    def subset(self, keep: np.ndarray) -> "ActivePixels":
        """The pixels where the boolean ``keep`` (m,) is True, in the same order.

        One index list taken from every column: faster than masking each.
        """
        at = np.flatnonzero(keep)
        return ActivePixels(index=self.index.take(at), x=self.x.take(at), y=self.y.take(at), shape=self.shape)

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
    return _sector_images(gradient, n_sectors, rotation, min_gradient)[0]


def ridge_mask(gradient: Gradient) -> np.ndarray:
    """Pixels whose gradient magnitude is a maximum across the edge (non-maximum suppression).

    The gradient direction is rounded to one of four axes (0, 45, 90 or 135
    degrees); a pixel is on a ridge when its magnitude is not below that of
    either neighbour along its axis. Border pixels compare with a replicated
    border.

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
    edge out of its region, where they would pull the fit.
    """
    magnitude = gradient.magnitude
    height, width = magnitude.shape
    # Axis 0..3 of the gradient: orientation / 45 rounded, modulo 4.
    axis = cv2.convertScaleAbs(gradient.orientation, alpha=1.0 / 45.0)  # rounds to nearest
    axis = cv2.bitwise_and(axis, 3)
    # The two neighbours along an axis are views of the replicated-border
    # image shifted by +-(dy, dx): their maximum is the dilation by the
    # axis's two-point kernel, without a general kernel's cost.
    border = cv2.copyMakeBorder(magnitude, 1, 1, 1, 1, cv2.BORDER_REPLICATE)
    ridge = np.zeros(magnitude.shape, np.uint8)
    for k, (dy, dx) in enumerate(_AXIS_STEPS):
        ahead = border[1 + dy : 1 + dy + height, 1 + dx : 1 + dx + width]
        behind = border[1 - dy : 1 - dy + height, 1 - dx : 1 - dx + width]
        is_max = cv2.compare(magnitude, cv2.max(ahead, behind), cv2.CMP_GE)
        ridge = cv2.bitwise_or(ridge, cv2.bitwise_and(cv2.compare(axis, k, cv2.CMP_EQ), is_max))
    return ridge


# One of the two neighbours (row step, column step) across an edge whose
# gradient lies along axis k (0, 45, 90, 135 degrees; y down); the other is
# the opposite step.
_AXIS_STEPS = ((0, 1), (1, 1), (1, 0), (1, -1))


def _sector_images(
    gradient: Gradient, n_sectors: int, rotation: float, min_gradient: float, keep: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Sector images of the scheme at ``rotation`` and of the one turned by half a sector.

    One pass finds the half-sector of every pixel (over two turns, so that no
    modulo is needed per pixel; 255 for pixels without a sector); two
    256-entry lookup tables turn it into the sector of each scheme. Only
    pixels above the floor and, if given, nonzero in ``keep`` get a sector.
    """
    _check_sectors(n_sectors)
    halves = 2 * n_sectors
    # Half-sector 0 starts at the lower border of sector 1 of the first scheme;
    # shifting by less than a turn keeps every value in [0, 2 turns).
    shift = (180.0 / n_sectors - rotation) % 360.0
    scaled = gradient.orientation * np.float32(halves / 360.0) + np.float32(shift * halves / 360.0)
    half = scaled.astype(np.uint8)
    weak = cv2.compare(gradient.magnitude, max(float(min_gradient), 0.0), cv2.CMP_LE)
    if keep is not None:
        weak = cv2.bitwise_or(weak, cv2.compare(keep, 0, cv2.CMP_EQ))
    half = cv2.bitwise_or(half, weak)  # 255 where weak
    steps = np.arange(256) % halves
    first = (steps // 2 + 1).astype(np.uint8)
    second = ((steps - 1) % halves // 2 + 1).astype(np.uint8)
    first[255] = second[255] = 0
    return cv2.LUT(half, first), cv2.LUT(half, second)


def label_sectors(
    sectors: np.ndarray,
    n_sectors: int,
    *,
    rotation: float = 0.0,
    connectivity: int = 8,
    bridge: int = 0,
    pair_opposite: bool = True,
    pixels: ActivePixels | None = None,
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
        Also join pixels of a sector that lie up to ``bridge`` px apart along
        the sector's line direction (0: only neighbours), so that a faint
        edge broken by noise stays one region. Done by dilating the sector's
        mask with a line ``2 bridge + 1`` px long before labelling it; the
        labels are kept on the sector's own pixels only.
    pair_opposite : bool
        With an even number of sectors, label sectors ``s`` and
        ``s + n / 2`` (the same line direction, opposite polarity) in one pass
        and split the result by sector: half the labelling work. The result
        differs from labelling each sector alone only where two pieces of a
        sector touch each other through pixels of the opposite sector, which
        on gradient ridges (two edges of a thin bar lie about 2 blur sigmas
        apart) hardly happens.
    pixels : ActivePixels, optional
        The nonzero pixels of ``sectors`` when the caller has them already.

    Returns
    -------
    SectorRegions
        Regions numbered sector by sector (pair by pair), in raster order
        within a sector. Some numbers may have no pixel (area 0).
    """
    _check_sectors(n_sectors)
    pixels = ActivePixels.of(sectors) if pixels is None else pixels
    return _label_schemes([sectors], [rotation], n_sectors, connectivity, bridge, pair_opposite, pixels)[0]


def _label_schemes(
    sector_images: list[np.ndarray],
    rotations: list[float],
    n_sectors: int,
    connectivity: int,
    bridge: int,
    pair_opposite: bool,
    pixels: ActivePixels,
    seeds: np.ndarray | None = None,
) -> list[SectorRegions]:
    """`label_sectors` for several schemes over the same active pixels, in one labelling pass.

    Region numbers are unique across the schemes (each scheme's tables have
    zero area for the other schemes' numbers).
    """
    paired = pair_opposite and n_sectors % 2 == 0
    groups = n_sectors // 2 if paired else n_sectors
    # Group of every sector number (0 stays 0).
    group_of = np.zeros(256, np.uint8)
    group_of[1 : n_sectors + 1] = (np.arange(n_sectors) % groups) + 1
    height, width = sector_images[0].shape
    group_images = [cv2.LUT(sectors, group_of) for sectors in sector_images]
    masks = [
        (cv2.compare(image, group, cv2.CMP_EQ), _group_direction(rotation, n_sectors, group))
        for image, rotation in zip(group_images, rotations)
        for group in range(1, groups + 1)
    ]
    stacked, n_regions = _connected_regions(masks, connectivity, bridge, seeds)
    if paired:
        n_regions *= 2
    plane = (height + 1) * width
    result = []
    for scheme, (sectors, rotation) in enumerate(zip(sector_images, rotations)):
        sector = np.take(sectors, pixels.index)
        # Mask k of the stack starts at row k (H + 1).
        mask_number = np.take(group_of, sector).astype(np.intp) - 1 + scheme * groups
        lab = np.take(stacked, pixels.index + mask_number * plane).astype(np.intp)
        if paired:
            # Split each joint region by sector: 2k - 1 for the first half, 2k for the second.
            lab = 2 * lab - 1 + (sector > groups)
        result.append(_measure_regions(pixels, lab, sector, n_regions, rotation, n_sectors))
    return result


def _group_direction(rotation: float, n_sectors: int, group: int) -> float:
    """Line direction (degrees) of sector ``group``: its centre turned by 90 degrees."""
    return rotation + 90.0 + 360.0 / n_sectors * (group - 1)


def _measure_regions(
    pixels: ActivePixels, lab: np.ndarray, sector: np.ndarray, n_regions: int, rotation: float, n_sectors: int
) -> SectorRegions:
    """Areas and lengths (extent along the sector's line direction + 1) of the regions."""
    areas = np.bincount(lab, minlength=n_regions + 1)
    line = np.radians(_group_direction(rotation, n_sectors, np.arange(0, n_sectors + 1)))
    along = pixels.x * np.take(np.cos(line), sector)
    along += pixels.y * np.take(np.sin(line), sector)
    top = np.full(n_regions + 1, -np.inf)
    bottom = np.full(n_regions + 1, np.inf)
    np.maximum.at(top, lab, along)
    np.minimum.at(bottom, lab, along)
    lengths = np.where(areas > 0, top - bottom + 1.0, -1.0)
    lengths[0] = -1.0
    return SectorRegions(pixels=pixels, labels=lab, areas=areas.astype(np.int64), lengths=lengths)


def _connected_regions(
    masks: list[tuple[np.ndarray, float]], connectivity: int, bridge: int, seeds: np.ndarray | None = None
) -> tuple[np.ndarray, int]:
    """Connected labels of several (H, W) masks, all from one labelling pass.

    Each mask comes with its line direction (degrees); when ``bridge`` > 0 it
    is dilated along that direction first. The masks are stacked in one
    image with a blank row between them, so that one call labels them all
    and the labels are unique across masks. Returns the flattened stacked
    label image (pixel ``i`` of mask ``k`` is at ``i + k (H + 1) W``) and
    the number of regions.
    """
    height, width = masks[0][0].shape
    stacked = np.zeros((len(masks) * (height + 1) - 1, width), np.uint8)
    for k, (mask, direction) in enumerate(masks):
        rows = stacked[k * (height + 1) : k * (height + 1) + height]
        if bridge > 0 and seeds is not None:
            grown = cv2.dilate(cv2.bitwise_and(mask, seeds), _line_kernel(direction, bridge))
            cv2.bitwise_or(grown, mask, dst=rows)
        elif bridge > 0:
            cv2.dilate(mask, _line_kernel(direction, bridge), dst=rows)
        else:
            rows[...] = mask
    return _components(stacked, connectivity)


# Stacks of up to this many pixels are first labelled with 16-bit labels.
_SMALL_STACK = 1 << 24


def _components(stacked: np.ndarray, connectivity: int) -> tuple[np.ndarray, int]:
    """OpenCV's connected components of ``stacked``: flattened labels and their number.

    16-bit labels take about a third less time than 32-bit ones (half the
    memory written and gathered from), and OpenCV raises instead of wrapping
    when they overflow, so a small stack tries them first and falls back to
    32 bits; the numbers are the same either way. A large stack (2048x2048
    images) would overflow anyway and goes to 32 bits directly.
    """
    if stacked.size <= _SMALL_STACK:
        try:
            count, labels = cv2.connectedComponents(stacked, connectivity=connectivity, ltype=cv2.CV_16U)
            return labels.ravel(), count - 1
        except cv2.error:
            pass  # more than 65534 provisional labels
    count, labels = cv2.connectedComponents(stacked, connectivity=connectivity, ltype=cv2.CV_32S)
    return labels.ravel(), count - 1


def _line_kernel(direction: float, reach: int) -> np.ndarray:
    """A (2 reach + 1)^2 uint8 kernel holding a line through its centre along ``direction`` degrees."""
    size = 2 * reach + 1
    kernel = np.zeros((size, size), np.uint8)
    dx, dy = np.cos(np.radians(direction)) * reach, np.sin(np.radians(direction)) * reach
    cv2.line(kernel, (round(reach - dx), round(reach - dy)), (round(reach + dx), round(reach + dy)), 1)
    return kernel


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
        Final region of each active pixel, 0 for none; kept regions of
        ``first`` come first, numbered 1..k in their order, then those of
        ``second``.
    n_regions : int
        Number of kept regions.

    References
    ----------
    seed 000, 6.5 ("two partition schemes"); Burns, Hanson and Riseman,
    "Extracting straight lines", IEEE PAMI 8(4), 1986, section III-B.
    """
    if first.labels.shape != second.labels.shape:
        raise ValueError("the two schemes must cover the same active pixels")
    la, lb = first.labels, second.labels
    votes_a = np.take(first.lengths, la) >= np.take(second.lengths, lb)
    support_a = np.bincount(la, votes_a, minlength=first.n_regions + 1)
    support_b = np.bincount(lb, ~votes_a, minlength=second.n_regions + 1)
    keep_a = 2 * support_a > first.areas
    keep_b = 2 * support_b > second.areas
    keep_a[0] = keep_b[0] = False
    # New numbers: kept regions of the first scheme, then of the second.
    n_a = int(keep_a.sum())
    new_a = np.where(keep_a, np.cumsum(keep_a), 0).astype(np.int32)
    new_b = np.where(keep_b, np.cumsum(keep_b) + n_a, 0).astype(np.int32)
    to_a = np.take(new_a, la)
    to_b = np.take(new_b, lb)
    # Voted-for region if kept, else the other one if kept, else 0.
    voted = np.where(votes_a, to_a, to_b)
    other = np.where(votes_a, to_b, to_a)
    return np.where(voted > 0, voted, other), n_a + int(keep_b.sum())


def drop_small_regions(labels: np.ndarray, n_regions: int, min_pixels: int) -> tuple[np.ndarray, int]:
    """Remove regions of fewer than ``min_pixels`` pixels and renumber 1..k.

    Parameters
    ----------
    labels : ndarray of int
        Region labels 0..n_regions, of any shape (an image or a pixel list).
    n_regions : int
        Highest label.
    min_pixels : int
        Smallest region kept (seed 000, 6.6.1: the thesis fits lines only
        through regions of more than 9 pixels; here the region must have at
        least ``min_pixels``).

    Returns
    -------
    labels : ndarray of int32
        Renumbered in the same order, 0 for no region; same shape.
    n_regions : int
        Number of regions kept.
    """
    counts = np.bincount(labels.ravel(), minlength=n_regions + 1)
    keep = counts >= max(int(min_pixels), 1)
    keep[0] = False
    renumber = np.where(keep, np.cumsum(keep), 0).astype(np.int32)
    return np.take(renumber, labels), int(keep.sum())


def gradient_floor(gradient: Gradient, factor: float) -> float:
    """``factor`` times the median gradient magnitude of the image (grey levels per pixel).

    In a survey image most pixels lie on flat, textured steel, so the median
    magnitude measures the noise and rust texture; a floor relative to it
    does not change when the image is stretched. The median is taken over
    every fourth pixel of every fourth row (fast, and plenty for a median).
    """
    return float(factor) * float(np.median(gradient.magnitude[::4, ::4]))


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
        Smallest region kept (see `drop_small_regions`).
    two_schemes : bool
        False uses the first scheme alone (the thesis's single partition),
        which fragments lines whose gradient lies on a sector border.
    ridges : bool
        Only pixels on a gradient-magnitude ridge (`ridge_mask`) get a sector.
    bridge : int
        Gap along the line direction that a region may jump (see `label_sectors`).
    bridge_gradient : float, optional
        Only pixels with a gradient magnitude above this start a bridge
        (default: every pixel of the region).
    connectivity : {8, 4}
        Pixel neighbourhood of a region.

    Returns
    -------
    pixels : ActivePixels
        The pixels that belong to a region, in raster order.
    labels : (m,) ndarray of int32
        Their region numbers 1..n.
    n_regions : int
        Number of regions.
    """
    keep = ridge_mask(gradient) if ridges else None
    sectors_a, sectors_b = _sector_images(gradient, n_sectors, rotation, min_gradient, keep)
    seeds = None
    if bridge > 0 and bridge_gradient is not None:
        seeds = cv2.compare(gradient.magnitude, float(bridge_gradient), cv2.CMP_GT)
    pixels = ActivePixels.of(sectors_a)
    if two_schemes:
        first, second = _label_schemes(
            [sectors_a, sectors_b], [rotation, rotation + 180.0 / n_sectors], n_sectors, connectivity, bridge, True, pixels,
            seeds,
        )
        lab, n_regions = resolve_schemes(first, second)
    else:
        first = _label_schemes([sectors_a], [rotation], n_sectors, connectivity, bridge, True, pixels, seeds)[0]
        lab, n_regions = first.labels, first.n_regions
    lab, n_regions = drop_small_regions(lab, n_regions, min_region_pixels)
    kept = lab > 0
    return pixels.subset(kept), lab[kept], n_regions


def _check_sectors(n_sectors: int) -> None:
    if isinstance(n_sectors, bool) or int(n_sectors) != n_sectors or not 2 <= int(n_sectors) <= 63:
        raise ValueError(f"n_sectors must be an integer from 2 to 63, got {n_sectors!r}")
