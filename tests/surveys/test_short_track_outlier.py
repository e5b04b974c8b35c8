"""A short track that took a neighbouring edge in its last view is not measured (issue 11).

On the benchmark's arc through ``thesis-mx`` (sequence seed 5000) a track of
WP-BRACKET's FK1 is seen in four views; in the last it took the knee's sloping
edge, which meets FK1 at its end and images nearly on its line there. The
consensus kept that view and dropped a good one as the outlier, and the three
planes left fit a line to a small fraction of a pixel: FK1 was reported
measured about 20 mm off at one end, within its stated limit of uncertainty.
"""

from __future__ import annotations

import numpy as np

from hephaestos.domain_db import Trajectory, bundled_fixture
from hephaestos.simulation.sequences import render_sequence
from hephaestos.surveys.sequence import survey_sequence

_F = bundled_fixture()
_WP = next(w for w in _F.workpieces if w.code == "WP-BRACKET")
_CAM = next(c for c in _F.cameras if c.name == "thesis-mx")


def _arc() -> Trajectory:
    # The benchmark's arc: 20 views about the seams' centre at 1 m, a chord of 1 m, diagonally.
    centre = np.concatenate([np.asarray(s.path, float) for s in _WP.seams]).mean(axis=0)
    return Trajectory.arc("arc", centre, distance=1000.0, baseline=1000.0, frames=20, direction=(1.0, 1.0, 0.0),
                          precision_mm=0.1)


def _off_fk1_mm(line) -> float:
    # FK1 runs along x at y = 295 on the base plate (z = 0): the line's largest distance from it at its ends.
    return float(np.hypot(line.endpoints[:, 1] - 295.0, line.endpoints[:, 2]).max())


def test_a_short_track_whose_outlier_was_its_good_view_is_not_measured():
    traj = _arc()
    seq = render_sequence(_WP, _CAM, traj, seed=5000, jitter_mm=None, supersample=4)
    result = survey_sequence(seq.images, _CAM, traj, workpiece=_WP)
    # Measured lines along FK1 (along x, over its extent, in its vertical plane: FK2 is 10 mm aside): each
    # within 1 % of the distance at its ends.
    along = [ln for ln in result.lines if ln.measurable and abs(ln.direction[0]) > 0.95
             and 0.0 <= ln.endpoints[:, 0].mean() <= 170.0 and np.abs(ln.endpoints[:, 1] - 295.0).max() < 4.0]
    assert all(_off_fk1_mm(ln) < 10.0 for ln in along), [round(_off_fk1_mm(ln), 1) for ln in along]
    # The bracket's other seams along the plate, from longer tracks, are still measured from the lines as
    # detected. (Refined onto their edges, the default, they are not on this seed: FW1's two collinear pieces
    # become one track, which takes view 14's faint, tilted line and loses the seam after it; FK2's track
    # breaks where the knee's face is seen edge-on. docs/benchmarks.md, "The refinement switched on".)
    result = survey_sequence(seq.images, _CAM, traj, workpiece=_WP, detection={"refine": False})
    measured = {s.seam for s in result.seams if s.measured}
    assert {"FW1", "FK2"} <= measured, measured
