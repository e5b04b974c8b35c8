"""Sub-pixel refinement of detected line segments: each line moved onto its own edge's gradient peak.

The line-support-region detector (seed 000, 6.5-6.6) fits a line by least
squares to the pixels of a region, and a region's shape follows the pixel
grid: the fitted lines of one edge scatter by a few tenths of a pixel from
frame to frame. :func:`refine_segments` measures the edge across each detected
segment instead (:func:`hephaestos.vision.edge_search.measure_along`: the
grey-level derivative sampled on a grid aligned with the segment, the peak of
the segment's own polarity nearest it in every column, refined by a parabola,
a robust line through the peaks) and moves the segment onto it, its extent
along the line kept.

The search is kept within reach of the segment's own edge: never farther
than ``search_px`` from the detected line, and never past half the way to a
parallel line of the same frame beside it (a stiffener's foot a few pixels
from its top edge, the far edge of a butt seam's gap), so that the refinement
cannot take the neighbour's edge for its own. A segment whose edge does not
respond along most of it is left as detected.
"""

from __future__ import annotations

import cv2
import numpy as np

from hephaestos.geometry import parallel_beside, segment_frames
from hephaestos.vision.edge_search import measure_along

__all__ = ["refine_segments", "neighbour_clearance"]

# A search narrower than this (px) finds nothing the detector did not: the segment is left as detected.
_MIN_REACH_PX = 0.25


def neighbour_clearance(segments: np.ndarray, *, max_angle_deg: float = 2.0, reach_px: float = 12.0) -> np.ndarray:
    """(M,) distance (px) from each segment to the nearest other segment running parallel beside it.

    A segment is beside another when it runs within ``max_angle_deg`` of it and
    overlaps it along its length; the distance is the larger of the two
    ends' distances across over the overlapping part. ``inf`` where none lies
    within ``reach_px``.
    """
    s = np.asarray(segments, float).reshape(-1, 4)
    m = len(s)
    if m < 2:
        return np.full(m, np.inf)
    beside, ends = parallel_beside(s, s, max_angle_deg=max_angle_deg)
    np.fill_diagonal(beside, False)
    dist = np.where(beside, np.abs(ends).max(axis=-1), np.inf)
    dist = np.where(dist <= reach_px, dist, np.inf)
    return dist.min(axis=1)


def refine_segments(image: np.ndarray, segments: np.ndarray, *, search_px: float = 1.5, min_fraction: float = 0.6,
                    clearance: np.ndarray | None = None,
                    interpolation: int = cv2.INTER_LANCZOS4) -> tuple[np.ndarray, np.ndarray]:
    """Each segment moved onto the gradient peak of its edge nearest it (sub-pixel); return it and whether it moved.

    Parameters
    ----------
    image : (H, W) ndarray
        The grey image the segments were detected in (the preprocessed one the detector saw).
    segments : (M, 4) ndarray
        ``[x1, y1, x2, y2]`` (px).
    search_px : float, optional
        Half width of the band searched across each segment (px); also the
        largest move of either end.
    min_fraction : float, optional
        A segment is moved only where its edge responds along at least this
        fraction of it.
    clearance : (M,) ndarray, optional
        Distance (px) to the nearest parallel neighbour (default
        :func:`neighbour_clearance`): the search reaches at most half of it.

    Returns
    -------
    refined : (M, 4) ndarray
    moved : (M,) ndarray of bool

    Notes
    -----
    The edge looked for has the polarity of the segment's own edge (the grey
    on either side of its middle), so that the other edge of a dark gap a few
    pixels wide, of the other polarity, is never taken for it; the
    neighbour of the same polarity is kept out by the reach.
    """
    s = np.asarray(segments, float).reshape(-1, 4)
    m = len(s)
    if not m:
        return s.copy(), np.zeros(0, bool)
    if clearance is None:
        clearance = neighbour_clearance(s)
    reach = np.minimum(search_px, 0.5 * np.asarray(clearance, float))
    length, _, normal = segment_frames(s)
    polarity = _polarity(image, s, normal)
    out, moved = s.copy(), np.zeros(m, bool)
    for sign in (1, -1):
        pick = np.flatnonzero((polarity == sign) & (reach >= _MIN_REACH_PX))
        if not len(pick):
            continue
        meas = measure_along(image, s[pick], search_px=reach[pick], polarity=sign, interpolation=interpolation)
        half = 0.5 * length[pick]
        off0, off1 = meas.offset - meas.slope * half, meas.offset + meas.slope * half
        ok = (np.isfinite(meas.offset) & (meas.fraction >= min_fraction)
              & (np.maximum(np.abs(off0), np.abs(off1)) <= reach[pick]))
        k = pick[ok]
        out[k, :2] = s[k, :2] + off0[ok, None] * normal[k]
        out[k, 2:] = s[k, 2:] + off1[ok, None] * normal[k]
        moved[k] = True
    return out, moved


def _polarity(image: np.ndarray, s: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """+1 where the grey rises along the segment's normal (its two sides sampled a pixel and a half off), else -1."""
    mid = 0.5 * (s[:, :2] + s[:, 2:])
    xy = np.concatenate([mid + 1.5 * normal, mid - 1.5 * normal]).astype(np.float32)
    v = cv2.remap(np.asarray(image, np.float32), xy[:, :1].copy(), xy[:, 1:].copy(), cv2.INTER_LINEAR,
                  borderMode=cv2.BORDER_REPLICATE)[:, 0]
    return np.where(v[:len(s)] >= v[len(s):], 1, -1)

