"""Typed records of the domain database (seed 000, 6.2 and figure 6.3: the DDB).

These pydantic models are what the database stores and what YAML fixtures
hold: workpieces made of parts and weld seams, cameras, camera poses,
lighting conditions, pothole models and named rule-parameter sets.

Units and frames: world coordinates in millimetres,
right-handed, z up from the groundplate surface (the top face of a
groundplate lies at z = 0 in the bundled fixtures); pixels with x to the
right, y down, origin at the centre of the top-left pixel; angles in degrees.
"""

from __future__ import annotations

import math
from enum import Enum
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from hephaestos.domain_db.calibration_report import (
    CalibrationReport,
    CalibrationView,
    Chessboard,
    ParameterStd,
    RejectedImage,
)

__all__ = [
    "Point3",
    "PartKind",
    "SeamType",
    "Box",
    "Part",
    "Seam",
    "Workpiece",
    "PinholeIntrinsics",
    "Distortion",
    "ThesisCameraModel",
    "Chessboard",
    "CalibrationView",
    "RejectedImage",
    "ParameterStd",
    "CalibrationReport",
    "Camera",
    "Pose",
    "Lighting",
    "PotholeModel",
    "RuleParameter",
    "RuleParameterSet",
    "FramePose",
    "Trajectory",
    "Fixture",
    "FIXTURE_VERSION",
]

FIXTURE_VERSION = 1
"""Version of the YAML fixture format written by :mod:`hephaestos.domain_db.fixtures`."""

_Finite = Annotated[float, Field(allow_inf_nan=False)]
Point3 = tuple[_Finite, _Finite, _Finite]
"""A point in the world or workpiece frame, millimetres."""

_Code = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")]


class _Record(BaseModel):
    # Unknown keys in a fixture are typing mistakes, not extensions: refuse them.
    model_config = ConfigDict(extra="forbid")


class PartKind(str, Enum):
    """The object models of the ship-section workpieces (seed 000, 7.1)."""

    groundplate = "groundplate"
    plate = "plate"
    stiffener = "stiffener"
    t_strut = "t_strut"
    l_strut = "l_strut"
    bracket = "bracket"
    wall = "wall"


class SeamType(str, Enum):
    """Weld seam types: fillet (T-joint), butt (plates edge to edge), corner (L-joint)."""

    fillet = "fillet"
    butt = "butt"
    corner = "corner"


class Box(_Record):
    """An axis-aligned box, the usual shape of a plate or strut flange."""

    min: Point3 = Field(..., description="Corner with the smallest x, y, z (mm).")
    max: Point3 = Field(..., description="Corner with the largest x, y, z (mm).")

    @model_validator(mode="after")
    def _max_above_min(self) -> "Box":
        if not all(b > a for a, b in zip(self.min, self.max)):
            raise ValueError(f"box max {list(self.max)} must exceed min {list(self.min)} on every axis")
        return self


class Part(_Record):
    """One object model of a workpiece: its 3-D geometry in the workpiece frame.

    The shape is the union of ``boxes`` (each a closed solid), ``faces``
    (planar convex polygons, e.g. from DXF 3DFACEs) and ``edges`` (polylines
    that are drawn but hide nothing, e.g. from DXF LINEs).
    """

    code: _Code = Field(..., description="Part id, unique within its workpiece.")
    kind: PartKind
    description: str = ""
    boxes: list[Box] = Field(default_factory=list)
    faces: list[list[Point3]] = Field(default_factory=list, description="Planar convex polygons (3 or more vertices).")
    edges: list[list[Point3]] = Field(default_factory=list, description="Polylines (2 or more vertices).")

    @field_validator("faces")
    @classmethod
    def _faces_have_three_vertices(cls, faces: list[list[Point3]]) -> list[list[Point3]]:
        for i, face in enumerate(faces):
            if len(face) < 3:
                raise ValueError(f"face {i} has {len(face)} vertices; a face needs at least 3")
        return faces

    @field_validator("edges")
    @classmethod
    def _edges_have_two_vertices(cls, edges: list[list[Point3]]) -> list[list[Point3]]:
        for i, edge in enumerate(edges):
            if len(edge) < 2:
                raise ValueError(f"edge {i} has {len(edge)} vertices; an edge needs at least 2")
        return edges

    @model_validator(mode="after")
    def _has_geometry(self) -> "Part":
        if not (self.boxes or self.faces or self.edges):
            raise ValueError(f"part {self.code!r} has no geometry (give boxes, faces or edges)")
        return self


