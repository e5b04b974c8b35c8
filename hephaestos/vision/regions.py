"""Line-support regions from gradient-orientation sectors (seed 000, 6.5).

The pipeline, after Burns, Hanson and Riseman:

1. ``sector_image``: each pixel gets the number of the orientation sector its
   gradient falls in (eq. 6.3), 0 where there is no (or too weak a) gradient.
2. ``label_sectors``: a line-support region is a set of 8-connected pixels of
   one sector; each sector mask is labelled with OpenCV's connected components.
3. Steps 1-2 run for two partition schemes offset by half a sector, so that a
   line whose gradient lies on a border of one scheme lies mid-sector in the
   other.
4. ``resolve_schemes``: each pixel votes for the longer of its two regions;
   a region is kept when more than half of its pixels vote for it, and each
   pixel goes to the kept region it voted for (or else to its other region
   if that one is kept).
5. Regions smaller than a minimum size (default 9 pixels, seed 000, 6.6.1)
   are dropped.

``line_support_regions`` runs all of it and returns the final label image.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from hephaestos.vision.gradient import Gradient

__all__ = [
    "SectorRegions",
    "sector_image",
    "label_sectors",
    "resolve_schemes",
    "drop_small_regions",
    "line_support_regions",
]


@dataclass(frozen=True)
class SectorRegions:
    """The line-support regions of one partition scheme.

    Attributes
    ----------
    labels : (H, W) ndarray of int32
        0 where the pixel has sector 0, else the region number 1..n.
    areas : (n + 1,) ndarray of int64
        Pixels per region; ``areas[0]`` counts the unlabelled pixels.
    lengths : (n + 1,) ndarray of float64
        Length of each region: the diagonal of its bounding box (px);
        ``lengths[0]`` is -1 so that "no region" never wins a vote.
    """

    labels: np.ndarray
    areas: np.ndarray
    lengths: np.ndarray

    @property
    def n_regions(self) -> int:
        """Number of regions (labels 1..n)."""
        return len(self.areas) - 1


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
        (2..255).
    rotation : float
        Centre of sector 1 in degrees: sector ``i`` holds the orientations
        within ``180 / n_sectors`` of ``rotation + (i - 1) * 360 / n_sectors``
        (its lower border included, its upper one not).
        Eq. 6.3's initial rotation theta (a sector's lower border) is
        ``rotation - 180 / n_sectors``.
    min_gradient : float
        Pixels whose gradient magnitude is below this (grey levels per pixel)
        get sector 0, as do pixels with no gradient at all.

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
    _check_sectors(n_sectors)
    width = 360.0 / n_sectors
    # Shift so that sector 1 starts at 0; the fraction of a turn times n is
    # then the 0-based sector, folded into [0, n) by the modulo.
    shifted = gradient.orientation - np.float32(rotation - width / 2.0)
    turns = shifted * np.float32(1.0 / 360.0)
    turns -= np.floor(turns)
    sectors = (turns * np.float32(n_sectors)).astype(np.uint8)
    # Rounding can give exactly n for a turn of 1 - epsilon.
    sectors[sectors >= n_sectors] = 0
    sectors += 1
    floor = max(float(min_gradient), 0.0)
    sectors[gradient.magnitude <= floor] = 0
    return sectors


def label_sectors(sectors: np.ndarray, n_sectors: int) -> SectorRegions:
    """Line-support regions: 8-connected pixels of one sector (seed 000, 6.5).

    Parameters
    ----------
    sectors : (H, W) ndarray of uint8
        Output of `sector_image`.
    n_sectors : int
        Number of sectors used to make it.

    Returns
    -------
    SectorRegions
        Regions numbered sector by sector, in raster order within a sector.
    """
    _check_sectors(n_sectors)
    labels = np.zeros(sectors.shape, np.int32)
    areas = [np.zeros(1, np.int64)]
    lengths = [np.full(1, -1.0)]
    offset = 0
    for sector in range(1, n_sectors + 1):
        mask = (sectors == sector).view(np.uint8)
        count, sector_labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8, ltype=cv2.CV_32S)
        if count <= 1:
            continue
        # Label 0 of each sector is its background: shift the others past the
        # regions of the sectors before, keeping 0 where the mask is empty.
        np.add(sector_labels, offset, out=sector_labels, where=mask.view(bool))
        labels += sector_labels
        offset += count - 1
        areas.append(stats[1:, cv2.CC_STAT_AREA].astype(np.int64))
        lengths.append(np.hypot(stats[1:, cv2.CC_STAT_WIDTH], stats[1:, cv2.CC_STAT_HEIGHT]).astype(np.float64))
    areas_all = np.concatenate(areas)
    areas_all[0] = sectors.size - int(areas_all[1:].sum())
    return SectorRegions(labels=labels, areas=areas_all, lengths=np.concatenate(lengths))


def resolve_schemes(first: SectorRegions, second: SectorRegions) -> tuple[np.ndarray, int]:
    """Resolve two partition schemes into one set of regions (Burns et al. 1986).

    Every pixel labelled in both schemes belongs to one region of each. It
    votes for the longer of the two (the first scheme wins ties). A region is
    kept when more than half of its pixels voted for it. A pixel then goes to
    the region it voted for when that region is kept, otherwise to its other
    region when that one is kept, otherwise to none.

    Parameters
    ----------
    first, second : SectorRegions
        The regions of the two schemes, over the same pixels.

    Returns
    -------
    labels : (H, W) ndarray of int32
        0 for no region; kept regions of ``first`` come first, numbered 1..k
        in their order, then those of ``second``.
    n_regions : int
        Number of kept regions.

    References
    ----------
    seed 000, 6.5 ("two partition schemes"); Burns, Hanson and Riseman,
    "Extracting straight lines", IEEE PAMI 8(4), 1986, section III-B.
    """
    la = first.labels.ravel()
    lb = second.labels.ravel()
    votes_a = first.lengths[la] >= second.lengths[lb]
    support_a = np.bincount(la[votes_a], minlength=first.n_regions + 1)
    support_b = np.bincount(lb[~votes_a], minlength=second.n_regions + 1)
    keep_a = 2 * support_a > first.areas
    keep_b = 2 * support_b > second.areas
    keep_a[0] = keep_b[0] = False
    # New numbers: kept regions of the first scheme, then of the second.
    new_a = np.where(keep_a, np.cumsum(keep_a), 0).astype(np.int32)
    n_a = int(keep_a.sum())
    new_b = np.where(keep_b, np.cumsum(keep_b) + n_a, 0).astype(np.int32)
    to_a = new_a[la]
    to_b = new_b[lb]
    # Voted-for region if kept, else the other one if kept, else 0.
    labels = np.where(votes_a, np.where(to_a > 0, to_a, to_b), np.where(to_b > 0, to_b, to_a))
    return labels.reshape(first.labels.shape).astype(np.int32, copy=False), n_a + int(keep_b.sum())


def drop_small_regions(labels: np.ndarray, n_regions: int, min_pixels: int) -> tuple[np.ndarray, int]:
    """Remove regions of fewer than ``min_pixels`` pixels and renumber 1..k.

    Parameters
    ----------
    labels : (H, W) ndarray of int32
        Region labels 0..n_regions.
    n_regions : int
        Highest label.
    min_pixels : int
        Smallest region kept (seed 000, 6.6.1: the thesis fits lines only
        through regions of more than 9 pixels; here the region must have at
        least ``min_pixels``).

    Returns
    -------
    labels : (H, W) ndarray of int32
        Renumbered in the same order, 0 for no region.
    n_regions : int
        Number of regions kept.
    """
    counts = np.bincount(labels.ravel(), minlength=n_regions + 1)
    keep = counts >= max(int(min_pixels), 1)
    keep[0] = False
    renumber = np.where(keep, np.cumsum(keep), 0).astype(np.int32)
    return renumber[labels], int(keep.sum())


def line_support_regions(
    gradient: Gradient,
    *,
    n_sectors: int = 4,
    rotation: float = 0.0,
    min_gradient: float = 0.0,
    min_region_pixels: int = 9,
    two_schemes: bool = True,
) -> tuple[np.ndarray, int]:
    """Final line-support regions of one image (seed 000, 6.5).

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

    Returns
    -------
    labels : (H, W) ndarray of int32
        0 for no region, 1..n for the regions.
    n_regions : int
        Number of regions.
    """
    first = label_sectors(
        sector_image(gradient, n_sectors=n_sectors, rotation=rotation, min_gradient=min_gradient), n_sectors
    )
    if two_schemes:
        half = 180.0 / n_sectors
        second = label_sectors(
            sector_image(gradient, n_sectors=n_sectors, rotation=rotation + half, min_gradient=min_gradient),
            n_sectors,
        )
        labels, n_regions = resolve_schemes(first, second)
    else:
        labels, n_regions = first.labels, first.n_regions
    return drop_small_regions(labels, n_regions, min_region_pixels)


def _check_sectors(n_sectors: int) -> None:
    if not 2 <= int(n_sectors) <= 255 or int(n_sectors) != n_sectors:
        raise ValueError(f"n_sectors must be an integer from 2 to 255, got {n_sectors!r}")
