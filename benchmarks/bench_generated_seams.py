"""Seams on generated workpieces (issue 9, item 6): the seam survey on random panels, against exact truth.

Each of N random panels of ``hephaestos.simulation.random_workpieces.random_workpiece``
(seeds ``--seed-start`` .. + N - 1: two groundplates with a butt seam, 2-5 flat-bar
stiffeners crossing the joint, sometimes a wall, with it sometimes a bracket) is
rendered by ``hephaestos.simulation.workpieces.render_workpiece`` in its four views
(640 x 480 f = 800 px from 2.5 m straight down and tilted 8 degrees; the bundled
``thesis-mx`` straight down from 1 m and 1.5 m), under the ``diffuse`` light with the
noise model of issue 2 (``SceneSpec()``), each scene with its own seed.

Each scene's lines are detected once with the survey's options; the survey
(``SeamSurvey.from_records``: the generated records, the camera, the pose, the light)
judges them with the guided verification, and the peer, the same survey with
``guided=False`` (the detected lines alone, as ``bench_seams.py --wrong-workpiece``
runs it), judges the same lines. Scoring is ``bench_seams.score_seams``: a confirmed
hypothesis is true when both ends lie within 2 px of its visible truth seam; recall
over the seams of which at least 20 px are visible. Every seam missed is listed by
kind with the survey's first reason and the distance of its nearest parallel model
edge in the image.

Run: ``python benchmarks/bench_generated_seams.py --generated 20`` (held-out seeds
100..119 by default; ``--seed-start 0`` the development seeds; ``--per-scene`` every
scene's misses).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_seams import MIN_SEAM_PX, SEAM_TOL_PX, SEAM_TYPES, Case, _commit, _segment_distance  # noqa: E402
from bench_seams import score_seams, seam_error_px, visible_seams  # noqa: E402

from hephaestos.domain_db import bundled_fixture  # noqa: E402
from hephaestos.simulation.random_workpieces import random_workpiece  # noqa: E402
from hephaestos.simulation.scenes import SceneSpec  # noqa: E402
from hephaestos.simulation.workpieces import render_workpiece  # noqa: E402
from hephaestos.surveys.seams import SeamSurvey  # noqa: E402

TARGET = 0.95
ISSUE_PEER = {"recall": 0.84, "precision": 0.96}  # the other team's generator, as issue 9 reports it
SURVEYS = ("survey (guided)", "peer: lines only (guided=False)")


def view_label(pose_name: str) -> str:
    """``vga 2500 t8`` from a generated pose name ``GEN-0100-vga-2500-t8``."""
    return " ".join(pose_name.split("-")[2:])


def build(n: int, seed_start: int, supersample: int):
    """(Case, {survey: hypotheses}) of every generated scene."""
    light = next(lt for lt in bundled_fixture().lighting if lt.name == "diffuse")
    out = []
    for seed in range(seed_start, seed_start + n):
        wp, views = random_workpiece(seed)
        for k, (cam, pose) in enumerate(views):
            scene = render_workpiece(wp, cam, pose, lighting=light, noise=SceneSpec(), seed=10 * seed + k,
                                     supersample=supersample)
            survey = SeamSurvey.from_records(wp, cam, pose, light)
            detected = survey.detect(scene.image)
            drawing = detected.to_drawing()
            found = {name: survey.run(drawing, image=detected.image, guided=guided).hypotheses
                     for name, guided in zip(SURVEYS, (True, False))}
            case = Case(f"{wp.code} {view_label(pose.name)}", 0.0, scene, survey.scene, drawing,
                        (wp, cam, pose, light))
            out.append((case, found))
    return out


def neighbour_px(scene, code: str) -> float:
    """Distance (px) from the middle of seam ``code``'s longest visible piece to the nearest parallel other edge."""
    pieces = [s.segment for s in scene.truth_seams if s.seam == code]
    seg = max(pieces, key=lambda p: float(np.linalg.norm(p[1] - p[0])))
    mid, u = seg.mean(axis=0), (seg[1] - seg[0]) / np.linalg.norm(seg[1] - seg[0])
    best = np.inf
    for line in scene.truth_lines.lines:
        if getattr(line.attributes, "seam", None) == code:
            continue
        other = np.array([line.x1, line.y1, line.x2, line.y2], float)
        v = other[2:] - other[:2]
        if abs(u @ v) / max(np.linalg.norm(v), 1e-9) > np.cos(np.radians(5)):
            best = min(best, float(_segment_distance(mid[None], other)[0]))
    return best


def misses(case: Case, found) -> list[dict]:
    """The required seams without a true confirmed hypothesis, each with its kind and the survey's reason."""
    required = visible_seams(case.scene, MIN_SEAM_PX)
    wp = case.records[0]
    out = []
    for code, pieces in required.items():
        own = [h for h in found if h.seam == code]
        errs = [min(seam_error_px(np.asarray(h.image_segment), p) for p in pieces)
                for h in own if h.status == "confirmed" and h.image_segment is not None]
        if any(e <= SEAM_TOL_PX for e in errs):
            continue
        seam = next(s for s in wp.seams if s.code == code)
        kinds = [wp.part(p).kind.value for p in seam.parts if wp.part(p).kind.value != "groundplate"]
        if errs:
            reason = f"confirmed {min(errs):.1f} px off"
        elif own:
            first = next((r for r in own[0].rules if r.action == "reject"), None)
            reason = "rejected: " + (first.rule if first else (own[0].reasons or ["?"])[0])
        else:
            reason = "no hypothesis"
        out.append({"scene": case.label, "seam": code, "type": seam.type.value, "part": kinds[0] if kinds else "plate",
                    "reason": reason, "why": f"confirmed > {SEAM_TOL_PX:.0f} px off" if errs else reason,
                    "neighbour": neighbour_px(case.scene, code)})
    return out


