"""3-D lines and seams from image sequences along a trajectory, against the truth of rendered sequences (issue 11).

Every bundled workpiece is rendered (``hephaestos.simulation.sequences.render_sequence``,
the vision noise model of issue 2, arm jitter of the trajectory's stated 0.1 mm)
along a 20-frame straight sweep looking straight down at 1 m over the centre of
its seams, diagonally (45 degrees to x and y, so that lines along x and along y
are both across the motion, and vertical lines too):

- ``thesis-mx`` (512 x 512): 17.5 mm between frames (333 mm of baseline: the
  ratio of baseline to distance of 1/3, the lower end of seed 002's rule of
  1/3 to 3, 3.6; its view is 541 x 406 mm at 1 m);
- ``dtu-calibrated`` (320 x 240, seed 002's lens with its distortion): 26 mm
  between frames (500 mm of baseline: a ratio of baseline to distance of 1/2,
  within seed 002's rule of 1/3 to 3, 3.6; the seed itself moved 55 cm at 100 cm).

and, with ``--trajectory arc`` (or ``both``), along a 20-frame arc about the
same centre, every frame looking at it from 1 m, the chord between the first
and last frames equal to the distance (``Trajectory.arc``: a ratio of baseline
to distance of 1, the middle of seed 002's rule; the camera tilts up to 30
degrees from the vertical, diagonally as the sweep moves).

Four methods on the same renders:

- ``ours``: ``hephaestos.surveys.sequence.survey_sequence`` (tracking predicted
  from the motion, robust plane intersection, degeneracy flag; a seam but a
  butt seam measured on its face where that is surer,
  ``hephaestos.surveys.seams_on_faces``: its depth is then the model's face,
  which the rendered part matches exactly, so its error is the error across the
  seam in the face; the table counts those seams in brackets);
- ``planes only``: the same tracks, every seam from the planes' intersection
  alone (``on_faces=False``): the measure in depth;
- ``seed``: the seed's endpoint-box tracker (2.7) with the seed's unfiltered
  plane intersection (every plane, no flag: ``robust=False``, no motion or
  uncertainty limit). Its box is 1.5 times the image motion between frames
  (``_seed_motion_px``; the seed's 5 px box was 3.5 times its 1.44 px motion);
  a smaller one loses most tracks;
- ``cv2``: OpenCV's ``cv2.triangulatePoints`` on the endpoints of our tracks in
  their first and last frames (the widest baseline), paired by direction.

Scored against the truth (each track's model edge is the one most of its
observations lie on, within 3 px and 3 degrees):

- seams: a seam counts when at least ``MIN_FRAMES`` frames see it; its 3-D
  error is the RMS distance of the measured seam from the model seam along
  the measured piece, as % of the camera's distance (1 m); a seam visible but
  not measured counts as missed. Ours: the seams ``survey_sequence`` reports
  (its own choice of line for each seam, a butt seam's two gap edges taken
  together); the peers, which match no seams: the best of their lines whose
  track lies on the seam's model edge (the scorer's choice);
- lines: every reconstructed line of a model edge; one within 10 degrees of the
  motion must be flagged not measurable; a measured line's error (RMS distance
  from its true edge along its measured extent, % of distance) above 1 % is a
  failure;
- time of ``survey_sequence`` (detection, tracking, reconstruction) for a
  20-frame thesis-mx sequence (512 x 512), median over the cases.

Seeds: the survey's defaults were set while developing on seed 1 (``--seeds 1``);
the table in docs/benchmarks.md is of the held-out seeds 10 and 11 (the default).

With ``--generated N`` the random panels of
``hephaestos.simulation.random_workpieces`` (seeds 300 to 300 + N - 1: two
plates, a butt seam, 2-5 stiffeners, walls, brackets) join the bundled
workpieces (``--only-generated``: instead of them). ``--first-panel K`` takes
the panels of seeds K to K + N - 1 instead: panels to tune on, away from the
held-out 300-303.

Command: ``python benchmarks/bench_sequences.py [--seeds 10 11 12] [--trajectory sweep|arc|both]
[--generated N [--only-generated] [--first-panel K]]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hephaestos.domain_db import Pose, Trajectory, bundled_fixture
from hephaestos.geometry.lines3d import reconstruct_line
from hephaestos.simulation.random_workpieces import random_workpiece
from hephaestos.simulation.sequences import render_sequence
from hephaestos.surveys.sequence import detect_sequence, survey_sequence
from hephaestos.vision.tracking import track_endpoint_boxes

MIN_FRAMES = 4
FRAMES = 20
STEPS = {"thesis-mx": 17.5, "dtu-calibrated": 26.3}
HEIGHT = 1000.0


def _seams_centre(wp) -> np.ndarray:
    return np.concatenate([np.asarray(s.path, float) for s in wp.seams]).mean(axis=0)


def sweep(wp, cam) -> Trajectory:
    """20 frames diagonally over the centre of the workpiece's seams, looking down from 1 m."""
    centre = _seams_centre(wp)
    d = np.array([1.0, 1.0, 0.0]) / np.sqrt(2) * STEPS[cam.name]
    start = centre[:2] - d[:2] * (FRAMES - 1) / 2
    pose = Pose(name=f"{wp.code}-start", position=(start[0], start[1], HEIGHT), look_at=(start[0], start[1], 0.0),
                up=(0.0, 1.0, 0.0))
    return Trajectory(name=f"{wp.code}-sweep", start=pose, moves=[tuple(d)] * (FRAMES - 1), precision_mm=0.1)


