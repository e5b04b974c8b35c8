"""A butt seam's gap through seed 002's camera: measured at its centre, from both its edges (issue 11).

Through ``dtu-calibrated`` (320 x 240, 2.6 mm per pixel at 1 m) WP-BUTT's 4 mm
gap is a dark band a pixel and a half wide, and the blur pushes its two detected
edges apart, each about 5.5 mm from the seam. The survey measures the seam from
the image line midway between them in the frames both were seen in, and the
tracker keeps each track on the edge of its own polarity.
"""

from __future__ import annotations

import numpy as np

from hephaestos.domain_db import Pose, Trajectory, bundled_fixture
from hephaestos.simulation.sequences import render_sequence
from hephaestos.surveys.seams3d import midway_segments
from hephaestos.surveys.sequence import survey_sequence

_F = bundled_fixture()
_WP = next(w for w in _F.workpieces if w.code == "WP-BUTT")
_CAM = next(c for c in _F.cameras if c.name == "dtu-calibrated")
_CENTRE = np.concatenate([np.asarray(s.path, float) for s in _WP.seams]).mean(axis=0)


def _sweep() -> Trajectory:
    # The benchmark's: 20 frames 26.3 mm apart diagonally, looking down from 1 m over the seam's centre.
    d = np.array([1.0, 1.0, 0.0]) / np.sqrt(2) * 26.3
    x, y = _CENTRE[:2] - d[:2] * 19 / 2
    start = Pose(name="s", position=(x, y, 1000.0), look_at=(x, y, 0.0), up=(0.0, 1.0, 0.0))
    return Trajectory(name="sweep", start=start, moves=[tuple(d)] * 19, precision_mm=0.1)


def _arc() -> Trajectory:
    return Trajectory.arc("arc", _CENTRE, distance=1000.0, baseline=1000.0, frames=20, direction=(1.0, 1.0, 0.0),
                          precision_mm=0.1)


def _b1_error_mm(traj: Trajectory, seed: int) -> float:
    seq = render_sequence(_WP, _CAM, traj, seed=seed, jitter_mm=None, supersample=4)
    b1 = next(s for s in survey_sequence(seq.images, _CAM, traj, workpiece=_WP).seams if s.seam == "B1")
    assert b1.measured
    # B1 runs along y at x = 400 on the plates' top (z = 0): the measured seam's largest distance from it.
    return float(np.hypot(b1.endpoints[:, 0] - 400.0, b1.endpoints[:, 2]).max())


def test_a_butt_seam_a_pixel_wide_is_measured_at_its_centre():
    # One edge alone lies 5-6 mm off (here the other is too uncertain alone); the centre within 2.5 mm.
    assert _b1_error_mm(_sweep(), 3) < 2.5


def test_a_track_keeps_its_edge_of_the_gap_on_an_arc():
    # The gap's edges 4 px apart run opposite ways (the darker side on the right). Before its depth is known a
    # track fits both; taking the other one swapped both tracks from side to side, and B1 went unmeasured.
    assert _b1_error_mm(_arc(), 3) < 2.5


def test_midway_segments_is_the_line_between_two_over_both_extents():
    a = np.array([[0.0, 0.0, 10.0, 0.0], [0.0, 0.0, 0.0, 10.0]])
    b = np.array([[12.0, 2.0, -3.0, 2.0], [4.0, 1.0, 4.0, -5.0]])  # the second runs the other way
    assert np.allclose(midway_segments(a, b), [[-3.0, 1.0, 12.0, 1.0], [2.0, -5.0, 2.0, 10.0]])


def test_a_gap_whose_edges_crowd_each_other_is_measured_from_all_their_views():
    # The gap's edges, 4 px apart, crowd each other (each alone is left unmeasured), but their pushes are equal
    # and opposite: their mean from all their views measures B1 (0.7 mm off on the arc, seed 1; 2.9 mm from the
    # frames both share alone).
    assert _b1_error_mm(_arc(), 1) < 1.5
