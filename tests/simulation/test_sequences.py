"""Rendered image sequences along a trajectory and their truth (issue 11)."""

from __future__ import annotations

import numpy as np

from hephaestos.domain_db import Camera, Pose, Trajectory, bundled_fixture
from hephaestos.simulation.sequences import jittered_cameras, render_sequence

_WP = next(w for w in bundled_fixture().workpieces if w.code == "WP-STIFF")
_CAM = Camera(name="small", width=128, height=96, intrinsics={"fx": 240, "fy": 240, "cx": 63.5, "cy": 47.5})
_START = Pose(name="s", position=(300.0, 200.0, 1000.0), look_at=(300.0, 200.0, 0.0), up=(0.0, 1.0, 0.0))


def test_every_truth_piece_lies_on_its_model_edge_and_projects_to_its_segment():
    traj = Trajectory(name="t", start=_START, moves=[(0.0, 25.0, 0.0)] * 3)
    seq = render_sequence(_WP, _CAM, traj, supersample=2)
    assert len(seq) == 4 and seq.matrices().shape == (4, 3, 4)
    for truth, cam in zip(seq.truth, seq.cameras):
        a, b = seq.edges[truth.edge, 0], seq.edges[truth.edge, 1]
        u = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
        for k in range(2):
            w = truth.world[:, k] - a
            off = w - np.einsum("ij,ij->i", w, u)[:, None] * u
            assert np.abs(off).max() < 1e-6
        assert np.allclose(cam.project(truth.world.reshape(-1, 3)).reshape(-1, 2, 2), truth.segments, atol=1e-6)
    assert {s for t in seq.truth for s in t.seams if s} == {"F1"}


def test_arm_jitter_moves_the_true_cameras_not_the_nominal_ones():
    traj = Trajectory(name="t", start=_START, moves=[(10.0, 0.0, 0.0)] * 40, precision_mm=0.5)
    seq = render_sequence(_WP, _CAM, Trajectory(name="t", start=_START, moves=[(10.0, 0.0, 0.0)]), jitter_mm=None,
                          supersample=1)
    assert np.allclose(seq.cameras[0].C, seq.nominal[0].C)
    nominal = [seq.nominal[0]] * 41
    moved = jittered_cameras(nominal, jitter_mm=traj.precision_mm, jitter_deg=0.05, seed=2)
    d = np.array([m.C - n.C for m, n in zip(moved, nominal)])
    assert np.allclose(d[0], 0.0) and 0.3 < d[1:].std() < 0.7
    assert all(np.allclose(m.R @ m.R.T, np.eye(3)) for m in moved) and not np.allclose(moved[1].R, nominal[1].R)
