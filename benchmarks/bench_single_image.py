"""Single-image seam measurement (seed 000, 3.6) against the model-projection peers, on rendered workpieces (issue 11).

Every bundled workpiece is rendered (``hephaestos.simulation.workpieces``, thesis-mx,
512 x 512, the noise model of issue 2) from a few poses: straight down from 1 m and
1.5 m, the image turned by 30 degrees, and an oblique view from 0.35 D to the side;
WP-STIFF and WP-BRACKET also with the stiffener (bracket) 20 % thicker than the database
says (``scale`` (1, 1.2, 1): the feet 1 mm out), so that the true seam is off the
model's. The seam survey runs on the image as ``hephaestos hypotheses`` does; for each
confirmed seam of which a truth piece is visible:

* measured: ``SurveyResult.measured_seams`` (the supporting lines back-projected onto the
  seam face's plane, :mod:`hephaestos.surveys.seam_measure`);
* peer ``nominal``: the model seam (what the model projected through the image says);
* peer ``world_segment``: the hypothesis's ``world_segment_mm`` (the expected line shifted by the
  rules' averaged pixel offset, back-projected onto the seam's height).

Error of each: the largest distance (mm) of its two endpoints from the true seam's line
(the rendered workpiece's seam, ``RenderedScene.truth_seams``), in 3-D. Also ``z``: the
measured error divided by the reported sigma of the endpoints (how honest the
first-order uncertainty is), and whether it lies within 3 ``sigma_endpoints_total_mm`` (the fit's
sigma with the 0.5 px edge-position floor). Medians over the seams; the machine's load is printed.

Run: ``.venv/bin/python benchmarks/bench_single_image.py [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from hephaestos.domain_db import Pose, bundled_fixture
from hephaestos.simulation.workpieces import render_workpiece
from hephaestos.surveys import SeamSurvey

CAMERA, LIGHTING = "thesis-mx", "diffuse"
THICKER = {"WP-STIFF": {"S1": (1.0, 1.2, 1.0)}, "WP-BRACKET": {"K1": (1.0, 1.2, 1.0)}}


def _pick(records, key):
    return next(r for r in records if (getattr(r, "code", None) or r.name) == key)


def view_centre(wp) -> np.ndarray:
    pts = np.concatenate([np.asarray(s.path, float) for s in wp.seams])
    c = pts.mean(axis=0)
    return np.array([c[0], c[1], 0.0])


def poses(centre: np.ndarray, quick: bool) -> list[Pose]:
    out = []
    for d in (1000.0,) if quick else (1000.0, 1500.0):
        for r in (0.0, 30.0):
            up = (-np.sin(np.radians(r)), np.cos(np.radians(r)), 0.0)
            out.append(Pose(name=f"top-{d:.0f}-r{r:.0f}", position=tuple(centre + [0, 0, d]), look_at=tuple(centre),
                            up=up))
        out.append(Pose(name=f"oblique-y-{d:.0f}", position=tuple(centre + [0, -0.35 * d, d]), look_at=tuple(centre)))
    return out


def line_distance(points: np.ndarray, line: np.ndarray) -> float:
    """Largest distance (mm) of ``points`` (K, 3) from the infinite line through ``line`` (2, 3)."""
    u = (line[1] - line[0]) / np.linalg.norm(line[1] - line[0])
    rel = np.asarray(points, float) - line[0]
    return float(np.linalg.norm(rel - np.outer(rel @ u, u), axis=1).max())


def run(quick: bool, seed: int = 7):
    fx = bundled_fixture()
    cam, light = _pick(fx.cameras, CAMERA), _pick(fx.lighting, LIGHTING)
    rows, seconds = [], []
    for wp in fx.workpieces:
        for scale in [None] + ([THICKER[wp.code]] if wp.code in THICKER else []):
            for pose in poses(view_centre(wp), quick):
                scene = render_workpiece(wp, cam, pose, lighting=light, seed=seed, scale=scale)
                survey = SeamSurvey.from_records(wp, cam, pose, light)
                t0 = time.perf_counter()
                result = survey.run(scene.image)
                seconds.append(time.perf_counter() - t0)
                truth = {}
                for t in scene.truth_seams:
                    truth.setdefault(t.seam, t.world)
                hyps = {h.id: h for h in result.hypotheses}
                for m in result.measured_seams:
                    if m.seam not in truth:
                        continue
                    true_line = truth[m.seam]
                    h = hyps[m.hypothesis]
                    meas = np.reshape(m.endpoints_mm, (2, 3))
                    err = line_distance(meas, true_line)
                    nominal = line_distance(np.reshape(m.model_segment_mm, (2, 3)), true_line)
                    ws = line_distance(np.reshape(h.world_segment_mm, (2, 3)), true_line) if h.world_segment_mm else np.nan
                    sigma = max(m.sigma_endpoints_mm)
                    total = max(m.sigma_endpoints_total_mm)
                    rows.append((wp.code + ("*" if scale else ""), pose.name, m.seam, len(m.lines), m.uncertainty,
                                 err, nominal, ws, sigma, err / sigma, float(err <= 3 * total), float(m.crowded)))
    return rows, seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1 m views only")
    args = ap.parse_args()
    load = os.getloadavg()
    rows, seconds = run(args.quick)
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} (2 cores); {len(seconds)} surveys, "
          f"median survey {np.median(seconds):.2f} s")
    print(f"{'workpiece':12s} {'pose':16s} {'seam':5s} {'n':>2s} {'unc':4s} {'measured':>9s} {'nominal':>8s} "
          f"{'world_seg':>9s} {'sigma':>7s} {'z':>6s} crowded")
    for r in rows:
        print(f"{r[0]:12s} {r[1]:16s} {r[2]:5s} {r[3]:2d} {r[4]:4s} {r[5]:9.3f} {r[6]:8.3f} {r[7]:9.3f} {r[8]:7.3f} "
              f"{r[9]:6.1f} {'yes' if r[11] else 'no ':7s}{'' if r[10] else '  > 3 sigma_total'}")
    a = np.array([r[5:] for r in rows], float)
    crowded = a[:, 6] > 0
    for label, sel in (("all", np.ones(len(rows), bool)), ("off-model (*)", np.array(["*" in r[0] for r in rows])),
                       ("crowded (a model edge beside within 6 px)", crowded), ("not crowded", ~crowded)):
        if not sel.any():
            continue
        med = np.nanmedian(a[sel], axis=0)
        print(f"{label}: {sel.sum()} seams; median error measured {med[0]:.3f} mm, nominal {med[1]:.3f} mm, "
              f"world_segment {med[2]:.3f} mm; median sigma {med[3]:.3f} mm, median |z| {np.nanmedian(np.abs(a[sel, 4])):.1f}; "
              f"within 3 sigma_total {a[sel, 5].mean():.2f}; measured better than world_segment in "
              f"{(a[sel, 0] < a[sel, 2]).mean():.2f}")


if __name__ == "__main__":
    main()
