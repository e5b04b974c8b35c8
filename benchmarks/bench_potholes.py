"""The pothole benchmark of issue 4: seed 001's geometry, three grounds, lane lines, varied light.

Frames are rendered by :func:`hephaestos.simulation.ground.render_ground_frame`
through the ground homography of the bundled camera ``bearcat-pothole`` in
pose ``bearcat-4ft-12ft`` (seed 001, eq. 3-1: 4 ft high, the optical axis
meeting the ground 12 ft ahead; built with ``PinholeCamera.from_records``),
on grass, asphalt and sand. Each frame draws at random (seeded):

* the vehicle's place in a 10 ft track: yaw within +-10 degrees, offset
  within +-1.5 ft; the two white lane lines (3 in wide) at the track's edges;
* 0 (a quarter of the frames), 1 (half) or 2 (a quarter) potholes, 2 ft
  white circles, 3 to 12 ft ahead inside the track, apart from each other
  and from the lane lines;
* 0 to 6 small white spots (1 to 8 in across) 4 to 30 ft ahead;
* light: gain 0.55-1.3, a ramp of 0-50 % across the frame in any direction,
  offset -10..10 grey levels; defocus sigma 0.3-1.0 px; noise sigma 2-6.

Scoring. A detection is the world position a method reports for a blob it
accepts. It *hits* a truth pothole when it lies within 1 ft (the radius) of
its centre; detections near a pothole that is only partly in view are
counted apart (neither hit nor false); every other detection is a *false
pothole*. The detection rate is over the potholes fully in view (truth) up
to 12 ft away; the distance is horizontal, from the point below the camera
to the pothole's centre; its error is relative.

Methods, run on the same frames, interleaved for time:

* **ours**: :func:`hephaestos.vision.blobs.find_bright_blobs` (threshold from
  the histogram of the illumination-flattened frame, opening, lane-line
  removal) and :func:`hephaestos.domain_db.potholes.match_potholes` (the
  exact conic: ``locate_circle`` from the blob centre, then the axes, fill
  and angle against the expected ellipse, the model's 25 % tolerance).
* **naive (seed 001)**: a fixed global threshold of 200 grey levels, the same
  opening and lane-line removal by elongation (not our split opening, which
  makes the naive worse), every blob's centroid back-projected to the
  ground as if it were the circle's centre, accepted when its area is within
  25 % of the model's expected area there and it does not touch the border
  (seed 001 kept only the largest blob; all are kept here, in its favour).
* **ours through rules/potholes.yaml**: what ``hephaestos hypotheses
  --potholes`` runs, :class:`hephaestos.surveys.seams.PotholeSurvey`: the same
  blobs and match columns, decided by the rule base instead of the match's
  built-in criteria (the confirmed pothole hypotheses' world points).
* **ours, centroid as centre** (ablation): our blobs and match, but the
  distance from the back-projected centroid, to show what the conic adds.

Run: ``python benchmarks/bench_potholes.py`` (300 frames, about 80 s) or
``--quick`` (60 frames); ``--stress`` draws harder frames beyond the targets
(gain 0.4-1.6, ramp up to 90 %, noise sigma up to 10, up to 12 spots up to
1 ft across, potholes allowed on and across the lane lines). Prints Markdown
tables and writes nothing else.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from hephaestos.domain_db import PinholeCamera, bundled_fixture
from hephaestos.domain_db.conics import expected_ellipse, ground_homography
from hephaestos.domain_db.potholes import MM_PER_FT as FT
from hephaestos.domain_db.potholes import match_potholes
from hephaestos.vision.blobs import find_bright_blobs
from hephaestos.simulation.ground import Light, render_ground_frame

TEXTURES = ("grass", "asphalt", "sand")  # the grounds of issue 4's tables (gravel came with issue 9)
TRACK_HALF_WIDTH = 5 * FT
LANE_WIDTH = 76.2
NAIVE_THRESHOLD = 200
HIT_RADIUS = 1 * FT
MAX_RANGE = 12 * FT
METHODS = ("ours", "rules", "naive", "ours_centroid")
# The drawn ranges of a frame: the benchmark's (the targets of issue 4) and a
# harder stress setting beyond them (--stress).
NORMAL = dict(gain=(0.55, 1.3), ramp=(0.0, 0.5), offset=(-10, 10), noise=(2, 6), blur=(0.3, 1.0),
              spots=6, spot_radius=(12.7, 101.6), lane_margin=True)
STRESS = dict(gain=(0.4, 1.6), ramp=(0.0, 0.9), offset=(-20, 20), noise=(2, 10), blur=(0.3, 1.5),
              spots=12, spot_radius=(12.7, 152.4), lane_margin=False)


@dataclass
class Frame:
    image: np.ndarray
    truth: object
    texture: str


@dataclass
class Score:
    hits: int = 0
    targets: int = 0
    false: int = 0
    on_cut_off: int = 0
    rel_errors: list = field(default_factory=list)
    hit_ranges: list = field(default_factory=list)
    target_ranges: list = field(default_factory=list)
    times: list = field(default_factory=list)


def _camera():
    f = bundled_fixture()
    cams = {c.name: c for c in f.cameras}
    poses = {p.name: p for p in f.poses}
    cam = PinholeCamera.from_records(cams["bearcat-pothole"], poses["bearcat-4ft-12ft"])
    model = {m.name: m for m in f.pothole_models}["pothole-2ft"]
    # Seed 001, eq. 3-1: 4 ft high, the optical axis 12 ft ahead.
    assert abs(cam.C[2] - 4 * FT) < 1e-6 and np.allclose(cam.principal_ground_point()[:2], [0, 12 * FT])
    return cam, model


@dataclass(frozen=True)
class Track:
    """The vehicle's place in its 10 ft track (u across it, v along it): yaw and sideways offset."""

    yaw: float  # radians
    offset: float  # mm

    @classmethod
    def draw(cls, rng: np.random.Generator) -> "Track":
        """Yaw within +-10 degrees, offset within +-1.5 ft."""
        return cls(np.radians(rng.uniform(-10, 10)), rng.uniform(-1.5, 1.5) * FT)

    def to_world(self, u, v):
        """Track frame to the vehicle's world frame."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return (c * (u - self.offset) + s * v, -s * (u - self.offset) + c * v)

    def across(self, x, y):
        """World to track: the u of a world point."""
        return np.cos(self.yaw) * x - np.sin(self.yaw) * y + self.offset

    def lane_lines(self) -> list:
        """The track's two lane lines, from 5 ft behind to 80 ft ahead (world mm)."""
        return [(self.to_world(u, -5 * FT), self.to_world(u, 80 * FT)) for u in (-TRACK_HALF_WIDTH, TRACK_HALF_WIDTH)]