def arc(wp, cam) -> Trajectory:
    """20 frames on a diagonal arc about the centre of the workpiece's seams at 1 m, baseline 1 m."""
    return Trajectory.arc(f"{wp.code}-arc", _seams_centre(wp), distance=HEIGHT, baseline=HEIGHT, frames=FRAMES,
                          direction=(1.0, 1.0, 0.0), precision_mm=0.1)


TRAJECTORIES = {"sweep": sweep, "arc": arc}


def _line_error(a, b, p0, u):
    """RMS distance (mm) of the segment a-b from the line through p0 along u, sampled along the segment."""
    t = np.linspace(0, 1, 11)[:, None]
    q = a + t * (b - a) - p0
    return float(np.sqrt(np.mean(np.sum((q - (q @ u)[:, None] * u) ** 2, axis=1))))


def _truth_ideal(seq):
    """Per frame: the truth pieces in ideal pixels of the nominal cameras, and their edge ids."""
    out = []
    for tr, cam in zip(seq.truth, seq.nominal):
        px = cam.project(tr.world.reshape(-1, 3), distort=False).reshape(-1, 4)
        out.append((px, tr.edge))
    return out


def _edge_of(track_segs, frames, truth):
    """The model edge most observations of a track lie on (3 px, 3 degrees), or -1."""
    votes = []
    for f in frames:
        px, edge = truth[f]
        if not len(px):
            continue
        s = track_segs[f]
        a0, a1 = px[:, :2], px[:, 2:]
        u = (a1 - a0) / np.linalg.norm(a1 - a0, axis=1, keepdims=True)
        n = np.stack([-u[:, 1], u[:, 0]], 1)
        su = (s[2:] - s[:2]) / np.linalg.norm(s[2:] - s[:2])
        ang = np.degrees(np.arccos(np.clip(np.abs(u @ su), 0, 1)))
        dist = np.maximum(np.abs(np.einsum("ij,ij->i", n, s[:2] - a0)), np.abs(np.einsum("ij,ij->i", n, s[2:] - a0)))
        ok = (ang <= 3) & (dist <= 3)
        if ok.any():
            votes.append(int(edge[np.flatnonzero(ok)[np.argmin(dist[ok])]]))
    if not votes:
        return -1
    vals, counts = np.unique(votes, return_counts=True)
    return int(vals[np.argmax(counts)]) if counts.max() * 2 >= len(votes) else -1


def _motion(seq) -> np.ndarray:
    c = np.array([cam.C for cam in seq.nominal])
    return np.linalg.svd(c - c.mean(axis=0))[2][0]


def score(seq, lines, rows, tracks, truth, distance):
    """Line and seam scores of one method's reconstructed lines."""
    motion = _motion(seq)
    edges = seq.edges
    res = {"flag_ok": 0, "near_motion": 0, "measured_bad": 0, "measured": 0, "line_err": [], "false": 0}
    seam_err = {}
    for ln, t in zip(lines, rows):
        e = _edge_of(tracks.segments[t], tracks.frames(t), truth)
        if e < 0:
            res["false"] += int(ln.measurable)
            continue
        p0, p1 = edges[e]
        u = (p1 - p0) / np.linalg.norm(p1 - p0)
        angle = np.degrees(np.arcsin(min(1.0, abs(float(np.linalg.norm(np.cross(u, motion)))))))
        if angle < 10:
            res["near_motion"] += 1
            res["flag_ok"] += int(not ln.measurable)
        if ln.measurable:
            err = _line_error(ln.endpoints[0], ln.endpoints[1], p0, u) / distance * 100
            res["measured"] += 1
            res["line_err"].append(err)
            res["measured_bad"] += int(err > 1.0)
            sm = seq.edge_seams[e]
            if sm is not None and err < seam_err.get(sm, np.inf):
                seam_err[sm] = err
    return res, seam_err


