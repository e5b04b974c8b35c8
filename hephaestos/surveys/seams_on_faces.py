"""Seams of a sequence measured on their face: each frame's line back-projected onto it (seed 000, 3.6).

Where the planes of a track's observations meet at a narrow angle, its line's
depth is uncertain by millimetres: a fillet's foot seen from one side of its
stiffener only, in the few frames before the stiffener hides it, gives planes a
few degrees apart. Yet a seam lies on a known face
(:func:`hephaestos.domain_db.seam_planes.seam_plane`: for a fillet, the
groundplate's top), and there one pixel moves a point by about a millimetre at
1 m. So each frame's observation of a track is back-projected onto the face of
the seam it runs along, and the frames' lines are combined by least squares in
the face: the seam across its path, from the sequence; its depth, the model's.

The sequence checks that the line does lie on the face. A line a height ``h``
off it, back-projected from a camera ``D`` above it at a lateral offset ``x``
across the line, lands ``h x / (D - h)`` away, so as the camera moves, the
frames' lines slide across the face. Their offsets are fitted as
``d + h g`` with ``g = -x / D`` per frame. A track is measured on the face only
when its ``h`` is within three of its standard deviations of 0 (not a
stiffener's top edge, 80 mm up) and that standard deviation is within the
seam's reach (``max_mm``): a motion along the line, which does not move it
across the face, cannot check the face, and such a line is not measured on it.
What the check cannot resolve is reported: ``height_mm`` and
``sigma_height_mm``, the sequence's own evidence of the line's height above
the face. A face off the model by a height ``h`` within that moves the measured
seam across by about ``h x / D`` (a tenth of ``h`` for a camera 100 mm to the
side at 1 m); that is not in ``sigma_mm``.

A butt seam is not measured this way: one gap edge alone is off the seam by half
the gap, and both together are the gap centre of :func:`hephaestos.surveys.seams3d.gap_centres`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hephaestos.domain_db.models import Workpiece
from hephaestos.domain_db.seam_planes import seam_plane
from hephaestos.geometry.lines3d import camera_centres
from hephaestos.geometry.plane_measure import plane_points_and_jacobians
from hephaestos.surveys.seam_measure import EDGE_FLOOR_PX
from hephaestos.surveys.seams3d import MeasuredSeam

__all__ = ["FaceSeam", "measure_on_faces", "prefer_on_face"]

_SCATTER_FLOOR_PX = 0.1  # the least scatter of an edge's frames taken for its fit (px): no fit is exact
_HEIGHT_SIGMAS = 3.0  # a line farther off its face than this many of its standard deviations is not on it


@dataclass(frozen=True)
class FaceSeam:
    """A seam measured on its face from one track of the sequence.

    Attributes
    ----------
    seam : int
        Index of the seam in the workpiece's seams.
    track : int
        Row of the track in the tracks.
    face : str
        The part whose face the seam was measured on.
    endpoints : (2, 3) ndarray
        The measured seam on the face over the part of its path the track saw (mm).
    deviation_mm : float
        Largest distance of the measured seam from the model's, across it in the face (mm).
    sigma_mm : float
        Standard deviation of its position across the path (mm): the fit's, and the
        edge-position floor (``EDGE_FLOOR_PX`` px) that does not average over frames.
    height_mm, sigma_height_mm : float
        The line's height above the face that the frames' parallax gives, and its
        standard deviation (mm).
    frames : (k,) ndarray of int
        The frames measured from.
    """

    seam: int
    track: int
    face: str
    endpoints: np.ndarray = field(repr=False)
    deviation_mm: float
    sigma_mm: float
    height_mm: float
    sigma_height_mm: float
    frames: np.ndarray = field(repr=False)


def measure_on_faces(workpiece: Workpiece, segments: np.ndarray, usable: np.ndarray, P: np.ndarray, *,
                     min_frames: int = 4, max_mm: float = 8.0, max_angle_deg: float = 5.0) -> list[FaceSeam]:
    """Every seam but the butt seams measured on its face from each track that runs along it.

    Parameters
    ----------
    workpiece : Workpiece
    segments : (T, F, 4) ndarray
        The tracks' observations (ideal pixels; NaN where none).
    usable : (T, F) ndarray of bool
        The observations to measure from (observed, not crowded by a neighbour).
    P : (F, 3, 4) ndarray
        The frames' camera matrices (ideal pixels).
    min_frames : int, optional
        Tracks with fewer usable frames are not measured.
    max_mm, max_angle_deg : float, optional
        How far (mm) and at what angle a track's line on the face may lie from the seam.

    Returns
    -------
    list of FaceSeam
        For each seam, every track that measures it, in no particular order; the
        caller takes one per seam and one seam per track.
    """
    segments = np.asarray(segments, float)
    usable = np.asarray(usable, bool) & np.isfinite(segments).all(axis=2)
    tracks = np.flatnonzero(usable.sum(axis=1) >= min_frames)
    if not len(tracks):
        return []
    M = np.linalg.inv(P[:, :, :3])
    centres = camera_centres(P)
    out = []
    for k, record in enumerate(workpiece.seams):
        if record.type.value == "butt":
            continue
        plane = seam_plane(workpiece, record.code, centres.mean(axis=0))
        out += _measure_seam(k, plane, segments[tracks], usable[tracks], tracks, M, centres,
                             min_frames=min_frames, max_mm=max_mm, max_angle_deg=max_angle_deg)
    return out


def prefer_on_face(seams: list[MeasuredSeam], faces: list[FaceSeam]) -> list[MeasuredSeam]:
    """Each seam measured on its face where that is surer than the planes' intersection gave it.

    Nearest first, as :func:`hephaestos.surveys.seams3d.match_seams` pairs: a
    seam takes the face measure of the track nearest it, of the tracks that no
    other seam's measure took, when its standard deviation is smaller.
    """
    taken = {m.track: i for i, m in enumerate(seams) if m.measured}
    out = list(seams)
    done = set()
    for fs in sorted(faces, key=lambda x: x.deviation_mm):
        if fs.seam in done or taken.get(fs.track, fs.seam) != fs.seam or not fs.sigma_mm < out[fs.seam].sigma_mm:
            continue
        done.add(fs.seam)
        taken[fs.track] = fs.seam
        out[fs.seam] = MeasuredSeam(out[fs.seam].seam, True, fs.endpoints, fs.deviation_mm, fs.sigma_mm, fs.track,
                                    face=fs.face, height_mm=fs.height_mm, sigma_height_mm=fs.sigma_height_mm)
    return out


def _measure_seam(k, plane, segments, usable, tracks, M, centres, *, min_frames, max_mm,
                  max_angle_deg) -> list[FaceSeam]:
    """The tracks along seam ``k``, each measured on ``plane``."""
    a, b = plane.path
    length = float(np.linalg.norm(b - a))
    u = (b - a) / length
    v = np.cross(plane.normal, u)
    along, across, scale = _on_face(segments, M, centres, plane, u, v)
    usable = usable & np.isfinite(along).all(axis=2) & np.isfinite(across).all(axis=2)
    # the frame's line at no more than max_angle_deg to the seam, near it
    slope = (across[..., 1] - across[..., 0]) / np.where(along[..., 1] != along[..., 0],
                                                          along[..., 1] - along[..., 0], np.nan)
    usable &= np.abs(slope) <= np.tan(np.radians(max_angle_deg))
    candidates = np.flatnonzero((usable.sum(axis=1) >= min_frames)
                                & (np.nanmin(np.where(usable[..., None], np.abs(across), np.nan),
                                             axis=(1, 2), initial=np.inf) <= max_mm))
    g = -((centres - a) @ v) / ((centres - a) @ plane.normal)  # (F,) the parallax factor of each frame
    out = []
    for c in candidates:
        fr = np.flatnonzero(usable[c])
        fit = _fit_across(along[c, fr], across[c, fr], g[fr], scale[c, fr])
        if fit is None:
            continue
        offset, slope_c, centre_s, sigma, height, sigma_height = fit
        lo, hi = max(float(along[c, fr].min()), 0.0), min(float(along[c, fr].max()), length)
        if hi <= lo or not (sigma_height <= max_mm and abs(height) <= _HEIGHT_SIGMAS * sigma_height):
            continue
        span = np.array([lo, hi])
        off = offset + slope_c * (span - centre_s)
        if np.abs(off).max() > max_mm:
            continue
        ends = a + span[:, None] * u + off[:, None] * v
        out.append(FaceSeam(k, int(tracks[c]), plane.part, ends, float(np.abs(off).max()), sigma, height,
                            sigma_height, fr))
    return out


def _on_face(segments, M, centres, plane, u, v):
    """The tracks' endpoints on the face: along and across the seam (mm, (R, F, 2) each), and the mm that one
    pixel across each observation's image line moves its endpoints across the seam ((R, F, 2))."""
    R, F = segments.shape[:2]
    along = np.full((R, F, 2), np.nan)
    across = np.full((R, F, 2), np.nan)
    scale = np.full((R, F, 2), np.nan)
    d = segments[..., 2:] - segments[..., :2]
    normal_px = np.stack([-d[..., 1], d[..., 0]], axis=-1) / np.linalg.norm(d, axis=-1, keepdims=True)
    for f in range(F):  # one camera per frame: the tracks' endpoints at once
        points, jac = plane_points_and_jacobians(M[f], centres[f], segments[:, f].reshape(-1, 2), plane.point,
                                                 plane.normal)
        rel = points.reshape(R, 2, 3) - plane.path[0]
        along[:, f], across[:, f] = rel @ u, rel @ v
        moved = np.einsum("i,nij->nj", v, jac).reshape(R, 2, 2)
        scale[:, f] = np.abs(np.einsum("rej,rj->re", moved, normal_px[:, f]))
    return along, across, scale