def _frame(rng: np.random.Generator, H: np.ndarray, texture: str, seed: int, cfg: dict = NORMAL) -> Frame:
    track = Track.draw(rng)
    lanes = track.lane_lines()
    n = rng.choice([0, 1, 1, 2])
    potholes: list[tuple[float, float, float]] = []
    for _ in range(200):  # rejection sampling of a few positions
        if len(potholes) == n:
            break
        y = rng.uniform(3, 12) * FT
        x = rng.uniform(-4, 4) * FT
        u = track.across(x, y)  # inside, clear of the lane lines
        margin = FT + 2 * LANE_WIDTH if cfg["lane_margin"] else 0.0  # stress: on or across a lane line
        if abs(u) > TRACK_HALF_WIDTH - margin:
            continue
        if any(np.hypot(x - p[0], y - p[1]) < 2.5 * FT for p in potholes):
            continue
        potholes.append((x, y, FT))
    spots: list[tuple[float, float, float]] = []
    for _ in range(int(rng.integers(0, cfg["spots"] + 1))):
        x, y, r = rng.uniform(-6, 6) * FT, rng.uniform(4, 30) * FT, rng.uniform(*cfg["spot_radius"])
        if all(np.hypot(x - p[0], y - p[1]) > FT + r + 50 for p in potholes):
            spots.append((x, y, r))
    light = Light(gain=rng.uniform(*cfg["gain"]), ramp=rng.uniform(*cfg["ramp"]), ramp_angle=rng.uniform(0, 360),
                  offset=rng.uniform(*cfg["offset"]))
    image, truth = render_ground_frame(H, texture=texture, potholes=potholes, lane_lines=lanes, spots=spots,
                                       light=light, noise=rng.uniform(*cfg["noise"]), blur=rng.uniform(*cfg["blur"]),
                                       lane_width_mm=LANE_WIDTH, seed=seed)
    return Frame(image, truth, texture)


def _ours(image, cam, model):
    blobs = find_bright_blobs(image)
    match = match_potholes(blobs, cam, model)
    ok = match.is_pothole
    ours = np.column_stack([match.world_x_mm[ok], match.world_y_mm[ok]])
    naive_centre = cam.back_project_to_plane(blobs.centroid[ok])[:, :2] if ok.any() else np.zeros((0, 2))
    return ours, naive_centre