def survey_seam_errors(wp, measured, distance) -> dict[str, float]:
    """The error (% of distance) of each seam the survey reports measured, against the model seam it names."""
    out = {}
    for m in measured:
        if m.measured:
            path = np.asarray(next(s for s in wp.seams if s.code == m.seam).path, float)
            u = (path[-1] - path[0]) / np.linalg.norm(path[-1] - path[0])
            out[m.seam] = _line_error(m.endpoints[0], m.endpoints[1], path[0], u) / distance * 100
    return out


def _visible_seams(seq) -> set[str]:
    counts: dict[str, int] = {}
    for tr in seq.truth:
        for s in set(x for x in tr.seams if x):
            counts[s] = counts.get(s, 0) + 1
    return {s for s, n in counts.items() if n >= MIN_FRAMES}


def cv2_lines(P, tracks, rows):
    """Segments from cv2.triangulatePoints of each track's endpoints in its first and last frames."""
    import cv2

    out = []
    for t in rows:
        fr = tracks.frames(t)
        a, b = tracks.segments[t, fr[0]], tracks.segments[t, fr[-1]]
        if (a[2:] - a[:2]) @ (b[2:] - b[:2]) < 0:
            b = b[[2, 3, 0, 1]]
        X = cv2.triangulatePoints(P[fr[0]], P[fr[-1]], a.reshape(2, 2).T.copy(), b.reshape(2, 2).T.copy())
        X = (X[:3] / X[3]).T
        out.append(X)
    return out


def run_case(wp, cam, seed, trajectory):
    traj = TRAJECTORIES[trajectory](wp, cam)
    seq = render_sequence(wp, cam, traj, seed=seed, jitter_mm=None, supersample=4)
    truth = _truth_ideal(seq)
    visible = _visible_seams(seq)
    t0 = time.perf_counter()
    ours = survey_sequence(seq.images, cam, traj, workpiece=wp)
    seconds = time.perf_counter() - t0
    P = np.stack([c.P for c in ours.cameras])
    out = {"seconds": seconds, "visible": visible}
    lines_scored, _ = score(seq, ours.lines, ours.line_tracks, ours.tracks, truth, HEIGHT)
    out["ours"] = lines_scored, survey_seam_errors(wp, ours.seams, HEIGHT), _on_faces(ours.seams, visible)
    # The same tracks, the seams from the planes' intersection alone (no seam measured on its face).
    planes = survey_sequence([], cam, traj, workpiece=wp, segments=ours.segments, on_faces=False)
    out["planes only"] = lines_scored, survey_seam_errors(wp, planes.seams, HEIGHT), 0
    # The seed: endpoint boxes on the same detected lines, every plane, no flag.
    box = 1.5 * _seed_motion_px(P, wp, cam, trajectory)
    boxes = track_endpoint_boxes(ours.segments, box=box)
    rows = np.flatnonzero(boxes.observed.sum(axis=1) >= MIN_FRAMES)
    seed_lines = [reconstruct_line(P[boxes.frames(t)], boxes.segments[t, boxes.frames(t)], robust=False,
                                   min_motion_angle_deg=0.0, max_relative_sigma=np.inf) for t in rows]
    out["seed"] = (*score(seq, seed_lines, rows, boxes, truth, HEIGHT), 0)
    # cv2.triangulatePoints on our tracks' endpoints, reported as measured lines.
    tri = cv2_lines(P, ours.tracks, ours.line_tracks)
    tri_lines = [_Segment(x) for x in tri]
    out["cv2"] = (*score(seq, tri_lines, ours.line_tracks, ours.tracks, truth, HEIGHT), 0)
    return out


def _on_faces(seams, visible) -> int:
    """How many of the visible seams were measured on their face (their depth the model's)."""
    return sum(m.measured and bool(m.face) and m.seam in visible for m in seams)


