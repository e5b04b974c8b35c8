"""The frame of a segment: its length, unit direction and unit normal, for many segments at once.

In that frame, :func:`parallel_beside` says which other segments run parallel
beside a segment and how far across from it.

Examples
--------
>>> length, u, n = segment_frames(np.array([[0.0, 0.0, 3.0, 4.0]]))
>>> length.tolist(), u.tolist(), n.tolist()
([5.0], [[0.6, 0.8]], [[-0.8, 0.6]])
"""

from __future__ import annotations

import numpy as np

__all__ = ["CROWD_REACH_PX", "parallel_beside", "segment_frames"]

#: How close (px) a parallel edge beside a line pulls the line's detected position: about three times the
#: blur (the preprocessing's sigma of 1.4 px and a camera's 1-1.5 px), beyond which two edges are resolved
#: and each is found by itself (as `hephaestos.vision.bars` reasons for a bar's far side). The sequence
#: survey leaves such views out, the single-image measurement flags such seams. A measured blur would set
#: it per image; docs/benchmarks.md, "Views crowded by a parallel edge are left out".
CROWD_REACH_PX = 6.0


def segment_frames(segments: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Length, unit direction and unit normal of each segment.

    Parameters
    ----------
    segments : (M, 4) ndarray
        ``[x1, y1, x2, y2]`` (px).

    Returns
    -------
    length : (M,) ndarray
    u, n : (M, 2) ndarray
        The unit direction from the first end to the second, and the normal: the
        direction turned +90 degrees, ``(-u_y, u_x)``. Both are 0 for a segment of
        length 0.
    """
    d = segments[:, 2:] - segments[:, :2]
    length = np.hypot(d[:, 0], d[:, 1])
    u = d / np.where(length > 0, length, 1.0)[:, None]
    return length, u, np.stack([-u[:, 1], u[:, 0]], axis=1)


def parallel_beside(lines: np.ndarray, others: np.ndarray, *,
                    max_angle_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Which of ``others`` run parallel beside each of ``lines``, and how far across from it.

    Parameters
    ----------
    lines : (N, 4) ndarray
    others : (M, 4) ndarray
        ``[x1, y1, x2, y2]`` (px).
    max_angle_deg : float
        Largest angle between two segments that run parallel.

    Returns
    -------
    beside : (N, M) ndarray of bool
        ``others[j]`` runs within ``max_angle_deg`` of ``lines[i]`` and overlaps
        it along its length (part of it lies between the two ends' normals).
    ends : (N, M, 2) ndarray
        The signed distance (px, positive on the normal's side) of
        ``others[j]`` from the line of ``lines[i]`` at the two ends of the part
        beside it; meaningful where ``beside``.
    """
    length, unit, normal = segment_frames(lines)
    rel = (others[None, :, :2] - lines[:, None, :2], others[None, :, 2:] - lines[:, None, :2])  # (n, m, 2) each
    along = np.stack([np.einsum("ni,nmi->nm", unit, e) for e in rel], axis=-1)  # (n, m, 2)
    across = np.stack([np.einsum("ni,nmi->nm", normal, e) for e in rel], axis=-1)
    lo = np.maximum(along.min(axis=-1), 0.0)
    hi = np.minimum(along.max(axis=-1), length[:, None])
    da = along[..., 1] - along[..., 0]
    rate = (across[..., 1] - across[..., 0]) / np.where(da != 0, da, np.inf)
    ends = across[..., :1] + rate[..., None] * (np.stack([lo, hi], axis=-1) - along[..., :1])
    angle = np.degrees(np.arccos(np.clip(np.abs(unit @ segment_frames(others)[1].T), 0.0, 1.0)))
    return (hi > lo) & (angle <= max_angle_deg), ends
