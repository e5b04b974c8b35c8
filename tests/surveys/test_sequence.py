"""The sequence survey on rendered sequences: seams in millimetres, and lines along the motion flagged (issue 11)."""

from __future__ import annotations

import numpy as np
import pytest

from hephaestos.domain_db import Pose, Trajectory, bundled_fixture
from hephaestos.simulation.sequences import render_sequence
from hephaestos.geometry.lines3d import Line3D
from hephaestos.surveys.seams3d import match_seams
from hephaestos.surveys.sequence import survey_sequence

_F = bundled_fixture()
_WP = next(w for w in _F.workpieces if w.code == "WP-STIFF")
_CAM = next(c for c in _F.cameras if c.name == "thesis-mx")


def _sweep(start_xy, step_xy, n=6):
    x, y = start_xy
    start = Pose(name="s", position=(x, y, 1000.0), look_at=(x, y, 0.0), up=(0.0, 1.0, 0.0))
    return Trajectory(name="t", start=start, moves=[(step_xy[0], step_xy[1], 0.0)] * (n - 1), precision_mm=0.1)


def test_a_sweep_across_the_seam_measures_it_in_millimetres():
    # F1 (y = 295) stays in view, on the side the camera sees. (From y = 100 F1 was measured from four clear
    # views with sigma 4.8 mm, just inside the limit of 5 mm; 5.5 mm with the lines refined onto their edges,
    # docs/benchmarks.md, "The refinement switched on". From y = 40 its sigma is 3.3 mm either way.)
    traj = _sweep((300.0, 40.0), (0.0, 38.0))
    seq = render_sequence(_WP, _CAM, traj, seed=3, jitter_mm=None, supersample=2)
    result = survey_sequence(seq.images, _CAM, traj, workpiece=_WP, min_frames=4)
    f1 = next(s for s in result.seams if s.seam == "F1")
    assert f1.measured and np.isfinite(f1.sigma_mm)
    assert f1.deviation_mm < max(3 * f1.sigma_mm, 2.0) and f1.deviation_mm < 8.0
    assert np.abs(f1.endpoints[:, 2]).max() < 8.0 and np.abs(f1.endpoints[:, 1] - 295.0).max() < 3.0
    # F2 is behind the stiffener from this side: not measured, not invented.
    assert not next(s for s in result.seams if s.seam == "F2").measured


def test_a_sweep_along_the_seams_flags_them_not_measurable():
    traj = _sweep((205.0, 200.0), (38.0, 0.0))  # along x, the seams' direction (seed 002, 3.8)
    seq = render_sequence(_WP, _CAM, traj, seed=4, jitter_mm=None, supersample=2)
    result = survey_sequence(seq.images, _CAM, traj, workpiece=_WP, min_frames=4)
    along = [ln for ln in result.lines if abs(ln.mean_plane[0]) < np.sin(np.radians(10))]
    assert along and not any(ln.measurable for ln in along)
    assert all(np.isnan(ln.endpoints).all() and ln.motion_angle_deg < 10 for ln in along)
    assert not any(s.measured for s in result.seams)


def test_survey_sequence_refuses_a_wrong_number_of_images():
    traj = _sweep((300.0, 100.0), (0.0, 38.0))
    with pytest.raises(ValueError, match="2 images for the 6 frames"):
        survey_sequence([np.zeros((512, 512))] * 2, _CAM, traj)


def test_a_seam_off_the_model_is_measured_with_its_deviation():
    from hephaestos.simulation.workpieces import scaled_workpiece

    thick = scaled_workpiece(_WP, {"S1": (1.0, 2.0, 1.0)})  # the feet 5 mm out: F1 at y = 290
    traj = _sweep((300.0, 100.0), (0.0, 38.0))
    seq = render_sequence(thick, _CAM, traj, seed=6, jitter_mm=None, supersample=2)
    result = survey_sequence(seq.images, _CAM, traj, workpiece=_WP, min_frames=4)
    f1 = next(s for s in result.seams if s.seam == "F1")
    assert f1.measured and 2.0 < f1.deviation_mm < 8.0
    assert np.abs(f1.endpoints[:, 1] - 290.0).max() < 3.0


def test_an_arc_about_the_seam_measures_it_more_surely_than_a_sweep():
    # Seed 002 (3.6): a baseline of 1/3 to 3 distances; an arc that keeps looking at the seam reaches 1.
    # The planes' intersection alone: on its face (tests/surveys/test_seams_on_faces.py) the seam is measured
    # to the edge floor from either.
    arc = Trajectory.arc("a", (300.0, 100.0, 0.0), distance=1000.0, baseline=1000.0, frames=6,
                         direction=(0.0, 1.0, 0.0), precision_mm=0.1)
    seq = render_sequence(_WP, _CAM, arc, seed=3, jitter_mm=None, supersample=2)
    f1 = next(s for s in survey_sequence(seq.images, _CAM, arc, workpiece=_WP, min_frames=4, on_faces=False).seams
              if s.seam == "F1")
    assert f1.measured and f1.deviation_mm < 1.0
    assert np.abs(f1.endpoints[:, 2]).max() < 2.0 and np.abs(f1.endpoints[:, 1] - 295.0).max() < 1.5
    sweep = _sweep((300.0, 100.0), (0.0, 38.0))
    seq = render_sequence(_WP, _CAM, sweep, seed=3, jitter_mm=None, supersample=2)
    swept = next(s for s in survey_sequence(seq.images, _CAM, sweep, workpiece=_WP, min_frames=4,
                                            on_faces=False).seams if s.seam == "F1")
    assert f1.sigma_mm < swept.sigma_mm / 2


def _measured_line(x, y0, y1, sigma=0.5):
    ends = np.array([[x, y0, 0.0], [x, y1, 0.0]])
    return Line3D(point=ends[0], direction=np.array([0.0, 1.0, 0.0]), endpoints=ends, measurable=True,
                  inliers=np.ones(8, bool), residual_px=0.2, plane_residual=0.0, sigma=sigma, plane_angle_deg=20.0,
                  motion_angle_deg=90.0, mean_plane=np.array([1.0, 0.0, 0.0, -x]))


def test_a_butt_seam_is_measured_midway_between_the_edges_of_its_gap():
    butt = next(w for w in _F.workpieces if w.code == "WP-BUTT")  # B1: x = 400, y 0-300, on the plates' top
    sides = [_measured_line(397.6, 20.0, 280.0), _measured_line(402.6, 0.0, 300.0)]
    b1 = next(s for s in match_seams(butt, sides, np.array([7, 9])) if s.seam == "B1")
    assert b1.measured and b1.deviation_mm == pytest.approx(0.1) and b1.track == 7
    assert np.allclose(b1.endpoints[:, 1], [20.0, 280.0]) and b1.sigma_mm == pytest.approx(np.hypot(0.5, 0.5) / 2)
    # One side alone is the seam off by half the gap; two lines on one side are not a gap.
    alone = next(s for s in match_seams(butt, sides[:1], np.array([7])) if s.seam == "B1")
    assert alone.deviation_mm == pytest.approx(2.4)
    # ... and its sigma says so: half the model's 4 mm gap with the line's own 0.5 mm.
    assert alone.sigma_mm == pytest.approx(np.hypot(0.5, 2.0))
    same_side = [_measured_line(397.6, 20.0, 280.0), _measured_line(396.0, 0.0, 300.0)]
    assert next(s for s in match_seams(butt, same_side, np.array([7, 9])) if s.seam == "B1").deviation_mm == \
        pytest.approx(2.4)
