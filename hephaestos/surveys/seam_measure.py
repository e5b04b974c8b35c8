"""Single-image measurement of confirmed seams: their image lines back-projected onto the seam's face (seed 000, 3.6).

A seam survey's confirmed hypothesis names the image lines that support it. Each
of them lies, in the scene, on the face the seam lies on (:func:`hephaestos.domain_db.seam_planes.seam_plane`:
for a fillet at a stiffener's foot, the groundplate's top), so the rays through
its endpoints meet that plane at the measured seam. The lines' fitted pixel
uncertainty (``sigma_slope``, ``sigma_intercept``: seed 000, eqs. 6.11-6.12) is
propagated through the ray-plane intersection by its Jacobian (first order,
:mod:`hephaestos.geometry.plane_measure`), and the lines of one seam are combined
by weighted least squares in the plane. The result is the measured seam's 3-D
endpoints in the workpiece frame (mm), its offset and angle from the model's seam,
and their standard deviations.

What the uncertainty covers: the scatter of the fitted line's pixels about it.
Not covered: a bias of the edge's position in the image (blur, the detector), the
pose and calibration of the camera, and the ends of the seam along its path (an
image line ends where its support ends, not where the seam does). One such bias is
flagged: where the model puts another edge parallel beside the seam, closer than
the detector resolves two edges (``crowded``), the two pull each other's detected
positions, or the rules took the neighbour's line for the seam's.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field

from hephaestos.geometry.frames import CROWD_REACH_PX, parallel_beside
from hephaestos.geometry.plane_measure import (
    fit_centroid,
    fit_plane_line,
    line_endpoint_covariance,
    plane_line_coordinates,
    plane_points_and_jacobians,
)
from hephaestos.models import Hypothesis, Line, LineDrawing

__all__ = ["SeamMeasurement", "measure_seams", "line_covariance", "EDGE_FLOOR_PX"]

EDGE_FLOOR_PX = 0.5
"""Bias of an edge's detected position that its fit's scatter does not show (px): the detected lines of
rendered workpieces lie up to about 0.4 px off the true edges (benchmarks/bench_single_image.py), many
times their fitted sigma. It makes the ``*_total_mm`` uncertainties and decides which lines disagree."""
NEIGHBOUR_ANGLE_DEG = 3.0  # a model edge this parallel to the seam's, beside it, is its neighbour
SIDE_EPS_PX = 0.25  # a line this far from the model seam lies on one side of it (the rules' side epsilon)
TRIM_PX = 3 * EDGE_FLOOR_PX  # supporting lines whose endpoints the joint fit misses by more disagree


class SeamMeasurement(BaseModel):
    """A confirmed seam measured from one image on the plane of its face (mm, degrees, workpiece frame)."""

    hypothesis: int = Field(..., description="Id of the confirmed hypothesis measured.")
    seam: str = Field(..., description="Seam code of the workpiece.")
    plane_part: str = Field(..., description="The part whose face the lines were back-projected onto.")
    plane_normal: list[float] = Field(..., description="Unit normal of that face's plane (toward the camera).")
    plane_point_mm: list[float] = Field(..., description="A point of the plane (the seam path's first point).")
    endpoints_mm: list[float] = Field(
        ..., description="[x1, y1, z1, x2, y2, z2]: the measured seam on the plane, between the extreme points of its "
        "supporting lines along the model seam.")
    model_segment_mm: list[float] = Field(..., description="[x1, y1, z1, x2, y2, z2]: the model seam's path ends.")
    offset_mm: float = Field(
        ..., description="Signed distance of the measured seam from the model seam's line at the middle of the "
        "measured one, in the plane, toward across_mm.")
    angle_deg: float = Field(..., description="Angle of the measured seam to the model seam in the plane.")
    deviation_mm: float = Field(
        ..., description="Largest distance of the measured endpoints from the model seam's line.")
    sigma_offset_mm: float = Field(..., description="Standard deviation of offset_mm (from the lines' pixel fit).")
    sigma_angle_deg: float = Field(..., description="Standard deviation of angle_deg.")
    sigma_endpoints_mm: list[float] = Field(..., description="Standard deviation of each endpoint across the seam.")
    mm_per_px: float = Field(..., description="Mean scale across the seam on the plane: mm per px of an image "
                             "line's displacement along its normal.")
    sigma_offset_total_mm: float = Field(
        ..., description="sigma_offset_mm with the edge-position floor (EDGE_FLOOR_PX px times mm_per_px) added in "
        "quadrature: the uncertainty to judge the offset by.")
    sigma_endpoints_total_mm: list[float] = Field(..., description="sigma_endpoints_mm with the same floor.")
    across_mm: list[float] = Field(..., description="Unit direction in the plane across the model seam.")
    lines: list[int] = Field(..., description="The supporting lines measured.")
    left_out: list[int] = Field(
        default_factory=list, description="Supporting lines left out: they disagreed with the others by more than "
        "3 EDGE_FLOOR_PX, and lay farthest from the model seam.")
    uncertainty: Literal["fit", "rms"] = Field(
        ..., description="fit: from the lines' sigma_slope and sigma_intercept; rms: some line had none (a guided "
        "line), and its fit_rms and pixel count stood in (sigma = rms / sqrt(n) at the centroid).")
    neighbour_px: float | None = Field(
        None, description="Image distance (px) of the nearest other model edge that runs beside the seam, within "
        "NEIGHBOUR_ANGLE_DEG of it (a stiffener's top edge beside its foot, a wall's edge); None when none does or "
        "no expected drawing was given.")
    crowded: bool = Field(
        False, description="neighbour_px is within CROWD_REACH_PX (6 px, three times the blur): the two edges pull "
        "each other's detected positions, or the neighbour's line was taken for the seam's, by more than the sigmas "
        "say (docs/benchmarks.md, 'Seams measured from one image').")
    method: Literal["jacobian"] = Field(
        "jacobian", description="How the pixel uncertainty reached the plane: first order, through the Jacobian of the "
        "ray-plane intersection.")


def measure_seams(hypotheses: Iterable[Hypothesis], drawings: Iterable[LineDrawing | None], camera, workpiece,
                  expected=None) -> list[SeamMeasurement]:
    """The confirmed seam hypotheses measured on their faces' planes from their supporting lines.

    Parameters
    ----------
    hypotheses : iterable of Hypothesis
    drawings : iterable of LineDrawing or None
        Where the supporting lines are (the hypothesis run's drawing, the guided lines).
    camera : hephaestos.domain_db.PinholeCamera
        The camera in whose pixels the lines are (ideal ones for a camera without distortion;
        with distortion the endpoints are undistorted first, and their uncertainty is taken
        as it is: the lens's local scale is within a few percent of 1).
    workpiece : Workpiece
        The model: the seams' paths and the faces of their parts.
    expected : ExpectedLines, optional
        The model's visible edges in the image (``segments``, ``seam``), whose
        neighbours of each seam give ``neighbour_px`` and ``crowded``.

    Returns
    -------
    list of SeamMeasurement
        One per confirmed hypothesis of a straight seam with measurable supporting lines.
    """
    from hephaestos.domain_db.seam_planes import seam_plane

    by_id: dict[int, Line] = {ln.id: ln for d in drawings if d is not None for ln in d.lines}
    M = camera.R.T @ np.linalg.inv(camera.K)
    out = []
    for h in hypotheses:
        if h.status != "confirmed" or not h.seam:
            continue
        lines = [by_id[i] for i in h.supporting_lines if i in by_id and by_id[i].length > 0]
        if not lines:
            continue
        try:
            plane = seam_plane(workpiece, h.seam, camera.C)
        except (KeyError, ValueError):  # a seam the model cannot place on one face: not measured
            continue
        m = _measure(h, lines, camera, M, plane)
        if m is not None:
            neighbour = None if expected is None else _neighbour_px(expected, h.seam)
            m.neighbour_px, m.crowded = neighbour, neighbour is not None and neighbour <= CROWD_REACH_PX
            out.append(m)
    return out


def _neighbour_px(expected, seam: str) -> float | None:
    """Image distance (px) of the nearest other model edge running parallel beside the pieces of ``seam``."""
    own = np.array([s == seam for s in expected.seam], bool)
    if not own.any() or own.all():
        return None
    beside, ends = parallel_beside(expected.segments[own], expected.segments[~own], max_angle_deg=NEIGHBOUR_ANGLE_DEG)
    far = np.abs(ends).max(axis=-1)
    # Nearer than half a pixel, a piece is the seam's own edge in another part's outline.
    distance = far[beside & (far > 0.5)]
    return float(distance.min()) if distance.size else None


def _measure(h: Hypothesis, lines: list[Line], camera, M: np.ndarray, plane) -> SeamMeasurement | None:
    """``h`` measured from ``lines`` on ``plane``; lines that disagree left out one by one (None: none measurable)."""
    segs = np.array([[ln.x1, ln.y1, ln.x2, ln.y2] for ln in lines], float)
    per_line = [line_covariance(ln) for ln in lines]
    covs, normals = np.array([c for c, _, _ in per_line]), np.array([n for _, n, _ in per_line])
    kinds = [k for _, _, k in per_line]
    pixels = segs.reshape(-1, 2)
    if camera.has_distortion:
        pixels = camera.undistort_points(pixels)
    points, jac = plane_points_and_jacobians(M, camera.C, pixels, plane.point, plane.normal)
    points, jac = points.reshape(-1, 2, 3), jac.reshape(-1, 2, 3, 2)
    keep = np.isfinite(points).all(axis=(1, 2)) & np.isfinite(covs).all(axis=(1, 2))
    keep &= np.linalg.eigvalsh(np.where(keep[:, None, None], covs, 1.0)).min(axis=1) > 0
    while keep.any():
        t, w, g, _, _ = plane_line_coordinates(points[keep], jac[keep], normals[keep], plane.path, plane.normal)
        px_off = w / np.abs(g)  # each endpoint's distance from the model seam, in image px
        # a line lies on a side when both its ends do: one that crosses the model seam (a neighbour's edge at
        # an angle, or the seam itself slightly turned) is no bead edge
        sides = np.where(px_off.min(axis=1) > SIDE_EPS_PX, 1, np.where(px_off.max(axis=1) < -SIDE_EPS_PX, -1, 0))
        fit = fit_plane_line(points[keep], jac[keep], normals[keep], covs[keep], plane.path, plane.normal, sides)
        resid = (w - (fit.offset_at(t))) / np.abs(g)  # px across the seam
        two_sided = (sides > 0).any() and (sides < 0).any()  # a bead's two edges: they differ by its width
        if keep.sum() == 1 or two_sided or np.abs(resid).max() <= TRIM_PX:
            break
        # lines that disagree (one a merge of the seam with another edge): the one farthest from the model goes
        keep[np.flatnonzero(keep)[np.abs(px_off).max(axis=1).argmax()]] = False
    if not keep.any():
        return None
    used = [ln for ln, k in zip(lines, keep) if k]
    scale = float(np.abs(g).mean())
    rel = fit.endpoints - plane.path[0]
    dist = np.linalg.norm(rel - np.outer(rel @ fit.along, fit.along), axis=1)
    floor = EDGE_FLOOR_PX * scale
    return SeamMeasurement(
        hypothesis=h.id, seam=h.seam, plane_part=plane.part, plane_normal=_floats(plane.normal),
        plane_point_mm=_floats(plane.point), endpoints_mm=_floats(fit.endpoints), model_segment_mm=_floats(plane.path),
        offset_mm=fit.offset, angle_deg=fit.angle_deg, deviation_mm=float(dist.max()), sigma_offset_mm=fit.sigma_offset,
        sigma_angle_deg=fit.sigma_angle_deg, sigma_endpoints_mm=_floats(fit.sigma_endpoints),
        mm_per_px=scale, sigma_offset_total_mm=float(np.hypot(fit.sigma_offset, floor)),
        sigma_endpoints_total_mm=_floats(np.hypot(fit.sigma_endpoints, floor)),
        across_mm=_floats(fit.across), lines=[ln.id for ln in used],
        left_out=[ln.id for ln, k in zip(lines, keep) if not k],
        uncertainty="rms" if "rms" in [k for k, u in zip(kinds, keep) if u] else "fit",
    )


def line_covariance(line: Line) -> tuple[np.ndarray, np.ndarray, str]:
    """Covariance (px^2) of a line's endpoints across it, its unit normal, and where it came from (``fit``/``rms``).

    ``fit`` (a detected line): the slope's ``sigma_slope``; at the centroid the dependent
    variable's ``sigma_c = fit_rms sqrt((1 + a^2) / (N - 2))`` (the fit's residual variance
    over its weights, ``N = n_pixels``); the centroid itself from ``sigma_intercept``
    (:func:`~hephaestos.geometry.plane_measure.fit_centroid`: the fit's weighted centroid, which
    the pixel moments, unweighted, are not). Of the fit's two forms (``y = a x + b``,
    ``x = a y + b``) the one whose centroid falls nearer the segment's middle. ``rms`` (a line
    without these, e.g. a guided one): ``fit_rms / sqrt(n)`` at its middle and the angle's
    ``fit_rms / sqrt(n L^2 / 12)``, ``n`` its pixel count (else its length in px).
    """
    a = line.attributes
    seg = np.array([line.x1, line.y1, line.x2, line.y2], float)
    middle = 0.5 * (seg[:2] + seg[2:])
    length = line.length
    fitted = [a.sigma_slope, a.sigma_intercept, a.fit_rms]
    if None not in fitted and np.isfinite(fitted).all() and a.n_pixels and a.n_pixels > 2:
        best = None
        for steep in (False, True):
            d = seg[2:] - seg[:2]
            if d[1 if steep else 0] == 0:
                continue
            slope = d[0] / d[1] if steep else d[1] / d[0]
            sigma_c = a.fit_rms * np.sqrt((1.0 + slope * slope) / (a.n_pixels - 2.0))
            mid = middle[1 if steep else 0]
            mu = fit_centroid(a.sigma_slope, a.sigma_intercept, sigma_c, mid)
            if mu is not None and (best is None or abs(mu - mid) < best[0]):
                best = (abs(mu - mid), steep, sigma_c, mu)
        if best is not None and best[0] <= length:
            cov, normal = line_endpoint_covariance(seg, a.sigma_slope, best[2], best[3], best[1])
            return cov, normal, "fit"
    rms = a.fit_rms if a.fit_rms is not None else np.nan
    n = float(a.n_pixels) if a.n_pixels else max(length, 3.0)
    var_c, var_angle = rms * rms / n, rms * rms / (n * length * length / 12.0)
    tau = np.array([-0.5, 0.5]) * length
    cov = var_c + np.outer(tau, tau) * var_angle
    return cov, np.array([seg[1] - seg[3], seg[2] - seg[0]]) / length, "rms"


def _floats(a) -> list[float]:
    return [float(v) for v in np.asarray(a, float).reshape(-1)]