class Seam(_Record):
    """A weld seam: its type, the two parts it joins and its path (mm)."""

    code: _Code = Field(..., description="Seam id, unique within its workpiece.")
    type: SeamType
    parts: tuple[_Code, _Code] = Field(..., description="Codes of the two parts the seam joins.")
    path: list[Point3] = Field(..., min_length=2, description="Polyline of the seam in the workpiece frame.")
    width_mm: float | None = Field(None, gt=0, description="Width of the weld across its path: bead or gap (mm).")
    description: str = ""

    @model_validator(mode="after")
    def _two_distinct_parts(self) -> "Seam":
        if self.parts[0] == self.parts[1]:
            raise ValueError(f"seam {self.code!r} joins part {self.parts[0]!r} to itself")
        return self


class Workpiece(_Record):
    """A workpiece: a code, its parts and its weld seams."""

    code: _Code
    description: str = ""
    parts: list[Part] = Field(..., min_length=1)
    seams: list[Seam] = Field(default_factory=list)

    @model_validator(mode="after")
    def _references_resolve(self) -> "Workpiece":
        codes = [p.code for p in self.parts]
        dupes = sorted({c for c in codes if codes.count(c) > 1})
        if dupes:
            raise ValueError(f"workpiece {self.code!r}: part code(s) {dupes} occur more than once")
        seam_codes = [s.code for s in self.seams]
        dupes = sorted({c for c in seam_codes if seam_codes.count(c) > 1})
        if dupes:
            raise ValueError(f"workpiece {self.code!r}: seam code(s) {dupes} occur more than once")
        known = set(codes)
        for seam in self.seams:
            missing = [c for c in seam.parts if c not in known]
            if missing:
                raise ValueError(f"seam {seam.code!r} joins unknown part(s) {missing}; parts are {sorted(known)}")
        return self

    def part(self, code: str) -> Part:
        """The part with ``code``; KeyError when there is none."""
        for part in self.parts:
            if part.code == code:
                return part
        raise KeyError(code)


class PinholeIntrinsics(_Record):
    """Calibrated intrinsics as the calibration of seed 002 gives them (eq. 2.6).

    ``skew`` is the entry K[0, 1] in pixels. A calibration toolbox that
    reports the skew as a coefficient ``alpha_c`` means ``skew = alpha_c * fx``.
    """

    fx: float = Field(..., gt=0, description="Focal length in x (px).")
    fy: float = Field(..., gt=0, description="Focal length in y (px).")
    cx: _Finite = Field(..., description="Principal point x (px).")
    cy: _Finite = Field(..., description="Principal point y (px).")
    skew: _Finite = Field(0.0, description="K[0, 1] (px).")


class Distortion(_Record):
    """Radial (k1, k2) and tangential (p1, p2) lens distortion (seed 002, 2.11)."""

    k1: _Finite = 0.0
    k2: _Finite = 0.0
    p1: _Finite = 0.0
    p2: _Finite = 0.0


class ThesisCameraModel(_Record):
    """The camera model of seed 000, 2.2, eqs. (2.1)-(2.6).

    ``x_i = kx f / (v - f) * x_p + I0``: focal length ``f``, object distance
    ``v`` along the optical axis, ``kx``/``ky`` pixels per mm on the CCD chip
    and the pixel ``(I0, J0)`` where the optical axis meets the chip.
    """

    focal_length_mm: float = Field(..., gt=0)
    object_distance_mm: float = Field(..., gt=0, description="Distance v of the in-focus plane (mm).")
    kx_px_per_mm: float = Field(..., gt=0, description="Pixels per mm on the chip in x.")
    ky_px_per_mm: float = Field(..., gt=0, description="Pixels per mm on the chip in y.")
    optical_axis_px: tuple[_Finite, _Finite] = Field(..., description="(I0, J0): pixel of the optical axis.")

    @model_validator(mode="after")
    def _object_beyond_focus(self) -> "ThesisCameraModel":
        if self.object_distance_mm <= self.focal_length_mm:
            raise ValueError(
                f"object_distance_mm {self.object_distance_mm} must exceed focal_length_mm "
                f"{self.focal_length_mm} (eq. 2.1 has no real image otherwise)"
            )
        return self