def totals(rows: list[dict]) -> tuple[int, int, int, int]:
    return tuple(sum(r[k] for r in rows) for k in ("visible", "found", "confirmed", "true"))


def print_tables(results, name: str) -> list[dict]:
    scored = [(case, score_seams(case, found[name])) for case, found in results]
    print(f"\n#### {name}\n")
    print("| view | scenes | visible seams | found | confirmed | true | recall | precision | error median (px) |")
    print("|:---|---:|---:|---:|---:|---:|---:|---:|---:|")
    views = list(dict.fromkeys(view_label(c.records[2].name) for c, _ in results))
    cameras = list(dict.fromkeys(v.split()[0] for v in views))  # vga: the issue's own geometry
    for view in views + [f"{c} (all its views)" for c in cameras] + ["all"]:
        rows = [r for c, r in scored if view == "all" or view_label(c.records[2].name) == view
                or view == f"{view_label(c.records[2].name).split()[0]} (all its views)"]
        vis, fnd, conf, tru = totals(rows)
        err = [e for r in rows for e in r["errors"]]
        print(f"| {view} | {len(rows)} | {vis} | {fnd} | {conf} | {tru} | {fnd / max(vis, 1):.3f} | "
              f"{tru / max(conf, 1):.3f} | {statistics.median(err) if err else float('nan'):.2f} |")
    print("\n| seam type | visible | found | confirmed | true | recall | precision |\n|:---|---:|---:|---:|---:|---:|---:|")
    for t in SEAM_TYPES:
        v, f, c, tr = (sum(r["by_type"][t][i] for _, r in scored) for i in range(4))
        print(f"| {t} | {v} | {f} | {c} | {tr} | {f / max(v, 1):.3f} | {tr / max(c, 1):.3f} |")
    vis, fnd, conf, tru = totals([r for _, r in scored])
    recall, precision = fnd / max(vis, 1), tru / max(conf, 1)
    print(f"\n| target (issue 9) | measured | met |\n|---|---:|:---:|\n"
          f"| recall >= {TARGET} within {SEAM_TOL_PX:.0f} px | {recall:.3f} | {'yes' if recall >= TARGET else 'no'} |\n"
          f"| precision >= {TARGET} within {SEAM_TOL_PX:.0f} px | {precision:.3f} | "
          f"{'yes' if precision >= TARGET else 'no'} |")
    missed = [m for case, found in results for m in misses(case, found[name])]
    wrong = [(case.label, h.seam, h.seam_type) for case, found in results for h in found[name]
             if h.status == "confirmed" and h.seam is not None and not _true(case, h)]
    print(f"\nMissed seams by kind ({len(missed)}); neighbour: nearest parallel model edge in the image, px:\n")
    print("| seam type | part | reason | count | neighbour median (px) | neighbour < 3 px |\n|:---|:---|:---|---:|---:|---:|")
    groups = Counter((m["type"], m["part"], m["why"]) for m in missed)
    for (t, p, why), k in sorted(groups.items(), key=lambda x: -x[1]):
        near = [m["neighbour"] for m in missed if (m["type"], m["part"], m["why"]) == (t, p, why)]
        print(f"| {t} | {p} | {why} | {k} | {statistics.median(near):.1f} | {sum(x < 3 for x in near)} |")
    print(f"\nWrong confirmations ({len(wrong)}): " + (", ".join(f"{s} ({t}) in {lab}" for lab, s, t in wrong) or "none"))
    return missed


def _true(case: Case, h) -> bool:
    shown = visible_seams(case.scene)
    return (h.seam in shown and h.image_segment is not None
            and min(seam_error_px(np.asarray(h.image_segment), p) for p in shown[h.seam]) <= SEAM_TOL_PX)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--generated", type=int, default=20, metavar="N", help="random workpieces (4 views each)")
    parser.add_argument("--seed-start", type=int, default=100, help="first workpiece seed (100+: held out)")
    parser.add_argument("--supersample", type=int, default=8, help="renderer sub-samples per pixel side")
    parser.add_argument("--per-scene", action="store_true", help="list every missed seam")
    args = parser.parse_args()
    load0, t0 = os.getloadavg(), time.perf_counter()
    results = build(args.generated, args.seed_start, args.supersample)
    wps = [random_workpiece(s)[0] for s in range(args.seed_start, args.seed_start + args.generated)]
    kinds = Counter(p.kind.value for w in wps for p in w.parts)
    print(f"{len(results)} scenes of {len(wps)} generated workpieces (seeds {args.seed_start}-"
          f"{args.seed_start + args.generated - 1}: {', '.join(f'{v} {k}' for k, v in kinds.items())}) rendered, "
          f"detected and surveyed twice in {time.perf_counter() - t0:.0f} s.")
    for name in SURVEYS:
        missed = print_tables(results, name)
        if args.per_scene:
            for m in missed:
                print(f"- {m['scene']}: {m['seam']} ({m['type']}, {m['part']}): {m['reason']}, "
                      f"neighbour {m['neighbour']:.1f} px")
    print(f"\nThe issue's figures for the other team's generator: recall {ISSUE_PEER['recall']}, precision "
          f"{ISSUE_PEER['precision']} (not re-run here: their generator is not ours).")
    print(f"\nMachine: {platform.machine()}, {os.cpu_count()} cores, load average {load0[0]:.2f} at the start and "
          f"{os.getloadavg()[0]:.2f} at the end; Python {platform.python_version()}, numpy {np.__version__}. "
          f"Code: commit {_commit()}. Total {time.perf_counter() - t0:.0f} s.")


if __name__ == "__main__":
    sys.exit(main())
