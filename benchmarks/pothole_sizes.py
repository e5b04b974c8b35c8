"""Potholes at any size (issue 9): the methods run on the frames of :mod:`pothole_cameras`, scored, as tables.

Run through ``python benchmarks/bench_potholes.py --any-size``. Methods, on
the same frames, interleaved frame by frame for time:

* **ours**: :func:`hephaestos.surveys.potholes.detect_potholes` as shipped:
  :func:`hephaestos.vision.blobs.find_bright_blobs` (the smooth background
  times the light of the shadows, read below the camera's horizon; the split
  disc sized by each blob) and :func:`hephaestos.domain_db.potholes.match_potholes`.
* **ours through rules/potholes.yaml**: the same blobs decided by the rule
  base, :class:`hephaestos.surveys.PotholeSurvey` (what ``hephaestos
  hypotheses --potholes`` runs).
* **issue 4's blobs**: ``find_bright_blobs(light="smooth",
  split_relative=0)``, the background of one smooth surface and the 7 px
  split disc, then the same match: the method before this work.
* **seed 001, histogram**: seed 001's plain histogram threshold (2.2.1: the
  valley of the bimodal histogram, here Otsu's threshold of the grey image),
  the same opening and lane-line removal by elongation, each blob's centroid
  back-projected as if it were the circle's centre and accepted when its area
  is within the model's tolerance of the expected area there and it does not
  touch the border.
* **seed 001, fixed 200**: the same with issue 4's fixed threshold of 200.

Scoring is that of ``bench_potholes._score``; "crossed by a shadow" and "on
a lane line" split the potholes by the frame's truth (a shadow polygon over
some of the rim; a lane line within the radius plus half its width of the
centre).
"""

from __future__ import annotations

import platform
import time

import cv2
import numpy as np

import pothole_cameras as frames
from bench_potholes import match_detections, seed001_potholes
from hephaestos.domain_db.potholes import MM_PER_FT as FT
from hephaestos.surveys import PotholeSurvey
from hephaestos.surveys.potholes import detect_potholes

__all__ = ["METHODS", "report", "run"]

METHODS = ("ours", "rules", "issue4", "seed001_otsu", "seed001_200")
NAMES = {"ours": "ours", "rules": "ours through rules/potholes.yaml", "issue4": "issue 4's blobs (smooth background)",
         "seed001_otsu": "seed 001, histogram (Otsu)", "seed001_200": "seed 001, fixed 200"}
CONDITIONS = ("shadow", "lane", "plain")
TARGET = dict(detection=0.98, false_per_100=0.5, distance_error=0.03)


def _ours(image, cam, model, **options):
    # As shipped: detect_potholes gives the blobs the camera's ground (below the horizon).
    _, match, _ = detect_potholes(image, cam, model, **options)
    ok = match.is_pothole
    return np.column_stack([match.world_x_mm[ok], match.world_y_mm[ok]])


def _rules(image, survey):
    hyps = survey.run(image).confirmed
    return np.array([h.world_point_mm[:2] for h in hyps if h.kind == "pothole"]).reshape(-1, 2)