def _seed_motion_px(P, wp, cam, trajectory) -> float:
    """The image motion between frames that the seed's box is scaled to (px).

    The sweep's: a point 110 mm above the groundplate (as in earlier runs). An
    arc's motion depends on the depth (the target hardly moves): the 90th
    percentile of the model vertices' motion, the best of the percentiles tried
    for the seed on the tuning seeds (50, 90, 100).
    """
    from hephaestos.domain_db._mesh import workpiece_mesh

    if trajectory == "sweep":
        return cam.pinhole().fx * STEPS[cam.name] / (HEIGHT - 110.0)
    vertices = workpiece_mesh(wp).edges.reshape(-1, 3)
    X = np.c_[vertices, np.ones(len(vertices))]
    x = np.einsum("fij,nj->fni", P, X)
    px = x[..., :2] / x[..., 2:]
    return float(np.nanpercentile(np.linalg.norm(np.diff(px, axis=0), axis=2), 90))


class _Segment:
    """A triangulated segment scored like a Line3D that is always reported measured."""

    def __init__(self, ends):
        self.endpoints = ends
        self.measurable = bool(np.isfinite(ends).all())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[10, 11])
    ap.add_argument("--workpieces", nargs="+")
    ap.add_argument("--cameras", nargs="+", default=["thesis-mx", "dtu-calibrated"])
    ap.add_argument("--trajectory", choices=["sweep", "arc", "both"], default="both")
    ap.add_argument("--generated", type=int, default=0, metavar="N",
                    help="Add N random panels (hephaestos.simulation.random_workpieces, seeds 300...).")
    ap.add_argument("--first-panel", type=int, default=300, metavar="K",
                    help="The panels' first seed (default 300, whose panels the held-out tables use).")
    ap.add_argument("--only-generated", action="store_true", help="Leave the bundled workpieces out.")
    args = ap.parse_args()
    fx = bundled_fixture()
    cams = {c.name: c for c in fx.cameras}
    wps = ([] if args.only_generated else list(fx.workpieces)) + [random_workpiece(args.first_panel + i)[0]
                                                                  for i in range(args.generated)]
    wps = [w for w in wps if not args.workpieces or w.code in args.workpieces]
    # Warm up the detector's compiled kernels so that the timing is of the work.
    warm = np.random.default_rng(0).integers(40, 200, (128, 128)).astype(np.uint8)
    warm[:, 64:] //= 2
    detect_sequence([warm], [_ideal(cams["thesis-mx"])])
    for trajectory in (["sweep", "arc"] if args.trajectory == "both" else [args.trajectory]):
        print(f"\n{trajectory} ({TRAJECTORIES[trajectory].__doc__}), seeds {args.seeds}\n")
        rows = [row for cname in args.cameras
                for row in _camera_rows(cname, [run_case(wp, cams[cname], seed, trajectory)
                                                for wp in wps for seed in args.seeds])]
        _print_table(rows)


def _camera_rows(cname, cases) -> list[tuple]:
    """One table row per method: the cases of one camera summed."""
    rows = []
    seconds = float(np.median([case["seconds"] for case in cases]))
    for m in ("ours", "planes only", "seed", "cv2"):
        a = {"seam": [], "visible": 0, "near": 0, "flag": 0, "bad": 0, "measured": 0, "false": 0, "faces": 0}
        for case in cases:
            res, seam_err, faces = case[m]
            a["faces"] += faces
            a["visible"] += len(case["visible"])
            a["seam"] += [seam_err[s] for s in case["visible"] if s in seam_err]
            a["near"] += res["near_motion"]
            a["flag"] += res["flag_ok"]
            a["bad"] += res["measured_bad"]
            a["measured"] += res["measured"]
            a["false"] += res["false"]
        e = np.asarray(a["seam"])
        med = float(np.median(e)) if len(e) else np.nan
        p95 = float(np.percentile(e, 95)) if len(e) else np.nan
        rows.append((cname, m, len(e), a["faces"], a["visible"], med, p95, a["flag"], a["near"], a["bad"],
                     a["measured"], a["false"], seconds))
    return rows


def _print_table(rows) -> None:
    print("| camera | method | seams measured / visible (on a face) | median error (% of D) | 95th pct (% of D) | "
          "near-motion lines flagged | measured lines > 1 % | false lines measured | time 20 frames (s) |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for c, m, n, faces, v, med, p95, fl, near, bad, meas, false, t in rows:
        print(f"| {c} | {m} | {n} / {v} ({faces}) | {med:.3f} | {p95:.3f} | {fl} / {near} | {bad} / {meas} | "
              f"{false} | {t:.2f} |")


def _ideal(cam):
    from hephaestos.surveys.sequence import sequence_cameras

    t = Trajectory(name="w", start=Pose(name="w", position=(0, 0, 1000), look_at=(0, 0, 0), up=(0, 1, 0)),
                   moves=[(1.0, 0.0, 0.0)])
    return sequence_cameras(cam, t)[0]


if __name__ == "__main__":
    main()
