"""A line whose views a parallel edge crowds is measured without them, or not at all (issue 11).

On the benchmark's sweep through ``thesis-mx`` (sequence seed 5000) the track of
WP-STIFF's F1 (the stiffener's foot) is F1's edge in every view, but as the
stiffener's parallel top edge nears it in the image (7 px, then 2.4 px) the
detected line drifts toward it (0.2-0.35 px off the model edge, then 0.9-1.2
px). On a sweep a drift that grows with the frame reads as depth: F1 was
reported measured about 11 mm off at its ends, within its limit of
uncertainty, and no plane was an outlier.
"""

from __future__ import annotations

import numpy as np

from hephaestos.domain_db import Pose, Trajectory, bundled_fixture
from hephaestos.simulation.sequences import render_sequence
from hephaestos.surveys.sequence import survey_sequence

_F = bundled_fixture()
_WP = next(w for w in _F.workpieces if w.code == "WP-STIFF")
_CAM = next(c for c in _F.cameras if c.name == "thesis-mx")


def _sweep() -> Trajectory:
    # The benchmark's sweep: 20 views looking down from 1 m, 17.5 mm apart diagonally, over the seams' centre.
    centre = np.concatenate([np.asarray(s.path, float) for s in _WP.seams]).mean(axis=0)
    step = np.array([1.0, 1.0, 0.0]) / np.sqrt(2) * 17.5
    start = centre[:2] - step[:2] * 19 / 2
    pose = Pose(name="start", position=(start[0], start[1], 1000.0), look_at=(start[0], start[1], 0.0),
                up=(0.0, 1.0, 0.0))
    return Trajectory(name="sweep", start=pose, moves=[tuple(step)] * 19, precision_mm=0.1)


def test_a_line_drawn_toward_a_parallel_edge_is_not_measured_off_its_edge():
    traj = _sweep()
    seq = render_sequence(_WP, _CAM, traj, seed=5000, jitter_mm=None, supersample=4)
    result = survey_sequence(seq.images, _CAM, traj, workpiece=_WP)
    # Measured lines along F1 (along x at y = 295 on the base plate; the stiffener's top edge is 80 mm up): each
    # within the seam match distance (8 mm) of it at its ends.
    along = [ln for ln in result.lines if ln.measurable and abs(ln.direction[0]) > 0.95
             and np.abs(ln.endpoints[:, 1] - 295.0).max() < 4.0 and np.abs(ln.endpoints[:, 2]).max() < 40.0]
    off = [float(np.hypot(ln.endpoints[:, 1] - 295.0, ln.endpoints[:, 2]).max()) for ln in along]
    assert all(d < 8.0 for d in off), [round(d, 1) for d in off]
    # The stiffener's far top edge, clear of any neighbour, is still measured.
    assert any(ln.measurable and abs(ln.direction[0]) > 0.95 and np.abs(ln.endpoints[:, 1] - 305.0).max() < 2.0
               and np.abs(ln.endpoints[:, 2] - 80.0).max() < 3.0 for ln in result.lines)
