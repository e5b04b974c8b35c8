"""Seams measured on their face from a sequence's tracks (issue 11; seed 000, 3.6): exact projections of known
3-D lines through the cameras of a sweep, and the survey on a rendered sequence."""

from __future__ import annotations

import numpy as np
import pytest

from hephaestos.domain_db import Pose, Trajectory, bundled_fixture
from hephaestos.simulation.sequences import render_sequence
from hephaestos.surveys.seams3d import MeasuredSeam
from hephaestos.surveys.seams_on_faces import FaceSeam, measure_on_faces, prefer_on_face
from hephaestos.formats.dxf_seams import load_seams_dxf
from hephaestos.surveys.sequence import lines3d_document, save_seams3d_dxf, sequence_cameras, survey_sequence

_F = bundled_fixture()
_WP = next(w for w in _F.workpieces if w.code == "WP-STIFF")  # F1 at y = 295, F2 at y = 305, on z = 0
_CAM = next(c for c in _F.cameras if c.name == "thesis-mx")


def _sweep(start_xy, step_xy, n=6):
    x, y = start_xy
    start = Pose(name="s", position=(x, y, 1000.0), look_at=(x, y, 0.0), up=(0.0, 1.0, 0.0))
    return Trajectory(name="t", start=start, moves=[(step_xy[0], step_xy[1], 0.0)] * (n - 1), precision_mm=0.1)


def _observed(line: np.ndarray, cameras, noise_px: float = 0.1, seed: int = 0) -> np.ndarray:
    """(1, F, 4): a 3-D segment projected through every frame's camera, with pixel noise across."""
    rng = np.random.default_rng(seed)
    segs = np.stack([c.project(line, distort=False).reshape(4) for c in cameras])
    return (segs + rng.normal(0.0, noise_px, segs.shape))[None]


def _on_f1(faces):
    return [fs for fs in faces if _WP.seams[fs.seam].code == "F1"]


def test_a_line_on_the_face_is_measured_across_the_seam_to_a_fraction_of_a_millimetre():
    cameras = sequence_cameras(_CAM, _sweep((300.0, 40.0), (0.0, 38.0)))
    P = np.stack([c.P for c in cameras])
    foot = np.array([[150.0, 295.4, 0.0], [450.0, 295.4, 0.0]])  # F1, 0.4 mm out
    segs = _observed(foot, cameras)
    faces = _on_f1(measure_on_faces(_WP, segs, np.ones(segs.shape[:2], bool), P))
    assert len(faces) == 1
    fs = faces[0]
    assert fs.face == "G1" and fs.track == 0 and len(fs.frames) == len(cameras)
    assert abs(fs.deviation_mm - 0.4) < 0.1 and np.abs(fs.endpoints[:, 2]).max() < 1e-9
    assert np.abs(fs.endpoints[:, 0] - [150.0, 450.0]).max() < 2.0
    assert 0.3 < fs.sigma_mm < 1.0  # the edge floor of half a pixel, about a millimetre per pixel at 1 m
    assert abs(fs.height_mm) < 3 * fs.sigma_height_mm and fs.sigma_height_mm < 8.0


def test_a_line_off_the_face_is_told_apart_by_its_parallax():
    # 60 mm above the plate, over F1: from above, its back-projections onto the plate slide across it as the
    # camera moves, more than the pixel noise allows; with the seam's reach opened to 100 mm only its height
    # keeps it from being taken for F1 (or F2).
    cameras = sequence_cameras(_CAM, _sweep((300.0, 40.0), (0.0, 38.0)))
    P = np.stack([c.P for c in cameras])
    raised = np.array([[150.0, 295.0, 60.0], [450.0, 295.0, 60.0]])
    segs = _observed(raised, cameras)
    assert measure_on_faces(_WP, segs, np.ones(segs.shape[:2], bool), P, max_mm=100.0) == []
    on_face = _observed(np.array([[150.0, 295.0, 0.0], [450.0, 295.0, 0.0]]), cameras)
    assert _on_f1(measure_on_faces(_WP, on_face, np.ones(segs.shape[:2], bool), P, max_mm=100.0))