def _rules(image, survey):
    hyps = survey.run(image).confirmed
    return np.array([h.world_point_mm[:2] for h in hyps if h.kind == "pothole"]).reshape(-1, 2)


def _survey():
    from hephaestos.surveys import PotholeSurvey

    f = bundled_fixture()
    pick = lambda records, name: next(r for r in records if r.name == name)  # noqa: E731
    return PotholeSurvey.from_records(pick(f.cameras, "bearcat-pothole"), pick(f.poses, "bearcat-4ft-12ft"),
                                      pick(f.pothole_models, "pothole-2ft"))


def seed001_potholes(image, cam, model, threshold: float = NAIVE_THRESHOLD) -> np.ndarray:
    """Seed 001's way: blobs above a fixed ``threshold``, each centroid back-projected as if it were the
    circle's centre and accepted when its area is within the model's tolerance of the expected area
    there and it does not touch the border; (n, 2) ground positions (mm)."""
    # No split opening: it is ours, and on bright sand it cuts the naive
    # threshold's large false regions into pothole-sized pieces (measured:
    # 24 instead of 7 false potholes per 100 sand frames).
    blobs = find_bright_blobs(image, threshold=threshold, split=0)
    if not len(blobs):
        return np.zeros((0, 2))
    ground = cam.back_project_to_plane(blobs.centroid, model.plane_z_mm)[:, :2]
    ok = np.isfinite(ground).all(axis=1)
    e = expected_ellipse(cam, np.where(ok[:, None], ground, 0.0), 0.5 * model.diameter_mm).ellipse
    with np.errstate(invalid="ignore", divide="ignore"):
        area_ratio = blobs.area / (np.pi * e.semi_major * e.semi_minor)
    accept = ok & (np.abs(area_ratio - 1) <= model.size_tolerance) & ~blobs.touches_border
    return ground[accept]


def match_detections(found: np.ndarray, truth, cam):
    """The scoring of every pothole benchmark: which detections hit which pothole.

    Returns ``(target, ranges, outcomes)``: per pothole, whether it counts (fully in view, up to
    MAX_RANGE) and its range from the camera (mm); per detection ``(kind, j, relative range
    error)``, kind ``"hit"`` (the first within HIT_RADIUS of a target), ``"cut_off"`` (near a
    pothole partly in view), ``"other"`` (a second hit, or near one beyond MAX_RANGE: neither hit
    nor false) or ``"false"``.
    """
    pots = truth.potholes
    centres = np.array([[p.x_mm, p.y_mm] for p in pots]).reshape(-1, 2)
    ranges = np.hypot(centres[:, 0] - cam.C[0], centres[:, 1] - cam.C[1])
    target = np.array([p.fully_in_view for p in pots], bool) & (ranges <= MAX_RANGE)
    hit = np.zeros(len(pots), bool)
    outcomes = []
    for d in found:  # a handful of detections per frame
        dist = np.hypot(*(centres - d).T) if len(pots) else np.zeros(0)
        j = int(np.argmin(dist)) if len(pots) else -1
        if j >= 0 and dist[j] <= HIT_RADIUS:
            if target[j] and not hit[j]:
                hit[j] = True
                r_est = np.hypot(d[0] - cam.C[0], d[1] - cam.C[1])
                outcomes.append(("hit", j, abs(r_est - ranges[j]) / ranges[j]))
            elif not pots[j].fully_in_view:
                outcomes.append(("cut_off", j, None))
            else:
                outcomes.append(("other", j, None))
        else:
            outcomes.append(("false", -1, None))
    return target, ranges, outcomes


def _score(score: Score, found: np.ndarray, truth, cam) -> None:
    target, ranges, outcomes = match_detections(found, truth, cam)
    score.targets += int(target.sum())
    score.target_ranges += ranges[target].tolist()
    for kind, j, error in outcomes:
        if kind == "hit":
            score.hits += 1
            score.rel_errors.append(error)
            score.hit_ranges.append(ranges[j])
        elif kind == "cut_off":
            score.on_cut_off += 1
        elif kind == "false":
            score.false += 1


def _timed(function, *args):
    began = time.perf_counter()
    out = function(*args)
    return out, time.perf_counter() - began


