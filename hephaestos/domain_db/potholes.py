"""Matching bright blobs to the pothole model, and seed 001's PotResult.

Seed 001 (3.4.3) accepts a blob as a simulated pothole when "its image size
falls within the error range established from the physical parameters of the
camera" and it passes "the ellipsoid pattern" check. Here the expected image
is exact: each blob's ellipse centre is taken to be the centre of the image
ellipse of a model circle (``locate_circle``: the circle's own centre
projects elsewhere), and the blob is compared with the ellipse that circle
must make (``expected_ellipse``). The comparison is a set of named columns,
one value per blob (:class:`PotholeMatch`), which become the facts of the
rule file ``rules/potholes.yaml``; :func:`match_potholes` also applies a
default decision with the model's size tolerance, so that the module works
on its own, and :class:`PotResult` answers seed 001's three questions
(isPresent, getDistance in feet, getResult: the world position).

This module lives in ``domain_db`` because it needs the camera and the
pothole model; it reads blobs as measured by :mod:`hephaestos.vision.blobs`
(``vision`` itself knows nothing of cameras).

Columns of :class:`PotholeMatch` (index ``i`` is blob ``i`` of the Blobs):

====================  ==========================================================
``located``           the blob centre's ray meets the model's plane in front of
                      the camera and the located circle is wholly in front
``world_x_mm``        located circle centre, world x (mm; NaN if not located)
``world_y_mm``        ... world y
``distance_mm``       horizontal distance from the point below the camera
``ahead_mm``          ... its component along the camera's heading
``expected_major_px`` semi-major axis of the model's ellipse there (px)
``expected_minor_px`` semi-minor axis (px)
``expected_angle``    direction of its major axis (degrees, [0, 180))
``expected_aspect``   expected minor / major (1: seen from straight above)
``major_ratio``       blob semi-major / expected semi-major
``minor_ratio``       blob semi-minor / expected semi-minor
``area_ratio``        blob area / expected ellipse area
``aspect_ratio``      blob aspect (minor / major) / expected aspect
``angle_error``       |blob angle - expected angle| wrapped to [0, 90] degrees;
                      meaningless when ``expected_aspect`` is near 1
``centre_offset_px``  how far the circle centre's image lies from the ellipse
                      centre: the error of taking one for the other
``fill_ratio``        blob area / (pi a b) of its own moments (1: an ellipse)
``touches_border``    the blob reaches the image edge
``expected_inside``   the expected ellipse lies inside the image, or pokes out
                      so little that the cut moves its centroid by at most
                      half a pixel: a blob touching the edge is then not cut off
``is_pothole``        the default decision (:func:`match_potholes`)
====================  ==========================================================
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from hephaestos.domain_db.camera import PinholeCamera
from hephaestos.domain_db.conics import expected_ellipse, locate_circle
from hephaestos.domain_db.models import PotholeModel

__all__ = ["MatchCriteria", "PotResult", "PotholeBlob", "PotholeMatch", "ground_mask", "match_potholes",
           "pot_result", "MM_PER_FT"]

MM_PER_FT = 304.8
_GRAIN_PX = 0.5  # half a pixel: the grain of a position read from the pixel grid


class MatchCriteria(BaseModel):
    """The default decision of :func:`match_potholes`; the rule file may decide otherwise."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    size_tolerance: float | None = Field(
        None, gt=0, lt=1, description="Largest |axis ratio - 1|; default the model's size_tolerance.")
    max_angle_error: float = Field(20.0, ge=0, le=90, description="Largest angle error (degrees) ...")
    angle_below_aspect: float = Field(0.8, gt=0, le=1, description="... checked only when expected_aspect < this.")
    min_fill: float = Field(0.85, gt=0, le=1, description="Smallest fill ratio (a filled ellipse has 1).")
    max_fill: float = Field(1.10, ge=1, description="Largest fill ratio.")
    reject_border: bool = Field(
        True, description="Reject blobs that touch the image edge where the expected ellipse is not wholly inside.")
    min_expected_minor_px: float = Field(
        3.0, ge=0, description="Smallest semi-minor axis (px) of the model's ellipse at which a blob is verified.")


