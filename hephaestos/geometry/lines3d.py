"""3-D lines from their images in several views: planes, their intersection, and how well it is known (issue 11).

Seed 002 (2.8-2.10) reconstructs an edge seen in an image sequence from a
camera with known motion: each observation, an image line ``l`` in a view
with camera matrix ``P``, gives the plane ``pi = P^T l`` through the camera
centre and the line (2.9.3), and the 3-D line is where all the planes meet,
found with the singular value decomposition (2.9.4, 2.10.4). This module
does that, and what the seed names as its weak points (3.7, 3.8, chapter 4):

- outlier planes are removed robustly (a consensus of plane pairs, then the
  observations within a few robust standard deviations of the seed's
  projection test, 3.2);
- the line's uncertainty comes from the singular values of the planes'
  normals and the residual (a short baseline gives nearly one plane, and a
  large uncertainty);
- a line nearly parallel to the camera's motion (its planes nearly one, 3.8)
  is flagged with its measure, and gets no depth: never a confident wrong one;
- the endpoints come from the extreme observations, trimmed (chapter 4:
  "trimming the reconstructed lines is necessary").

Everything is in the units of the camera matrices' world (millimetres in
this project) and ideal (undistorted) pixels. Segments are ``[x1, y1, x2, y2]``.

Examples
--------
A line at 1 m below a camera moving across it along x:

>>> import numpy as np
>>> K = np.array([[1000.0, 0, 256], [0, 1000.0, 256], [0, 0, 1]])
>>> R = np.diag([1.0, -1.0, -1.0])  # looking down (-z), image y along -y
>>> P = np.stack([K @ np.hstack([R, (-R @ [50.0 * i, 0, 1000])[:, None]]) for i in range(5)])
>>> ends = np.array([[0.0, -50, 0], [0, 50, 0]])
>>> pixel = lambda h: h[:2] / h[2]
>>> seg = np.stack([np.concatenate([pixel(p @ np.append(e, 1)) for e in ends]) for p in P])
>>> line = reconstruct_line(P, seg)
>>> line.measurable, np.round(line.endpoints, 6).tolist()
(True, [[0.0, -50.0, 0.0], [0.0, 50.0, 0.0]])
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Line3D", "observation_planes", "camera_centres", "intersect_planes", "reconstruct_line",
           "projection_residuals"]

_MIN_PLANES = 2
# Inliers a line needs once its consensus has dropped an observation (`_describe`).
_MIN_AFTER_OUTLIERS = 4
# Runs of views the jackknife of a line's position leaves out in turn (`_jackknife_sigma`).
_JACKKNIFE_GROUPS = 4


@dataclass(frozen=True)
class Line3D:
    """A line reconstructed from its observations, and how well it is known.

    Attributes
    ----------
    point : (3,) ndarray
        The point of the line nearest the mean camera centre (world units).
    direction : (3,) ndarray
        Unit direction, from the first endpoint to the second.
    endpoints : (2, 3) ndarray
        The line's extent from its trimmed extreme observations; NaN when it is not measurable.
    measurable : bool
        False when the planes are nearly one (see ``motion_angle_deg`` and
        ``plane_angle_deg``) or too few remain (two, or four once an
        outlier was dropped): the depth is then unknown.
    inliers : (k,) ndarray of bool
        The observations used; False for the outlier planes removed.
    residual_px : float
        RMS of the projection test (seed 002, 3.2) over the inliers: distance
        of the observed endpoints to the reconstructed line projected into their view (px).
    plane_residual : float
        RMS distance (world units) of the line's point to the inlier planes.
    sigma : float
        Standard deviation of the line's position across itself, in its worst
        direction (world units): the planes' residual, or the pixel noise
        carried to the line's distance when that is larger, divided by the
        smaller singular value of the normals across the line; or, when
        larger, the spread at its endpoints of the lines intersected without
        each quarter of the views in turn (a jackknife, which sees errors
        that neighbouring views share). Infinite when not measurable.
    plane_angle_deg : float
        Angle the inlier planes span about the line (degrees): for two planes
        the angle between them; about the baseline over the distance for a
        line across the motion, 0 for planes that are one.
    motion_angle_deg : float
        Angle between the camera's motion (the principal direction of the
        inlier views' centres) and the mean plane (degrees): at most the angle
        between the line and the motion, and 0 for a line along it.
    mean_plane : (4,) ndarray
        The planes' mean ``[n, d]`` (``n . X + d = 0``, ``|n| = 1``): what is
        known of a line that is not measurable (it lies in this plane).
    """

    point: np.ndarray
    direction: np.ndarray
    endpoints: np.ndarray
    measurable: bool
    inliers: np.ndarray = field(repr=False)
    residual_px: float
    plane_residual: float
    sigma: float
    plane_angle_deg: float
    motion_angle_deg: float
    mean_plane: np.ndarray = field(repr=False)

    @property
    def length(self) -> float:
        """Distance between the endpoints (NaN when not measurable)."""
        return float(np.linalg.norm(self.endpoints[1] - self.endpoints[0]))


def observation_planes(P: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """The plane through each view's camera centre and its image line (seed 002, 2.9.3).

    Parameters
    ----------
    P : (k, 3, 4) array_like
        Camera matrices ``K [R | t]`` of the views.
    segments : (k, 4) array_like
        The line observed in each view, ``[x1, y1, x2, y2]`` (ideal pixels).

    Returns
    -------
    (k, 4) ndarray
        Planes ``[n, d]`` with ``n . X + d = 0`` and ``|n| = 1``.
    """
    P = np.asarray(P, float).reshape(-1, 3, 4)
    s = np.asarray(segments, float).reshape(-1, 4)
    one = np.ones(len(s))
    lines = np.cross(np.stack([s[:, 0], s[:, 1], one], 1), np.stack([s[:, 2], s[:, 3], one], 1))
    planes = np.einsum("kij,ki->kj", P, lines)
    return planes / np.linalg.norm(planes[:, :3], axis=1, keepdims=True)


def camera_centres(P: np.ndarray) -> np.ndarray:
    """``(k, 3)`` centres ``C`` with ``P [C, 1] = 0`` of ``(k, 3, 4)`` camera matrices."""
    P = np.asarray(P, float).reshape(-1, 3, 4)
    return -np.linalg.solve(P[:, :, :3], P[:, :, 3:])[..., 0]


def intersect_planes(planes: np.ndarray, weights: np.ndarray | None = None):
    """Least-squares line of planes: direction, point, and the normals' singular values.

    The direction is the right singular vector of the normals with the
    smallest singular value (the direction in all planes); the point solves
    the planes' equations in least squares across that direction only, so a
    nearly free direction along the line does not disturb it.

    Parameters
    ----------
    planes : (k, 4) ndarray
        ``[n, d]`` with unit normals.
    weights : (k,) ndarray, optional

    Returns
    -------
    direction : (3,) ndarray
    point : (3,) ndarray
        The least-squares point of the planes nearest the origin along the line.
    singular : (3,) ndarray
        Singular values of the (weighted) normals, largest first.
    across : (2,) ndarray
        Singular values of the normals restricted to the two directions across the line.
    """
    w = np.ones(len(planes)) if weights is None else np.asarray(weights, float)
    n, d = planes[:, :3] * w[:, None], planes[:, 3] * w
    # Full matrices: with two planes the direction is the null vector that a thin SVD leaves out.
    _, singular, vt = np.linalg.svd(n, full_matrices=True)
    singular = np.concatenate([singular, np.zeros(3 - len(singular))])
    direction = vt[-1]
    basis = vt[:2]  # across the line
    a = n @ basis.T
    across = np.linalg.svd(a, compute_uv=False)
    coef = np.linalg.lstsq(a, -d, rcond=None)[0]
    return direction, coef @ basis, singular, across


def projection_residuals(P: np.ndarray, segments: np.ndarray, point: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """The seed's projection test (seed 002, 3.2) per view: how far the observed line lies from the 3-D line's image.

    Returns
    -------
    (k,) ndarray
        The larger of the two observed endpoints' distances (px) to the
        projected 3-D line in each view.
    """
    P = np.asarray(P, float).reshape(-1, 3, 4)
    s = np.asarray(segments, float).reshape(-1, 4)
    a = np.einsum("kij,j->ki", P, np.append(point, 1.0))
    b = np.einsum("kij,j->ki", P, np.append(direction, 0.0))
    line = np.cross(a, b)
    norm = np.linalg.norm(line[:, :2], axis=1)
    d1 = np.abs(line[:, 0] * s[:, 0] + line[:, 1] * s[:, 1] + line[:, 2]) / norm
    d2 = np.abs(line[:, 0] * s[:, 2] + line[:, 1] * s[:, 3] + line[:, 2]) / norm
    return np.maximum(d1, d2)


def reconstruct_line(P: np.ndarray, segments: np.ndarray, *, pixel_sigma: float = 0.3,
                     min_motion_angle_deg: float = 10.0, max_relative_sigma: float = 0.005,
                     outlier_px: float = 1.0, robust: bool = True, trim: int = 1, seed: int = 0,
                     left_out: np.ndarray | None = None) -> Line3D:
    """The 3-D line of one track's observations (seed 002, 2.9-2.10), with outliers removed and its quality.

    Parameters
    ----------
    P : (k, 3, 4) array_like
        Camera matrices of the views the line was observed in.
    segments : (k, 4) array_like
        The observed image segment in each view (ideal pixels).
    pixel_sigma : float, optional
        Standard deviation of an observed line's position (px): the floor of
        the uncertainty when the planes fit better than the pixels can tell.
    min_motion_angle_deg : float, optional
        A line whose mean plane is within this angle of the camera's motion
        is not measurable in depth (seed 002, 3.8: a line along the motion).
    max_relative_sigma : float, optional
        Nor is one whose ``sigma`` exceeds this fraction of its distance from the cameras.
    outlier_px : float, optional
        Smallest projection-test distance (px) at which an observation can be
        an outlier; above it, observations beyond 3 robust standard deviations are.
    robust : bool, optional
        False gives the seed's plain intersection of all planes (the peer).
    trim : int, optional
        The endpoints are the ``trim``-th most extreme observed endpoints
        (0: the extremes themselves).
    seed : int, optional
        Seed of the pairs tried for the consensus.
    left_out : (k,) array_like of bool, optional
        Views whose observation is not to be trusted (a neighbouring edge may
        have pulled it): the line is reconstructed from the others, as if
        those were all, and these are never inliers. With fewer than two
        others the line is not measurable.

    Returns
    -------
    Line3D
    """
    P = np.asarray(P, float).reshape(-1, 3, 4)
    segments = np.asarray(segments, float).reshape(-1, 4)
    if left_out is not None and np.any(left_out):
        return _without(P, segments, ~np.asarray(left_out, bool), pixel_sigma=pixel_sigma,
                        min_motion_angle_deg=min_motion_angle_deg, max_relative_sigma=max_relative_sigma,
                        outlier_px=outlier_px, robust=robust, trim=trim, seed=seed)
    planes = observation_planes(P, segments)
    centres = camera_centres(P)
    k = len(planes)
    inliers = np.ones(k, bool)
    if robust and k >= 4:
        inliers = _consensus(P, segments, planes, outlier_px, seed)
    if inliers.sum() >= _MIN_PLANES:
        direction, point, _, across = intersect_planes(planes[inliers])
        if robust:
            for _ in range(3):
                r = projection_residuals(P, segments, point, direction)
                scale = 1.4826 * np.median(r[inliers])
                new = r <= max(outlier_px, 3.0 * scale)
                if new.sum() < _MIN_PLANES or (new == inliers).all():
                    break
                inliers = new
                direction, point, _, across = intersect_planes(planes[inliers])
    else:
        direction, point, _, across = intersect_planes(planes)
    return _describe(P, segments, planes, centres, inliers, direction, point, across, pixel_sigma,
                     min_motion_angle_deg, max_relative_sigma, trim)


def _without(P: np.ndarray, segments: np.ndarray, keep: np.ndarray, **options) -> Line3D:
    """The line of the views ``keep`` alone, its inliers over all the views (the others never among them)."""
    if keep.sum() >= _MIN_PLANES:
        line = reconstruct_line(P[keep], segments[keep], **options)
        inliers = np.zeros(len(keep), bool)
        inliers[keep] = line.inliers
        return dataclasses.replace(line, inliers=inliers)
    line = reconstruct_line(P, segments, **options)
    return dataclasses.replace(line, measurable=False, sigma=np.inf, endpoints=np.full((2, 3), np.nan),
                               inliers=np.zeros(len(keep), bool))


def _consensus(P, segments, planes, outlier_px, seed) -> np.ndarray:
    """Inliers of the line through two planes with the least median projection residual (least median of squares).

    Rousseeuw's least median of squares: the pair whose line leaves the
    smallest median residual wins, whatever the outliers do (up to half of
    them); its scale ``1.4826 (1 + 5 / (k - 4)) median`` separates them.
    """
    k = len(planes)
    rng = np.random.default_rng(seed)
    i, j = np.triu_indices(k, 1)
    if len(i) > 60:
        pick = rng.choice(len(i), 60, replace=False)
        i, j = i[pick], j[pick]
    best_r, best_med = None, np.inf
    for a, b in zip(i, j):
        pair = planes[[a, b]]
        direction = np.cross(pair[0, :3], pair[1, :3])
        if np.linalg.norm(direction) < 1e-6:
            continue
        direction /= np.linalg.norm(direction)
        point = np.linalg.lstsq(pair[:, :3], -pair[:, 3], rcond=None)[0]
        r = projection_residuals(P, segments, point, direction)
        med = float(np.median(r))
        if med < best_med:
            best_r, best_med = r, med
    if best_r is None:
        return np.ones(k, bool)
    scale = 1.4826 * (1 + 5 / max(k - 4, 1)) * best_med
    inliers = best_r <= max(outlier_px, 2.5 * scale)
    return inliers if inliers.sum() >= _MIN_PLANES else np.ones(k, bool)


def _describe(P, segments, planes, centres, inliers, direction, point, across, pixel_sigma, min_motion_angle_deg,
              max_relative_sigma, trim) -> Line3D:
    used = planes[inliers]
    c = centres[inliers]
    mean_c = c.mean(axis=0)
    # The point nearest the mean camera centre, for a stable, comparable representative.
    point = point + ((mean_c - point) @ direction) * direction
    direction = _oriented(P[inliers][0], segments[inliers][0], point, direction)
    r_px = projection_residuals(P[inliers], segments[inliers], point, direction)
    residual_px = float(np.sqrt(np.mean(r_px ** 2)))
    r_plane = used[:, :3] @ point + used[:, 3]
    dof = max(len(used) - 4, 1)
    plane_residual = float(np.sqrt(np.sum(r_plane ** 2) / dof))
    distance = float(np.linalg.norm(point - mean_c))
    focal = _focal(P[inliers])
    # A pixel's error moves the plane by about distance / focal length (world units) at the line.
    floor = pixel_sigma * distance / max(focal, 1e-12)
    smallest = float(across[-1]) if len(across) > 1 else 0.0
    sigma = max(plane_residual, floor) / smallest if smallest > 0 else np.inf
    mean_plane = _mean_plane(used)
    plane_angle = _plane_span(used, mean_plane, direction)
    motion_angle = _motion_angle(c, mean_plane)
    endpoints = np.full((2, 3), np.nan)
    t = np.sort(_endpoint_params(P[inliers], segments[inliers], c, point, direction)) if np.isfinite(sigma) else []
    if len(t) >= 2:
        m = min(trim, (len(t) - 2) // 2)
        endpoints = np.stack([point + t[m] * direction, point + t[-1 - m] * direction])
        sigma = max(sigma, _jackknife_sigma(used, endpoints))
    measurable = bool(inliers.sum() >= _min_inliers(inliers) and motion_angle >= min_motion_angle_deg and len(t) >= 2
                      and np.isfinite(sigma) and sigma <= max_relative_sigma * max(distance, 1e-12))
    if not measurable:
        sigma = np.inf
        endpoints = np.full((2, 3), np.nan)
    return Line3D(point, direction, endpoints, measurable, inliers, residual_px, plane_residual, float(sigma),
                  plane_angle, motion_angle, mean_plane)


def _min_inliers(inliers: np.ndarray) -> int:
    """Inliers a measured line needs: two, or four when an observation was dropped as an outlier.

    Three planes of a short track fit some line to within a fraction of the
    pixel noise whatever they saw, so they cannot tell the observation dropped
    from one kept: a track whose last view took a neighbouring edge that
    images nearly on its own line kept that view and dropped a good one. With
    four or more inliers the ones kept outvote the dropped one.
    """
    return _MIN_AFTER_OUTLIERS if not inliers.all() else _MIN_PLANES


def _jackknife_sigma(planes: np.ndarray, endpoints: np.ndarray) -> float:
    """Standard deviation of the line's position at its endpoints from a delete-a-group jackknife of its views.

    The planes, in frame order, are split into `_JACKKNIFE_GROUPS` runs; the line is
    intersected again without each run in turn, and the spread of those lines
    at the endpoints gives the jackknife variance ``(g - 1) / g * sum |d_i - mean|^2``.
    Runs of neighbouring views rather than single ones, because the errors
    this is for are shared by neighbouring views: an edge that blends with a
    parallel edge a pixel or two away in part of the sequence tilts the line,
    while the planes still fit it to within the pixel noise. The worse
    endpoint counts, because a tilt shows there. Zero with fewer than three
    planes (nothing to leave out).
    """
    g = min(_JACKKNIFE_GROUPS, len(planes))
    if g < 3:
        return 0.0
    shifts = []
    for run in np.array_split(np.arange(len(planes)), g):
        direction, point, _, _ = intersect_planes(np.delete(planes, run, axis=0))
        q = endpoints - point
        shifts.append(q - np.outer(q @ direction, direction))
    shifts = np.asarray(shifts)  # (g, 2, 3)
    spread = ((shifts - shifts.mean(axis=0)) ** 2).sum(axis=(0, 2))
    return float(np.sqrt((g - 1) / g * spread.max()))


def _oriented(P: np.ndarray, segment: np.ndarray, point: np.ndarray, direction: np.ndarray) -> np.ndarray:
    # The direction whose image runs from the first observation's first endpoint to its second.
    a = P @ np.append(point, 1.0)
    b = P @ np.append(point + direction, 1.0)
    step = b[:2] / b[2] - a[:2] / a[2]
    return direction if step @ (segment[2:] - segment[:2]) >= 0 else -direction


def _focal(P: np.ndarray) -> float:
    # P[:, :3] = lam K R with K[2, 2] = 1 and R's rows unit: lam is its third row's norm, fx fy = det / lam^3.
    m = P[:, :, :3]
    lam = np.linalg.norm(m[:, 2], axis=1)
    return float(np.mean(np.sqrt(np.abs(np.linalg.det(m)) / lam ** 3)))


def _mean_plane(planes: np.ndarray) -> np.ndarray:
    # Normals may come with either sign: orient them along the first before averaging.
    sign = np.sign(planes[:, :3] @ planes[0, :3])
    sign[sign == 0] = 1
    p = (planes * sign[:, None]).mean(axis=0)
    return p / np.linalg.norm(p[:3])


def _plane_span(planes: np.ndarray, mean: np.ndarray, direction: np.ndarray) -> float:
    # The normals turn about the line: their angles in the plane across it, from the mean normal.
    b1 = mean[:3] - (mean[:3] @ direction) * direction
    b1 /= np.linalg.norm(b1)
    b2 = np.cross(direction, b1)
    n = planes[:, :3] * np.where(planes[:, :3] @ mean[:3] < 0, -1.0, 1.0)[:, None]
    theta = np.degrees(np.arctan2(n @ b2, n @ b1))
    return float(np.ptp(theta))


def _motion_angle(centres: np.ndarray, plane: np.ndarray) -> float:
    spread = centres - centres.mean(axis=0)
    if len(centres) < 2 or not np.any(spread):
        return 0.0
    motion = np.linalg.svd(spread, full_matrices=False)[2][0]
    return float(np.degrees(np.arcsin(min(1.0, abs(motion @ plane[:3])))))


def _endpoint_params(P, segments, centres, point, direction) -> np.ndarray:
    """Parameters along the line of the points nearest the rays through every observed endpoint."""
    px = segments.reshape(-1, 2)
    M = np.repeat(P[:, :, :3], 2, axis=0)
    rays = np.linalg.solve(M, np.concatenate([px, np.ones((len(px), 1))], axis=1)[..., None])[..., 0]
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    c = np.repeat(centres, 2, axis=0)
    # Closest points of two lines: point + t direction and c + s ray.
    w = point - c
    b = rays @ direction
    denom = 1.0 - b ** 2
    t = (b * np.einsum("ij,ij->i", rays, w) - w @ direction) / np.where(denom > 1e-12, denom, np.nan)
    return t[np.isfinite(t)]
