"""The domain database (DDB) and camera geometry (seed 000, 6.2 and figure 6.3).

It knows the world: workpieces made of parts and weld seams, cameras,
camera poses, camera trajectories, lighting conditions, pothole models and
named rule-parameter sets, on SQLite (:class:`DomainDB`), with YAML fixtures and DXF import; and
the camera geometry that turns them into what a camera should see
(:class:`PinholeCamera`, :func:`expected_drawing`, :func:`scene_context`).
It imports nothing from ``vision`` or ``engine``.
"""

from .dxf_import import DxfImport, DxfImportError, export_dxf, import_dxf
from .expected import (
    ExpectedDrawing,
    ExpectedRelations,
    PartSize,
    expected_drawing,
    expected_scene,
    part_size_px,
    relate_to_expected,
    scene_context,
    seam_size_px,
    workpiece_mesh,
)
from .camera import PinholeCamera, ProjectedSegments, look_at_rotation, pose_rotation
from .fixtures import FixtureError, Problem, bundled_fixture, dumps_fixture, load_fixture, loads_fixture, save_fixture
from .models import (
    Box,
    CalibrationReport,
    CalibrationView,
    Camera,
    Chessboard,
    Distortion,
    Fixture,
    Lighting,
    ParameterStd,
    Part,
    PartKind,
    PinholeIntrinsics,
    PotholeModel,
    Pose,
    RejectedImage,
    RuleParameter,
    RuleParameterSet,
    Seam,
    SeamType,
    ThesisCameraModel,
    Workpiece,
)
from .trajectory import FramePose, Trajectory
from .store import DomainDB, RecordExists, RecordNotFound, default_db_path

__all__ = [
    "DxfImport",
    "DxfImportError",
    "ExpectedDrawing",
    "ExpectedRelations",
    "PartSize",
    "export_dxf",
    "expected_drawing",
    "expected_scene",
    "import_dxf",
    "part_size_px",
    "relate_to_expected",
    "seam_size_px",
    "scene_context",
    "workpiece_mesh",
    "Box",
    "CalibrationReport",
    "CalibrationView",
    "Camera",
    "Chessboard",
    "Distortion",
    "DomainDB",
    "Fixture",
    "FixtureError",
    "Lighting",
    "ParameterStd",
    "Part",
    "PartKind",
    "PinholeCamera",
    "PinholeIntrinsics",
    "PotholeModel",
    "Pose",
    "Problem",
    "ProjectedSegments",
    "RecordExists",
    "RecordNotFound",
    "RejectedImage",
    "RuleParameter",
    "RuleParameterSet",
    "Seam",
    "SeamType",
    "ThesisCameraModel",
    "FramePose",
    "Trajectory",
    "Workpiece",
    "bundled_fixture",
    "default_db_path",
    "dumps_fixture",
    "load_fixture",
    "loads_fixture",
    "look_at_rotation",
    "pose_rotation",
    "save_fixture",
]