def _otsu(image) -> float:
    level, _ = cv2.threshold(image, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    return float(level)


def _conditions(truth) -> list[str]:
    """Per pothole: crossed by a shadow, on a lane line, or neither."""
    out = []
    th = np.linspace(0, 2 * np.pi, 72, endpoint=False)
    for p in truth.potholes:
        rim_x, rim_y = p.x_mm + p.radius_mm * np.cos(th), p.y_mm + p.radius_mm * np.sin(th)
        shaded = any((np.asarray(s.distance(rim_x, rim_y)) < 0).any() for s in truth.shadows)
        lane = False
        for (ax, ay), (bx, by) in truth.lane_lines:
            e = np.array([bx - ax, by - ay])
            t = np.clip(np.dot([p.x_mm - ax, p.y_mm - ay], e) / e.dot(e), 0, 1)
            lane |= np.hypot(p.x_mm - ax - t * e[0], p.y_mm - ay - t * e[1]) < p.radius_mm + 0.5 * frames.LANE_WIDTH
        out.append("shadow" if shaded else "lane" if lane else "plain")
    return out


class _Score:
    def __init__(self):
        self.hits = self.targets = self.false = self.false_empty = 0
        self.errors, self.times = [], []
        self.by_condition = {c: [0, 0] for c in CONDITIONS}  # hits, targets
        self.hit_ranges, self.target_ranges = [], []

    def add(self, found, truth, cam, conditions, seconds):
        self.times.append(seconds)
        target, ranges, outcomes = match_detections(found, truth, cam)
        self.targets += int(target.sum())
        self.target_ranges += ranges[target].tolist()
        for j in np.flatnonzero(target):
            self.by_condition[conditions[j]][1] += 1
        for kind, j, error in outcomes:
            if kind == "hit":
                self.hits += 1
                self.errors.append(error)
                self.hit_ranges.append(ranges[j])
                self.by_condition[conditions[j]][0] += 1
            elif kind == "false":
                self.false += 1
                self.false_empty += not truth.potholes


def run(frames_per_texture: int, seed: int, cameras=None):
    """Scores ``{(camera, method): _Score}``, frame counts ``{camera: (frames, frames with no pothole)}``."""
    setups, pose, model = frames.camera_setups(cameras)
    scores, counts = {}, {}
    for setup in setups:
        cam = setup.camera
        survey = PotholeSurvey.from_records(setup.record, pose, model)
        rng = np.random.default_rng(seed)
        n = empty = 0
        for key in METHODS:
            scores[setup.name, key] = _Score()
        for i in range(frames_per_texture):
            for t, texture in enumerate(frames.TEXTURES):
                image, truth = frames.draw_frame(rng, setup, texture, seed=seed * 1000 + i * len(frames.TEXTURES) + t)
                n += 1
                empty += not truth.potholes
                conditions = _conditions(truth)
                calls = {"ours": lambda: _ours(image, cam, model),
                         "rules": lambda: _rules(image, survey),
                         "issue4": lambda: _ours(image, cam, model, light="smooth", split_relative=0),
                         "seed001_otsu": lambda: seed001_potholes(image, cam, model, _otsu(image)),
                         "seed001_200": lambda: seed001_potholes(image, cam, model, 200)}
                for key in METHODS:  # interleaved: every method sees the same machine load
                    began = time.perf_counter()
                    found = calls[key]()
                    scores[setup.name, key].add(found, truth, cam, conditions, time.perf_counter() - began)
        counts[setup.name] = (n, empty)
    return scores, counts, model


def _pct(x):
    return f"{100 * x:.2f} %"


def report(scores, counts, frames_per_texture: int, seed: int) -> str:
    """Markdown tables: per camera and method; per condition and distance for ours; the targets."""
    names = list(counts)
    setups = {s.name: s for s in frames.camera_setups(names)[0]}
    out = []
    total = sum(c[0] for c in counts.values())
    r = frames.RANGES
    out.append(f"{total} frames, seed {seed}: {frames_per_texture} per ground ({', '.join(frames.TEXTURES)}) and "
               f"camera; potholes {r['ahead_ft'][0]:g}-{r['ahead_ft'][1]:g} ft ahead, {r['on_lane']:.0%} put on a "
               f"lane line; a shadow in {r['shadow']:.0%} of the frames (light {r['shadow_light'][0]:g}-"
               f"{r['shadow_light'][1]:g}); gain {r['gain'][0]:g}-{r['gain'][1]:g}, noise sigma {r['noise'][0]:g}-"
               f"{r['noise'][1]:g}.\n")
    out.append("| camera | method | potholes in view <= 12 ft | detected | detection rate | false per 100 frames "
               "| false per 100 frames without a pothole | distance error median | p95 | max | within 3 % "
               "| median time (ms) |")
    out.append("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name in names:
        n, empty = counts[name]
        cam = setups[name].camera
        label = f"{name} ({cam.width}x{cam.height}, f = {cam.K[0, 0]:g} px)"
        for key in METHODS:
            s = scores[name, key]
            e = np.array(s.errors)
            rate = s.hits / s.targets if s.targets else float("nan")
            row = [label, NAMES[key], str(s.targets), str(s.hits), f"{rate:.3f}", f"{100 * s.false / n:.2f}",
                   f"{100 * s.false_empty / max(empty, 1):.2f}",
                   _pct(np.median(e)) if len(e) else "", _pct(np.percentile(e, 95)) if len(e) else "",
                   _pct(e.max()) if len(e) else "", f"{np.mean(e <= 0.03):.3f}" if len(e) else "",
                   f"{1000 * np.median(s.times):.1f}"]
            out.append("| " + " | ".join(row) + " |")
    out.append("")
    out.append("Detection by what crosses the pothole (potholes fully in view up to 12 ft):\n")
    out.append("| camera | method | " + " | ".join(f"{c}" for c in CONDITIONS) + " |")
    out.append("|---|---|" + "---:|" * len(CONDITIONS))
    for name in names:
        for key in ("ours", "issue4", "seed001_otsu"):
            cells = []
            for c in CONDITIONS:
                h, t = scores[name, key].by_condition[c]
                cells.append(f"{h}/{t} = {h / t:.3f}" if t else "")
            out.append(f"| {name} | {NAMES[key]} | " + " | ".join(cells) + " |")
    out.append("")
    edges = np.array([0, 6, 8, 10, 12.0]) * FT
    labels = ["up to 6 ft"] + [f"{edges[i] / FT:.0f}-{edges[i + 1] / FT:.0f} ft" for i in range(1, len(edges) - 1)]
    out.append("Detection by distance (ours; issue 4's blobs):\n")
    out.append("| camera | " + " | ".join(labels) + " |")
    out.append("|---|" + "---:|" * len(labels))
    for name in names:
        cells = []
        for a, b in zip(edges[:-1], edges[1:]):
            parts = []
            for key in ("ours", "issue4"):
                s = scores[name, key]
                t = np.sum((np.array(s.target_ranges) > a) & (np.array(s.target_ranges) <= b))
                h = np.sum((np.array(s.hit_ranges) > a) & (np.array(s.hit_ranges) <= b))
                parts.append(f"{h}/{t}" if t else "-")
            cells.append("; ".join(parts))
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    out.append("")
    out.append("| target (issue 9), per camera | " + " | ".join(names) + " |")
    out.append("|---|" + ":---:|" * len(names))
    for label, test in (
            (f"detection >= {TARGET['detection']} up to 12 ft",
             lambda s, n: (s.hits / max(s.targets, 1), s.hits / max(s.targets, 1) >= TARGET["detection"])),
            (f"<= {TARGET['false_per_100']} false per 100 frames",
             lambda s, n: (100 * s.false / n, 100 * s.false / n <= TARGET["false_per_100"])),
            (f"distance error <= {TARGET['distance_error']:.0%} (max)",
             lambda s, n: (max(s.errors) if s.errors else float("nan"),
                           bool(s.errors) and max(s.errors) <= TARGET["distance_error"]))):
        for key in ("ours", "rules"):
            cells = []
            for name in names:
                value, met = test(scores[name, key], counts[name][0])
                shown = _pct(value) if "distance" in label else f"{value:.3f}" if "detection" in label else f"{value:.2f}"
                cells.append(f"{shown} {'yes' if met else 'no'}")
            out.append(f"| {label}, {NAMES[key]} | " + " | ".join(cells) + " |")
    out.append("")
    out.append(f"Machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}, "
               f"numpy {np.__version__}, OpenCV {cv2.__version__} ({cv2.getNumThreads()} threads). Times: detection "
               f"only (blobs and match; for the rule base, the survey), not rendering.")
    return "\n".join(out)