@pytest.mark.parametrize("across_mm", [0.0, 1.0])
def test_a_sweep_along_the_seam_cannot_check_the_face_and_does_not_measure_on_it(across_mm):
    # Along x, the seam's direction; 1 mm across per 38 mm along leaves the line's height uncertain by
    # about 13 mm, beyond the seam's reach of 8 mm.
    cameras = sequence_cameras(_CAM, _sweep((205.0, 200.0), (38.0, across_mm)))
    P = np.stack([c.P for c in cameras])
    segs = _observed(np.array([[150.0, 295.0, 0.0], [450.0, 295.0, 0.0]]), cameras)
    assert measure_on_faces(_WP, segs, np.ones(segs.shape[:2], bool), P) == []


def test_too_few_usable_frames_are_not_measured():
    cameras = sequence_cameras(_CAM, _sweep((300.0, 40.0), (0.0, 38.0)))
    P = np.stack([c.P for c in cameras])
    segs = _observed(np.array([[150.0, 295.0, 0.0], [450.0, 295.0, 0.0]]), cameras)
    usable = np.zeros(segs.shape[:2], bool)
    usable[0, :3] = True
    assert measure_on_faces(_WP, segs, usable, P, min_frames=4) == []


def _face(seam, track, sigma, deviation=0.2):
    return FaceSeam(seam, track, "G1", np.zeros((2, 3)), deviation, sigma, 0.0, 1.0, np.arange(5))


def test_the_face_measure_is_taken_where_it_is_surer_and_its_track_is_free():
    planes = [MeasuredSeam("F1", True, np.ones((2, 3)), 3.0, 4.0, 7),
              MeasuredSeam("F2", True, np.ones((2, 3)), 0.1, 0.3, 9)]
    out = prefer_on_face(planes, [_face(0, 7, 0.4), _face(1, 9, 0.4)])
    assert out[0].face == "G1" and out[0].sigma_mm == 0.4 and out[0].track == 7
    assert out[1] is planes[1]  # the planes' measure was surer
    out = prefer_on_face(planes, [_face(0, 9, 0.4)])  # F2's track: not F1's to take
    assert out[0] is planes[0]
    missed = [MeasuredSeam("F1", False, np.full((2, 3), np.nan), np.nan, np.inf, -1), planes[1]]
    out = prefer_on_face(missed, [_face(0, 3, 0.5, deviation=0.6), _face(0, 4, 0.5, deviation=0.2)])
    assert out[0].measured and out[0].track == 4  # the nearest track


def test_the_survey_measures_both_feet_of_a_stiffener_seen_from_either_side(tmp_path):
    # A sweep across the stiffener: each foot seen only from its own side, over a few frames, where the planes'
    # intersection alone leaves its depth millimetres uncertain.
    traj = _sweep((300.0, 150.0), (0.0, 30.0), n=10)
    seq = render_sequence(_WP, _CAM, traj, seed=5, jitter_mm=None, supersample=2)
    result = survey_sequence(seq.images, _CAM, traj, workpiece=_WP, min_frames=4)
    planes_only = survey_sequence([], _CAM, traj, workpiece=_WP, min_frames=4,
                                  segments=result.segments, on_faces=False)
    for code, y in (("F1", 295.0), ("F2", 305.0)):
        m = next(s for s in result.seams if s.seam == code)
        assert m.measured and m.face == "G1", code
        assert np.abs(m.endpoints[:, 1] - y).max() < 0.5 and np.abs(m.endpoints[:, 2]).max() < 1e-6
        assert m.sigma_mm < 1.0 and np.isfinite(m.height_mm)
        before = next(s for s in planes_only.seams if s.seam == code)
        assert not before.measured or before.sigma_mm > m.sigma_mm
    # where the depth came from, in the JSON and the DXF for the robot program generator
    doc = {d["seam"]: d for d in lines3d_document(result)["seams"]}
    assert doc["F1"]["face"] == "G1" and doc["F1"]["sigma_height_mm"] > 0
    assert save_seams3d_dxf(tmp_path / "s.dxf", result, _WP) >= 2
    depth = {d.seam: d.depth for d in load_seams_dxf(tmp_path / "s.dxf")}
    assert depth["F1"] == depth["F2"] == "face"