@dataclass(frozen=True)
class PotholeMatch:
    """Per-blob comparison with the pothole model; see the module notes for each column."""

    located: np.ndarray
    world_x_mm: np.ndarray
    world_y_mm: np.ndarray
    distance_mm: np.ndarray
    ahead_mm: np.ndarray
    expected_major_px: np.ndarray
    expected_minor_px: np.ndarray
    expected_angle: np.ndarray
    expected_aspect: np.ndarray
    major_ratio: np.ndarray
    minor_ratio: np.ndarray
    area_ratio: np.ndarray
    aspect_ratio: np.ndarray
    angle_error: np.ndarray
    centre_offset_px: np.ndarray
    fill_ratio: np.ndarray
    touches_border: np.ndarray
    expected_inside: np.ndarray
    is_pothole: np.ndarray

    def __len__(self) -> int:
        return len(self.located)

    def columns(self) -> dict[str, np.ndarray]:
        """The columns by name, in the order of the module notes."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def facts(self) -> list[dict[str, float | bool | None]]:
        """One plain dict per blob (``blob`` its index), NaN as None: facts for the rule engine."""
        cols = self.columns()
        out = []
        for i in range(len(self)):  # building records for the engine, not measuring
            row: dict[str, float | bool | None] = {"blob": i}
            for name, col in cols.items():
                v = col[i].item()
                row[name] = None if isinstance(v, float) and not np.isfinite(v) else v
            out.append(row)
        return out


class PotholeBlob(BaseModel):
    """The blob a PotResult rests on: its measurements and its match columns."""

    model_config = ConfigDict(extra="forbid")

    index: int = Field(..., description="Index of the blob in its Blobs.")
    area: int
    centroid_x: float
    centroid_y: float
    semi_major: float
    semi_minor: float
    angle: float
    expected_major_px: float
    expected_minor_px: float
    major_ratio: float
    minor_ratio: float
    angle_error: float
    centre_offset_px: float
    fill_ratio: float


class PotResult(BaseModel):
    """Seed 001's PotResult (4.2): is a pothole present, how far, where.

    The field ``present`` is written ``is_present`` in JSON; the methods
    keep the seed's names in Python's spelling: :meth:`is_present`,
    :meth:`get_distance` (feet) and :meth:`get_result` (world x, y in mm).
    With several potholes in view the nearest is reported and
    ``n_potholes`` counts them all.
    """

    model_config = ConfigDict(populate_by_name=True, extra="forbid")

    present: bool = Field(..., alias="is_present", serialization_alias="is_present")
    distance_ft: float | None = Field(None, description="Horizontal distance from below the camera (ft).")
    distance_m: float | None = Field(None, description="The same in metres.")
    world_x_mm: float | None = None
    world_y_mm: float | None = None
    n_potholes: int = Field(0, ge=0)
    blob: PotholeBlob | None = None

    def is_present(self) -> bool:
        """Whether a pothole is in view (seed 001: isPresent)."""
        return self.present

    def get_distance(self) -> float | None:
        """Distance of the pothole from the camera, in feet (seed 001: getDistance); None when absent."""
        return self.distance_ft

    def get_result(self) -> tuple[float, float] | None:
        """World (x, y) of the pothole's centre in mm (seed 001: getResult); None when absent."""
        if not self.present:
            return None
        return (float(self.world_x_mm), float(self.world_y_mm))

    def model_dump_json(self, **kwargs) -> str:  # noqa: D102 - JSON uses the seed's field name
        kwargs.setdefault("by_alias", True)
        return super().model_dump_json(**kwargs)


def _wrap90(d: np.ndarray) -> np.ndarray:
    d = np.abs(np.asarray(d, float)) % 180.0
    return np.minimum(d, 180.0 - d)


def _cut_shift(poke, half) -> np.ndarray:
    """How far cutting an ellipse ``poke`` px deep moves its area's centroid (px), its half extent ``half`` px.

    Along the cut's normal the ellipse is a unit circle scaled by ``half``
    (an affine map keeps area ratios and centroids): the cap cut off at
    depth ``t = poke / half`` has half-angle ``acos(1 - t)``, area
    ``theta - sin cos`` and first moment ``2/3 sin^3``, so the rest's
    centroid moves by ``2/3 sin^3 / (pi - cap)`` half extents.
    """
    t = np.clip(np.asarray(poke, float) / np.maximum(half, 1e-9), 0.0, 2.0)
    theta = np.arccos(1.0 - t)
    cap = theta - np.sin(theta) * np.cos(theta)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(t >= 2.0, np.inf, half * (2.0 / 3.0) * np.sin(theta) ** 3 / (np.pi - cap))