class Camera(_Record):
    """A camera: image size and either calibrated intrinsics or the thesis model.

    ``calibration`` is the report of the chessboard calibration the intrinsics
    and distortion came from (``hephaestos camera calibrate``); None for a
    record typed in.
    """

    name: _Code
    description: str = ""
    width: int = Field(..., gt=0, description="Image width (px).")
    height: int = Field(..., gt=0, description="Image height (px).")
    intrinsics: PinholeIntrinsics | None = None
    thesis: ThesisCameraModel | None = None
    distortion: Distortion = Field(default_factory=Distortion)
    calibration: CalibrationReport | None = None

    @model_validator(mode="after")
    def _one_model(self) -> "Camera":
        if (self.intrinsics is None) == (self.thesis is None):
            raise ValueError(f"camera {self.name!r}: give exactly one of 'intrinsics' or 'thesis'")
        if self.calibration is not None and self.intrinsics is None:
            raise ValueError(f"camera {self.name!r}: a calibration report goes with 'intrinsics', not 'thesis'")
        return self

    def pinhole(self) -> PinholeIntrinsics:
        """The intrinsics, converted from the thesis model when that is what is stored.

        Notes
        -----
        Seed 000, eqs. (2.1)-(2.5): the image distance is ``b = f v / (v - f)``
        and ``x_i = kx f / (v - f) x_p + I0`` for a point at distance ``v``.
        A pinhole with ``fx = kx b`` gives ``fx x_p / v``, the same pixel, so
        the thesis model is the pinhole with that focal length in pixels.
        """
        if self.intrinsics is not None:
            return self.intrinsics
        t = self.thesis
        assert t is not None
        b = t.focal_length_mm * t.object_distance_mm / (t.object_distance_mm - t.focal_length_mm)
        return PinholeIntrinsics(
            fx=t.kx_px_per_mm * b, fy=t.ky_px_per_mm * b, cx=t.optical_axis_px[0], cy=t.optical_axis_px[1]
        )


class Pose(_Record):
    """Where a camera is and where it looks (world mm, z up from the groundplate).

    Give the orientation either as ``look_at`` (a world point on the optical
    axis, with ``up``: the world direction that appears upward in the image;
    default +z, or +y when looking straight down) or as ``rotation``: the 3x3
    world-to-camera matrix, rows the camera's x (right), y (down) and z
    (optical axis) axes in world coordinates.
    """

    name: _Code
    description: str = ""
    position: Point3 = Field(..., description="Centre of projection in world mm.")
    look_at: Point3 | None = None
    up: Point3 | None = None
    rotation: tuple[Point3, Point3, Point3] | None = None

    @model_validator(mode="after")
    def _one_orientation(self) -> "Pose":
        if (self.look_at is None) == (self.rotation is None):
            raise ValueError(f"pose {self.name!r}: give exactly one of 'look_at' or 'rotation'")
        if self.up is not None and self.look_at is None:
            raise ValueError(f"pose {self.name!r}: 'up' goes with 'look_at', not with 'rotation'")
        if self.look_at is not None and math.dist(self.look_at, self.position) == 0:
            raise ValueError(f"pose {self.name!r}: look_at equals position")
        if self.up is not None and self.look_at is not None:
            axis = [t - p for t, p in zip(self.look_at, self.position)]
            cross = (axis[1] * self.up[2] - axis[2] * self.up[1], axis[2] * self.up[0] - axis[0] * self.up[2],
                     axis[0] * self.up[1] - axis[1] * self.up[0])
            if math.hypot(*cross) <= 1e-9 * math.hypot(*axis) * max(math.hypot(*self.up), 1e-300):
                raise ValueError(f"pose {self.name!r}: up {list(self.up)} is parallel to the optical axis")
        if self.rotation is not None:
            _check_rotation(self.rotation, self.name)
        return self