def _fit_across(along, across, g, scale):
    """The line across the seam from a track's frames on the face, and its height above the face.

    ``along``, ``across``, ``scale``: (k, 2) per frame and end; ``g``: (k,) parallax factors. Returns
    (offset at centre_s, slope, centre_s, sigma, height, sigma_height), or None when the frames do not
    determine the line; height NaN, sigma_height inf when they do not determine the height.
    """
    s, y = along.reshape(-1), across.reshape(-1)
    w = 1.0 / np.maximum(scale.reshape(-1), 1e-9) ** 2
    centre_s = float(np.average(s, weights=w))
    gg = np.repeat(g, 2)
    on_face = np.stack([np.ones_like(s), s - centre_s], axis=1)
    with_height = np.concatenate([on_face, gg[:, None]], axis=1)
    fitted = _weighted_lsq(on_face, y, w)
    if fitted is None:
        return None
    coef, cov = fitted
    with_h = _weighted_lsq(with_height, y, w)
    height, sigma_height = (float(with_h[0][2]), float(np.sqrt(with_h[1][2, 2]))) if with_h else (np.nan, np.inf)
    floor = EDGE_FLOOR_PX * float(np.median(scale))
    sigma = float(np.hypot(np.sqrt(cov[0, 0]), floor))
    return float(coef[0]), float(coef[1]), centre_s, sigma, height, sigma_height


def _weighted_lsq(A: np.ndarray, y: np.ndarray, w: np.ndarray):
    """Coefficients and their covariance, scaled by the scatter (at least _SCATTER_FLOOR_PX); None when the
    columns do not determine them."""
    n, p = A.shape
    if n <= p:
        return None
    root = np.sqrt(w)
    Aw, yw = A * root[:, None], y * root
    coef, _, rank, _ = np.linalg.lstsq(Aw, yw, rcond=None)
    if rank < p:
        return None
    chi2 = float(((yw - Aw @ coef) ** 2).sum()) / (n - p)  # in px^2: the weights are 1 / (mm per px)^2
    return coef, np.linalg.pinv(Aw.T @ Aw) * max(chi2, _SCATTER_FLOOR_PX ** 2)
