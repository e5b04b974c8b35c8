"""The sequence survey on rendered sequences: seams in millimetres, and lines along the motion flagged (issue 11)."""

from __future__ import annotations

import numpy as np
import pytest

from hephaestos.domain_db import Pose, Trajectory, bundled_fixture
from hephaestos.simulation.sequences import render_sequence
from hephaestos.surveys.sequence import survey_sequence

_F = bundled_fixture()
_WP = next(w for w in _F.workpieces if w.code == "WP-STIFF")
_CAM = next(c for c in _F.cameras if c.name == "thesis-mx")


def _sweep(start_xy, step_xy, n=6):
    x, y = start_xy
    start = Pose(name="s", position=(x, y, 1000.0), look_at=(x, y, 0.0), up=(0.0, 1.0, 0.0))
    return Trajectory(name="t", start=start, moves=[(step_xy[0], step_xy[1], 0.0)] * (n - 1), precision_mm=0.1)


def test_a_sweep_across_the_seam_measures_it_in_millimetres():
    traj = _sweep((300.0, 100.0), (0.0, 38.0))  # F1 (y = 295) stays in view, on the side the camera sees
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