def run(frames_per_texture: int, seed: int, cfg: dict = NORMAL) -> tuple[dict, dict, int]:
    cam, model = _camera()
    H = ground_homography(cam, model.plane_z_mm)
    survey = _survey()
    rng = np.random.default_rng(seed)
    scores = {(m, t): Score() for m in METHODS for t in (*TEXTURES, "all")}
    n_frames = {t: 0 for t in (*TEXTURES, "all")}
    n_empty = 0
    for i in range(frames_per_texture):
        for texture in TEXTURES:
            frame = _frame(rng, H, texture, seed=seed * 100003 + i * 3 + TEXTURES.index(texture), cfg=cfg)
            n_empty += not frame.truth.potholes
            # Interleave the methods so both see the same machine load.
            (ours, centroid), t_ours = _timed(_ours, frame.image, cam, model)
            naive, t_naive = _timed(seed001_potholes, frame.image, cam, model)
            rules, t_rules = _timed(_rules, frame.image, survey)
            for key in (texture, "all"):
                n_frames[key] += 1
                for method, found, t in (("ours", ours, t_ours), ("rules", rules, t_rules), ("naive", naive, t_naive),
                                         ("ours_centroid", centroid, t_ours)):
                    _score(scores[method, key], found, frame.truth, cam)
                    scores[method, key].times.append(t)
    return scores, n_frames, n_empty


def _fmt(x, digits=3):
    return "" if x is None or (isinstance(x, float) and not np.isfinite(x)) else f"{x:.{digits}f}"