def _inside_image(centre, a, b, angle, width: int, height: int) -> np.ndarray:
    """Whether ellipses lie inside the image ``[-0.5, width - 0.5]`` x ``[-0.5, height - 0.5]``, within a pixel's grain.

    An ellipse poking past an edge is cut there; what the cut takes away
    moves the centroid of the rest inward (:func:`_cut_shift`). While that
    shift is at most half a pixel, the grain of a position read from the
    pixel grid, the blob's centre, on which its location rests, is as good
    as a whole ellipse's, and the ellipse counts as inside: a pothole
    grazing the edge whose located centre is a few mm off (seed 5006,
    1280x960, frame 17: 2 px out) is no cut pothole. That is about 2 px for
    an ellipse 15-60 px across the edge, 0.5 px for one of a few px.
    """
    th = np.radians(angle)
    # Half extents of an ellipse's bounding box: sqrt(a^2 cos^2 + b^2 sin^2) and the like.
    half_w = np.sqrt((a * np.cos(th)) ** 2 + (b * np.sin(th)) ** 2)
    half_h = np.sqrt((a * np.sin(th)) ** 2 + (b * np.cos(th)) ** 2)
    cx, cy = centre[:, 0], centre[:, 1]
    with np.errstate(invalid="ignore"):
        pokes = [np.maximum(-0.5 - (cx - half_w), 0.0), np.maximum(cx + half_w - (width - 0.5), 0.0),
                 np.maximum(-0.5 - (cy - half_h), 0.0), np.maximum(cy + half_h - (height - 0.5), 0.0)]
        sx = _cut_shift(pokes[0], half_w) + _cut_shift(pokes[1], half_w)
        sy = _cut_shift(pokes[2], half_h) + _cut_shift(pokes[3], half_h)
        grain = np.maximum(pokes[0], pokes[1]) <= 0.5  # the old half pixel, whatever the shift
        grain_y = np.maximum(pokes[2], pokes[3]) <= 0.5
        return (np.hypot(np.where(grain, 0.0, sx), np.where(grain_y, 0.0, sy)) <= _GRAIN_PX) & np.isfinite(cx + cy)


def ground_mask(camera: PinholeCamera, z: float = 0.0) -> np.ndarray:
    """The pixels that see the plane ``z`` in front of the camera: ``(height, width)`` bool.

    Above the plane's horizon (the sky, a treeline) nothing lies on the
    ground, nor does a shadow on it: the blob finder's light of the shadows
    reads only these pixels (``find_bright_blobs(ground=...)``). The rays are
    those of the ideal camera: a ray's height component is affine in the
    ideal pixel, so three rays give it for every pixel.
    """
    h, w = camera.height, camera.width
    # d_z of the ray through ideal pixel (u, v) is affine in (u, v): three rays give it everywhere.
    corners = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    K_inv = np.linalg.inv(camera.K)
    d = (np.column_stack([corners, np.ones(3)]) @ K_inv.T) @ camera.R  # unnormalised world directions
    dz0, du, dv = d[0, 2], d[1, 2] - d[0, 2], d[2, 2] - d[0, 2]
    if camera.has_distortion:
        uv = camera.undistort_points(np.stack(np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float)),
                                              axis=-1).reshape(-1, 2)).reshape(h, w, 2)
        u, v = uv[..., 0], uv[..., 1]
    else:
        u, v = np.arange(w, dtype=float)[None, :], np.arange(h, dtype=float)[:, None]
    dz = dz0 + du * u + dv * v
    # The ray meets the plane ahead when it heads toward it from the camera's side.
    return np.broadcast_to((z - camera.C[2]) * dz > 0, (h, w)).copy()


