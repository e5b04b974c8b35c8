"""The sequence's lines refined onto their edges lie nearer the truth than the detector's fit (issue 11).

The line-support-region detector fits each line to a region of pixels whose
shape follows the pixel grid; ``detect_sequence`` moves every line onto the
gradient peaks of its own edge with ``refine=True`` (``hephaestos.vision.subpixel.refine_segments``;
off by default: docs/benchmarks.md).
Measured here against the truth of rendered frames, through the cameras the
frames were rendered with (the arm's jitter included), on the long lines that
have no parallel neighbour near them.
"""

from __future__ import annotations

import numpy as np

from hephaestos.domain_db import Pose, Trajectory, bundled_fixture
from hephaestos.geometry import segment_frames
from hephaestos.simulation.sequences import render_sequence
from hephaestos.surveys.sequence import detect_sequence, sequence_cameras
from hephaestos.vision.subpixel import neighbour_clearance

_F = bundled_fixture()


def _sweep(wp, step_mm: float, frames: int) -> Trajectory:
    centre = np.concatenate([np.asarray(s.path, float) for s in wp.seams]).mean(axis=0)
    step = np.array([1.0, 1.0, 0.0]) / np.sqrt(2) * step_mm
    start = centre[:2] - step[:2] * (frames - 1) / 2
    pose = Pose(name="start", position=(start[0], start[1], 1000.0), look_at=(start[0], start[1], 0.0),
                up=(0.0, 1.0, 0.0))
    return Trajectory(name="sweep", start=pose, moves=[tuple(step)] * (frames - 1), precision_mm=0.1)


def _errors(lines, truth_px):
    """Distance (px) of each long, unneighboured line's middle from the truth line it lies along (3 px, 3 deg)."""
    out = []
    length, u, _ = segment_frames(lines)
    tl, tu, tn = segment_frames(truth_px)
    lone = neighbour_clearance(lines) > 12
    for k in np.flatnonzero((length >= 60) & lone):
        mid = 0.5 * (lines[k, :2] + lines[k, 2:])
        d = np.abs(np.einsum("ij,ij->i", tn, mid[None] - truth_px[:, :2]))
        ang = np.degrees(np.arccos(np.clip(np.abs(tu @ u[k]), 0, 1)))
        ok = (ang <= 3) & (d <= 3)
        if ok.any():
            out.append(d[ok].min())
    return np.array(out)


def test_refined_lines_lie_nearer_their_edges_than_the_detectors():
    # Six views of the benchmark's sweep through thesis-mx (17.5 mm apart), a tuning seed of its own.
    wp = next(w for w in _F.workpieces if w.code == "WP-STIFF")
    cam = next(c for c in _F.cameras if c.name == "thesis-mx")
    traj = _sweep(wp, 17.5, 6)
    seq = render_sequence(wp, cam, traj, seed=5010, jitter_mm=None, supersample=4)
    cameras = sequence_cameras(cam, traj)
    truth = [c.project(t.world.reshape(-1, 3), distort=False).reshape(-1, 4) for t, c in zip(seq.truth, seq.cameras)]
    plain = detect_sequence(seq.images, cameras, refine=False)
    refined = detect_sequence(seq.images, cameras, refine=True)
    before = np.concatenate([_errors(s, t) for s, t in zip(plain, truth)])
    after = np.concatenate([_errors(s, t) for s, t in zip(refined, truth)])
    assert len(before) >= 15 and len(after) >= 15
    assert np.median(after) < 0.7 * np.median(before)  # 0.13 px before, 0.06 px after
    # The survey refines its lines by default (docs/benchmarks.md, "The refinement switched on").
    assert all(np.array_equal(a, b) for a, b in zip(detect_sequence(seq.images, cameras), refined))