def _check_rotation(rows: tuple[Point3, Point3, Point3], name: str) -> None:
    # Orthonormal and right-handed to 1e-6; a typed-in matrix that is not is a mistake.
    for i in range(3):
        for j in range(3):
            dot = sum(a * b for a, b in zip(rows[i], rows[j]))
            if abs(dot - (1.0 if i == j else 0.0)) > 1e-6:
                raise ValueError(f"pose {name!r}: rotation rows are not orthonormal (row {i} . row {j} = {dot:.6g})")
    x, y, z = rows
    cross = (x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0])
    if sum(a * b for a, b in zip(cross, z)) < 0:
        raise ValueError(f"pose {name!r}: rotation is a reflection (det = -1)")


class Lighting(_Record):
    """A lighting condition (seed 000, 7.1: one of the DDB parameters of line selection)."""

    name: _Code
    description: str = ""
    kind: Literal["diffuse", "directional", "mixed", "daylight"] = "diffuse"
    azimuth_deg: _Finite | None = Field(None, description="Direction the light comes from, about +z from +x.")
    elevation_deg: _Finite | None = Field(None, ge=0, le=90, description="Height of the light above the groundplate.")
    sharp_shadows: bool = Field(False, description="Whether edges of cast shadows are sharp (seed 000, 7.2).")
    expected_contrast: float | None = Field(None, gt=0, description="Typical grey-level step across a real edge.")


class PotholeModel(_Record):
    """A pothole model: a bright flat circle on the ground (seed 001)."""

    name: _Code
    description: str = ""
    shape: Literal["circle"] = "circle"
    diameter_mm: float = Field(..., gt=0)
    colour: Literal["white"] = "white"
    plane_z_mm: _Finite = Field(0.0, description="Height of the ground plane it lies on.")
    size_tolerance: float = Field(0.25, gt=0, lt=1, description="Relative size tolerance of a match.")


class RuleParameter(_Record):
    """One named rule parameter, its value and unit."""

    name: Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")]
    value: bool | int | float | str
    unit: str = ""
    description: str = ""


class RuleParameterSet(_Record):
    """A named set of rule parameters for one rule base (seed 000, 7.2)."""

    name: _Code
    description: str = ""
    rule_base: str = Field(..., min_length=1, description="Name of the rule base the parameters are for.")
    parameters: list[RuleParameter] = Field(default_factory=list)

    @model_validator(mode="after")
    def _unique_names(self) -> "RuleParameterSet":
        names = [p.name for p in self.parameters]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"rule parameter set {self.name!r}: parameter(s) {dupes} occur more than once")
        return self

    def values(self) -> dict[str, bool | int | float | str]:
        """The parameters as a name -> value mapping."""
        return {p.name: p.value for p in self.parameters}


class Fixture(_Record):
    """The contents of a YAML fixture file, or of a whole database export."""

    version: Literal[1] = FIXTURE_VERSION
    workpieces: list[Workpiece] = Field(default_factory=list)
    cameras: list[Camera] = Field(default_factory=list)
    poses: list[Pose] = Field(default_factory=list)
    lighting: list[Lighting] = Field(default_factory=list)
    pothole_models: list[PotholeModel] = Field(default_factory=list)
    rule_parameter_sets: list[RuleParameterSet] = Field(default_factory=list)
    trajectories: list["Trajectory"] = Field(default_factory=list)

    @model_validator(mode="after")
    def _unique_names(self) -> "Fixture":
        for field, key in _FIXTURE_KEYS.items():
            names = [getattr(r, key) for r in getattr(self, field)]
            dupes = sorted({n for n in names if names.count(n) > 1})
            if dupes:
                raise ValueError(f"{field}: {key}(s) {dupes} occur more than once")
        return self


_FIXTURE_KEYS = {
    "workpieces": "code",
    "cameras": "name",
    "poses": "name",
    "lighting": "name",
    "pothole_models": "name",
    "rule_parameter_sets": "name",
    "trajectories": "name",
}

# Trajectories live in their own module (they refer to Pose, defined above); bound here for the Fixture.
from hephaestos.domain_db.trajectory import FramePose, Trajectory  # noqa: E402

Trajectory.model_rebuild(_types_namespace={"Pose": Pose})
Fixture.model_rebuild()