def match_potholes(blobs, camera: PinholeCamera, model: PotholeModel, *,
                   criteria: MatchCriteria | None = None) -> PotholeMatch:
    """Compare each blob with the image the pothole model would make where the blob is (seed 001, 3.4.3).

    Parameters
    ----------
    blobs : hephaestos.vision.blobs.Blobs
        Measured blobs (``centroid``, ``semi_major``, ``semi_minor``,
        ``angle``, ``area``, ``fill_ratio``, ``touches_border``).
    camera : PinholeCamera
        The camera and its pose. With lens distortion the blob centres are
        undistorted first; the axes are compared as measured (distortion
        changes them little near the centre of the image).
    model : PotholeModel
        The circle on the ground (diameter, plane height, size tolerance).
    criteria : MatchCriteria, optional
        The default decision's thresholds.

    Returns
    -------
    PotholeMatch
        Columns per blob; ``is_pothole`` is True where the blob is located,
        both axis ratios are within the size tolerance, the fill ratio is in
        range, the angle agrees (when the expected ellipse is elongated) and,
        by default, the blob does not touch the image border, unless the
        expected ellipse lies wholly inside the image (then it is not cut),
        and the model's ellipse there is at least ``min_expected_minor_px``
        wide: far toward the horizon a 2 ft circle images as a sliver a few px
        across, whose measured width is the blur's, the 3 px opening's and the
        pixel grid's rather than the object's, so that the match cannot tell
        it from a scrap of lane line or texture (a blob whose width is 2 px is
        as much a pothole seen from far as the end of a lane line).
    """
    crit = criteria or MatchCriteria()
    tol = crit.size_tolerance if crit.size_tolerance is not None else model.size_tolerance
    r = 0.5 * model.diameter_mm
    z = model.plane_z_mm
    centre = np.asarray(blobs.centroid, float).reshape(-1, 2)
    if np.any(camera.distortion != 0) and len(centre):
        centre = camera.undistort_points(centre)
    world = locate_circle(camera, centre, r, z=z)
    ok_world = np.isfinite(world).all(axis=1)
    exp = expected_ellipse(camera, np.where(ok_world[:, None], world, 0.0), r, z=z)
    located = ok_world & exp.in_front
    e = exp.ellipse
    nan = np.where(located, 1.0, np.nan)
    a_exp, b_exp = e.semi_major * nan, e.semi_minor * nan
    a, b = np.asarray(blobs.semi_major, float), np.asarray(blobs.semi_minor, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        major_ratio, minor_ratio = a / a_exp, b / b_exp
        area_ratio = np.asarray(blobs.area, float) / (np.pi * a_exp * b_exp)
        aspect_exp = b_exp / a_exp
        aspect_ratio = (b / a) / aspect_exp
    angle_error = _wrap90(np.asarray(blobs.angle, float) - e.angle) * nan
    wx, wy = world[:, 0] * nan, world[:, 1] * nan
    dx, dy = wx - camera.C[0], wy - camera.C[1]
    heading = camera.R[2, :2]
    heading = heading / max(np.linalg.norm(heading), 1e-12)
    fill = np.asarray(blobs.fill_ratio, float)
    border = np.asarray(blobs.touches_border, bool)
    with np.errstate(invalid="ignore"):
        decided = (located & (b_exp >= crit.min_expected_minor_px)
                   & (np.abs(major_ratio - 1) <= tol) & (np.abs(minor_ratio - 1) <= tol)
                   & (fill >= crit.min_fill) & (fill <= crit.max_fill)
                   & ((aspect_exp >= crit.angle_below_aspect) | (angle_error <= crit.max_angle_error)))
    inside = _inside_image(e.centre, a_exp, b_exp, np.where(located, e.angle, 0.0), camera.width, camera.height)
    if crit.reject_border:
        decided &= ~border | inside
    return PotholeMatch(
        located=located, world_x_mm=wx, world_y_mm=wy, distance_mm=np.hypot(dx, dy),
        ahead_mm=dx * heading[0] + dy * heading[1],
        expected_major_px=a_exp, expected_minor_px=b_exp, expected_angle=e.angle * nan, expected_aspect=aspect_exp,
        major_ratio=major_ratio, minor_ratio=minor_ratio, area_ratio=area_ratio, aspect_ratio=aspect_ratio,
        angle_error=angle_error, centre_offset_px=exp.centre_offset * nan, fill_ratio=fill, touches_border=border,
        expected_inside=inside, is_pothole=decided,
    )


def pot_result(blobs, match: PotholeMatch) -> PotResult:
    """The PotResult of a matched frame: the nearest accepted pothole, or none."""
    idx = np.flatnonzero(match.is_pothole)
    if not len(idx):
        return PotResult(present=False, n_potholes=0)
    i = int(idx[np.argmin(match.distance_mm[idx])])
    d = float(match.distance_mm[i])
    blob = PotholeBlob(
        index=i, area=int(blobs.area[i]), centroid_x=float(blobs.centroid[i, 0]),
        centroid_y=float(blobs.centroid[i, 1]), semi_major=float(blobs.semi_major[i]),
        semi_minor=float(blobs.semi_minor[i]), angle=float(blobs.angle[i]),
        expected_major_px=float(match.expected_major_px[i]), expected_minor_px=float(match.expected_minor_px[i]),
        major_ratio=float(match.major_ratio[i]), minor_ratio=float(match.minor_ratio[i]),
        angle_error=float(match.angle_error[i]), centre_offset_px=float(match.centre_offset_px[i]),
        fill_ratio=float(match.fill_ratio[i]),
    )
    return PotResult(present=True, distance_ft=d / MM_PER_FT, distance_m=d / 1000.0,
                     world_x_mm=float(match.world_x_mm[i]), world_y_mm=float(match.world_y_mm[i]),
                     n_potholes=len(idx), blob=blob)