def report(scores, n_frames, n_empty, args) -> str:
    out = []
    total = n_frames["all"]
    cfg = STRESS if args.stress else NORMAL
    out.append(f"{'Stress setting: ' if args.stress else ''}{total} frames of 256x256 ({n_frames['grass']} each on "
               f"grass, asphalt, sand; {n_empty} with no pothole), seed {args.seed}; camera bearcat-pothole at 4 ft "
               f"looking 12 ft ahead (f = 256 px); gain {cfg['gain']}, ramp {cfg['ramp']}, noise sigma {cfg['noise']}, "
               f"up to {cfg['spots']} spots of radius up to {cfg['spot_radius'][1]:.0f} mm"
               f"{', potholes may lie on the lane lines' if not cfg['lane_margin'] else ''}.\n")
    out.append("| method | ground | potholes in view <= 12 ft | detected | detection rate | false per 100 frames "
               "| distance error median | p95 | max | within 5 % | on cut-off potholes |")
    out.append("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    names = {"ours": "ours", "rules": "ours through rules/potholes.yaml", "naive": "naive (seed 001)",
             "ours_centroid": "ours, centroid as centre"}
    for method in METHODS:
        for key in (*TEXTURES, "all"):
            s = scores[method, key]
            e = np.array(s.rel_errors)
            rate = s.hits / s.targets if s.targets else float("nan")
            row = [names[method], f"**{key}**" if key == "all" else key, str(s.targets), str(s.hits), _fmt(rate),
                   _fmt(100.0 * s.false / n_frames[key], 2),
                   _fmt(100 * np.median(e), 2) + " %" if len(e) else "",
                   _fmt(100 * np.percentile(e, 95), 2) + " %" if len(e) else "",
                   _fmt(100 * e.max(), 2) + " %" if len(e) else "",
                   _fmt(np.mean(e <= 0.05)) if len(e) else "", str(s.on_cut_off)]
            out.append("| " + " | ".join(row) + " |")
    out.append("")
    # Detection by distance.
    # The image's bottom row sees the ground 4 ft ahead: a whole pothole is at least about 5.1 ft away.
    edges = np.array([0, 7, 9, 10.5, 12.0]) * FT
    labels = ["up to 7.0 ft"] + [f"{edges[i] / FT:.1f}-{edges[i + 1] / FT:.1f} ft" for i in range(1, len(edges) - 1)]
    out.append("| method | " + " | ".join(labels) + " |")
    out.append("|---|" + "---:|" * (len(edges) - 1))
    for method in ("ours", "rules", "naive"):
        s = scores[method, "all"]
        t = np.histogram(s.target_ranges, edges)[0]
        h = np.histogram(s.hit_ranges, edges)[0]
        cells = [f"{hh}/{tt} = {hh / tt:.3f}" if tt else "" for hh, tt in zip(h, t)]
        out.append(f"| {names[method]} | " + " | ".join(cells) + " |")
    out.append("")
    o, nv = scores["ours", "all"], scores["naive", "all"]
    t_o, t_n = 1000 * np.median(o.times), 1000 * np.median(nv.times)
    rate_o, rate_n = o.hits / max(o.targets, 1), nv.hits / max(nv.targets, 1)
    eo, en = np.array(o.rel_errors), np.array(nv.rel_errors)
    ec = np.array(scores["ours_centroid", "all"].rel_errors)
    out.append("| measure | ours | naive (seed 001) | ratio ours / naive |")
    out.append("|---|---:|---:|---:|")
    out.append(f"| detection rate | {rate_o:.3f} | {rate_n:.3f} | {rate_o / rate_n:.2f} |" if rate_n else
               f"| detection rate | {rate_o:.3f} | {rate_n:.3f} | |")
    fo, fn = 100 * o.false / total, 100 * nv.false / total
    out.append(f"| false potholes per 100 frames | {fo:.2f} | {fn:.2f} | {fo / fn:.2f} |" if fn else
               f"| false potholes per 100 frames | {fo:.2f} | {fn:.2f} | |")
    if len(eo) and len(en):
        out.append(f"| median distance error | {100 * np.median(eo):.2f} % | {100 * np.median(en):.2f} % | "
                   f"{np.median(eo) / np.median(en):.2f} |")
    out.append(f"| median time per frame (ms) | {t_o:.2f} | {t_n:.2f} | {t_o / t_n:.2f} |")
    if len(ec):
        out.append(f"| (ablation) median distance error, our blobs with the centroid as centre | "
                   f"{100 * np.median(ec):.2f} % | | |")
    out.append("")
    within = np.mean(eo <= 0.05) if len(eo) else float("nan")
    out.append("| target (issue 4) | measured | met |")
    out.append("|---|---:|:---:|")
    out.append(f"| detection >= 0.95 of potholes fully in view up to 12 ft | {rate_o:.3f} | "
               f"{'yes' if rate_o >= 0.95 else 'no'} |")
    out.append(f"| at most 1 false pothole per 100 frames | {fo:.2f} | {'yes' if fo <= 1 else 'no'} |")
    out.append(f"| distance error within 5 % | {within:.3f} of hits within, max {100 * eo.max():.2f} % | "
               f"{'yes' if len(eo) and eo.max() <= 0.05 else 'no'} |" if len(eo) else "| distance error | | |")
    r = scores["rules", "all"]
    er = np.array(r.rel_errors)
    rate_r, fr = r.hits / max(r.targets, 1), 100 * r.false / total
    out.append(f"| the same through rules/potholes.yaml: detection, false per 100, max distance error | "
               f"{rate_r:.3f}, {fr:.2f}, {100 * er.max() if len(er) else float('nan'):.2f} % | "
               f"{'yes' if rate_r >= 0.95 and fr <= 1 and len(er) and er.max() <= 0.05 else 'no'} |")
    out.append(f"| (time per frame through the rule base: {1000 * np.median(r.times):.2f} ms median) | | |")
    out.append("")
    out.append(f"Machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}, "
               f"numpy {np.__version__}, OpenCV {cv2.__version__} ({cv2.getNumThreads()} threads). "
               f"Times: detection only (blobs and match), not rendering.")
    return "\n".join(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=100, help="Frames per ground texture (default 100).")
    parser.add_argument("--quick", action="store_true", help="20 frames per texture.")
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--stress", action="store_true",
                        help="Harder frames beyond the targets: gain 0.4-1.6, ramp to 90 %%, noise to 10, bigger "
                             "spots, potholes on the lane lines.")
    parser.add_argument("--any-size", action="store_true",
                        help="Issue 9's frames instead: four cameras, potholes 4-14 ft, shadows, lane lines, four "
                             "grounds (benchmarks/pothole_cameras.py); --frames per ground and camera (default 50, "
                             "--quick 10).")
    parser.add_argument("--camera", action="append", help="With --any-size: only this camera (repeatable).")
    args = parser.parse_args(argv)
    began = time.perf_counter()
    if args.any_size:
        import pothole_sizes

        n = 10 if args.quick else (args.frames if args.frames != parser.get_default("frames") else 50)
        scores, counts, _ = pothole_sizes.run(n, args.seed, args.camera)
        print(pothole_sizes.report(scores, counts, n, args.seed))
        print(f"\n(run took {time.perf_counter() - began:.0f} s)", file=sys.stderr)
        return 0
    n = 20 if args.quick else args.frames
    scores, n_frames, n_empty = run(n, args.seed, STRESS if args.stress else NORMAL)
    print(report(scores, n_frames, n_empty, args))
    print(f"\n(run took {time.perf_counter() - began:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
