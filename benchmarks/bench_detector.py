"""The vision benchmark of issue 2: our line detector against OpenCV's LSD, same images, same run.

Scenes come from :mod:`hephaestos.simulation.scenes` (ship parts seen from above,
edge contrast 6-25 grey levels, noise sigma 4, blur sigma 1.2, rust texture,
spots, illumination ramp) at several seeds and rotations, including 0, 30 and
45 degrees. Ours is what users run: :func:`hephaestos.vision.pipeline.detect_image`
with its defaults, i.e. :func:`hephaestos.vision.preprocess.preprocess`
(check, automatic stretch, 7x7 Gaussian) followed by
:func:`hephaestos.vision.detector.detect_lines` (detection and every
attribute of seed 000, 6.7). The two halves are timed apart, and each scene
checks that they give exactly the lines ``detect_image`` gives. The peer is
``cv2.createLineSegmentDetector()`` with its defaults on the camera image
itself (LSD smooths internally), and, for reference, on our preprocessed
image. Both are scored by :func:`hephaestos.simulation.scoring.score_segments`
(length-weighted, 2 px, 7.5 degrees, covering).

Times are medians over scenes of the median of ``--repeat`` runs, ours and
LSD interleaved so that both see the same machine load. Peak memory is the
maximum resident set size of a child process that runs one 2048x2048
``detect_image`` (``resource.getrusage(RUSAGE_CHILDREN)``; the
child is started while this process is small, because Linux starts a
child's ``ru_maxrss`` at its parent's).

Run: ``python benchmarks/bench_detector.py`` (about two minutes) or with
``--quick``; ``--stages`` times each step of the detector instead. Prints
Markdown tables and writes nothing else.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time

import cv2
import numpy as np

from hephaestos.simulation.scoring import score_segments
from hephaestos.vision.detector import detect_lines
from hephaestos.vision.noise import measure_noise, sample_spacing
from hephaestos.vision.pipeline import detect_image
from hephaestos.vision.preprocess import preprocess
from hephaestos.simulation.scenes import SceneSpec, make_scene

FULL = dict(seeds=(0, 1, 2, 3), rotations=(0.0, 22.5, 30.0, 45.0), large=((0, 0.0), (1, 45.0)), repeat=5)
QUICK = dict(seeds=(0,), rotations=(0.0, 30.0, 45.0), large=((0, 30.0),), repeat=2)
LARGE = 2048
GIB = 1 << 30


def _lsd_segments(lsd, image_u8: np.ndarray) -> np.ndarray:
    lines = lsd.detect(image_u8)[0]
    return np.zeros((0, 4)) if lines is None else lines.reshape(-1, 4).astype(np.float64)


def _timed(function, repeat: int):
    """The result of ``function()`` and the median of ``repeat`` wall-clock times (s)."""
    times = []
    for _ in range(repeat):
        began = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - began)
    return result, float(np.median(times))


def _run_scene(spec: SceneSpec, lsd, repeat: int) -> dict:
    """Score and time ours and LSD on one scene."""
    scene = make_scene(spec)
    truth = scene.truth_segments
    (grey, report), t_filter = _timed(lambda: preprocess(scene.image), repeat)
    # The noise level as detect_image measures it (not timed: bench_drawing.py times it), so that the
    # steps that need it (the bridges between pieces of one edge) run as they do for users.
    detect = dict(noise=measure_noise(scene.image.astype(np.float32), report),
                  nfa_spacing=sample_spacing(report.filter, report.sigma))
    ours_times, lsd_times = [], []
    for _ in range(repeat):  # interleaved: both see the same load
        detection, t = _timed(lambda: detect_lines(grey, **detect), 1)
        ours_times.append(t)
        lsd_lines, t = _timed(lambda: _lsd_segments(lsd, scene.image), 1)
        lsd_times.append(t)
    if not np.array_equal(detect_image(scene.image).detection.endpoints, detection.endpoints):
        raise RuntimeError(f"seed {spec.seed}, rotation {spec.rotation}: timed halves differ from detect_image")
    filtered_u8 = np.clip(np.rint(grey), 0, 255).astype(np.uint8)
    ours = score_segments(detection.endpoints, truth)
    uncut = score_segments(detect_lines(grey, split_rms=0.0, attributes=False, **detect).endpoints, truth)
    theirs = score_segments(lsd_lines, truth)
    theirs_filtered = score_segments(_lsd_segments(lsd, filtered_u8), truth)
    return dict(
        seed=spec.seed, rotation=spec.rotation, size=spec.width, truth_lines=len(truth), stretched=report.stretched,
        grey_range=report.grey_range,
        ours_lines=len(detection.endpoints), lsd_lines=len(lsd_lines),
        ours_recall=ours.recall, ours_precision=ours.precision,
        uncut_recall=uncut.recall, uncut_precision=uncut.precision,
        lsd_recall=theirs.recall, lsd_precision=theirs.precision,
        lsdf_recall=theirs_filtered.recall, lsdf_precision=theirs_filtered.precision,
        t_filter=t_filter, t_ours=float(np.median(ours_times)), t_lsd=float(np.median(lsd_times)),
    )


def _child_memory() -> None:
    """In the child: read a 2048x2048 uint8 image from stdin, run detect_image, report memory."""
    image = np.frombuffer(sys.stdin.buffer.read(), np.uint8).reshape(LARGE, LARGE)
    before = _high_water_kib()
    detection = detect_image(image).detection
    print(json.dumps({"lines": len(detection.endpoints), "before_kib": before, "after_kib": _high_water_kib()}))


def _high_water_kib() -> int:
    """This process's own peak RSS (VmHWM, KiB): unlike ru_maxrss it does not start at the parent's."""
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("VmHWM:"))


def _start_memory_child() -> subprocess.Popen:
    """Start the memory child now, while this process is small.

    Linux carries the parent's peak RSS over into a child's ``ru_maxrss``
    when the child is spawned, so the child is started before any large
    scene exists here and is given its image later.
    """
    return subprocess.Popen(
        [sys.executable, os.path.abspath(__file__), "--child-memory"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )


def _peak_memory(child: subprocess.Popen, image: np.ndarray) -> dict:
    """Peak RSS (bytes) of the child process that runs one 2048x2048 detection."""
    out, err = child.communicate(np.ascontiguousarray(image).tobytes())
    if child.returncode != 0:
        raise RuntimeError(f"memory child failed ({child.returncode}): {err.decode()[-2000:]}")
    report = json.loads(out.decode().strip().splitlines()[-1])
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024  # Linux: KiB
    return dict(peak=peak, own_peak=report["after_kib"] * 1024, baseline=report["before_kib"] * 1024,
                lines=report["lines"])


def _median(rows: list[dict], key: str) -> float:
    return float(np.median([r[key] for r in rows]))


def _lowest(rows: list[dict], key: str) -> float:
    return float(np.min([r[key] for r in rows]))


def _most(rows: list[dict], key: str) -> int:
    return int(np.max([r[key] for r in rows]))


def _stretch_summary(rows: list[dict]) -> str:
    """How many scenes preprocessing stretched and how narrow their grey range was."""
    done = [r["stretched"] for r in rows if r["stretched"]]
    kinds = ", ".join(sorted(set(done))) or "none"
    used = _median(rows, "grey_range")
    return f"{len(done)} of {len(rows)} scenes ({kinds}); median grey range used (percentiles 1-99): {used:.0f} levels"


def _table(small: list[dict], large: list[dict], memory: dict, command: str) -> str:
    """The results as Markdown: quality, time, memory, and the targets of issue 2."""
    ratio_recall = _median(small, "ours_recall") / max(_median(small, "lsd_recall"), 1e-12)
    t512 = _median(small, "t_ours") / _median(small, "t_lsd")
    t2048 = _median(large, "t_ours") / _median(large, "t_lsd")
    ms = lambda rows, key: f"{1000 * _median(rows, key):.1f}"  # noqa: E731
    rotations = sorted({r["rotation"] for r in small})
    seeds = sorted({r["seed"] for r in small})
    out = [
        f"Command: `{command}`",
        "",
        f"{len(small)} scenes of 512x512 (seeds {', '.join(map(str, seeds))} x rotations "
        f"{', '.join(f'{r:g}' for r in rotations)} degrees; contrast 6-25, noise 4, blur 1.2, rust 4, 12 spots, "
        f"ramp 30); {len(large)} of {LARGE}x{LARGE} (same layout, zoomed). Medians over scenes.",
        "",
        f"Preprocessing stretched {_stretch_summary(small)}.",
        "",
        "| detector | recall (median) | recall (lowest) | precision | lines per scene (median, most) |",
        "|---|---:|---:|---:|---:|",
        f"| ours: detect_image defaults | {_median(small, 'ours_recall'):.3f} | {_lowest(small, 'ours_recall'):.3f} | "
        f"{_median(small, 'ours_precision'):.3f} | {_median(small, 'ours_lines'):.0f}, {_most(small, 'ours_lines')} |",
        f"| ours without cutting two-edge regions (split_rms=0, reference) | {_median(small, 'uncut_recall'):.3f} | "
        f"{_lowest(small, 'uncut_recall'):.3f} | {_median(small, 'uncut_precision'):.3f} | |",
        f"| OpenCV LSD (defaults, camera image) | {_median(small, 'lsd_recall'):.3f} | {_lowest(small, 'lsd_recall'):.3f} | "
        f"{_median(small, 'lsd_precision'):.3f} | {_median(small, 'lsd_lines'):.0f}, {_most(small, 'lsd_lines')} |",
        f"| OpenCV LSD on our preprocessed image (reference) | {_median(small, 'lsdf_recall'):.3f} | "
        f"{_lowest(small, 'lsdf_recall'):.3f} | {_median(small, 'lsdf_precision'):.3f} | |",
        f"| truth | | | | {_median(small, 'truth_lines'):.0f} |",
        "",
        "| image | ours: detection + attributes (ms) | LSD (ms) | ratio ours / LSD | preprocessing (ms, not in ratio) |",
        "|---|---:|---:|---:|---:|",
        f"| 512x512 | {ms(small, 't_ours')} | {ms(small, 't_lsd')} | {t512:.2f} | {ms(small, 't_filter')} |",
        f"| {LARGE}x{LARGE} | {ms(large, 't_ours')} | {ms(large, 't_lsd')} | {t2048:.2f} | {ms(large, 't_filter')} |",
        "",
        f"Peak memory of a child process running one {LARGE}x{LARGE} detect_image: "
        f"{memory['peak'] / 2**20:.0f} MiB (max RSS by getrusage; the child's own VmHWM: "
        f"{memory['own_peak'] / 2**20:.0f} MiB, of which {memory['baseline'] / 2**20:.0f} MiB before the detection: "
        "interpreter, numpy, OpenCV and the image).",
        "",
        "| target (issue 2) | measured | met |",
        "|---|---:|:---:|",
        f"| raw recall >= 0.90 | {_median(small, 'ours_recall'):.3f} | {_yes(_median(small, 'ours_recall') >= 0.90)} |",
        f"| our recall >= 2 x LSD recall | {ratio_recall:.2f} x | {_yes(ratio_recall >= 2.0)} |",
        f"| time ratio at 512x512 <= 1.0 | {t512:.2f} | {_yes(t512 <= 1.0)} |",
        f"| peak memory at {LARGE}x{LARGE} < 1 GiB | {memory['peak'] / 2**20:.0f} MiB | {_yes(memory['peak'] < GIB)} |",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} logical CPUs, Python {platform.python_version()}, "
        f"numpy {np.__version__}, OpenCV {cv2.__version__} ({cv2.getNumThreads()} threads). {_code_version()}",
    ]
    return "\n".join(out)


def _code_version() -> str:
    """The commit measured, and whether the vision code differs from it (others may be editing)."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    try:
        head = subprocess.run(["git", "-C", root, "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", root, "status", "--porcelain", "--", "hephaestos/vision"],
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "Code: not a git checkout."
    return f"Code: commit {head}" + (", with uncommitted changes in hephaestos/vision." if dirty else ".")


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def _per_scene(rows: list[dict]) -> str:
    head = (
        "| size | seed | rotation | ours R | ours P | LSD R | LSD P | ours ms | LSD ms |\n"
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|"
    )
    body = [
        f"| {r['size']} | {r['seed']} | {r['rotation']:g} | {r['ours_recall']:.3f} | {r['ours_precision']:.3f} | "
        f"{r['lsd_recall']:.3f} | {r['lsd_precision']:.3f} | {1000 * r['t_ours']:.1f} | {1000 * r['t_lsd']:.1f} |"
        for r in rows
    ]
    return "\n".join([head, *body])


def _stage_times(spec: SceneSpec, lsd, repeat: int) -> dict[str, float]:
    """Seconds (median of ``repeat``) of each step of ``detect_lines`` with its defaults, and of LSD.

    The steps are called as ``detect_lines`` calls them; the sum is a little
    below its time (argument checks, the label image, the result record).
    """
    from hephaestos.vision import fit, regions
    from hephaestos.vision.attributes import measure_region_pixels
    from hephaestos.vision.detector import DEFAULT_BRIDGE_FACTOR, DEFAULT_FLOOR_FACTOR, DEFAULT_SPLIT_RMS
    from hephaestos.vision.detector import _split_and_refit
    from hephaestos.vision.gradient import gradient_at
    from hephaestos.vision.gradient import compute_gradient, magnitude_median

    grey, _ = preprocess(make_scene(spec).image)
    camera = make_scene(spec).image
    times: dict[str, list[float]] = {}

    def step(name, function):
        began = time.perf_counter()
        result = function()
        times.setdefault(name, []).append(time.perf_counter() - began)
        return result

    for _ in range(repeat):
        g = step("gradient (Sobel, magnitude, orientation)", lambda: compute_gradient(grey))
        floor = step("floor (median of the magnitude)", lambda: DEFAULT_FLOOR_FACTOR * magnitude_median(g))
        pixels, labels, n = _timed_regions(step, g, floor, DEFAULT_BRIDGE_FACTOR * floor)

        def fit_step():
            values = gradient_at(grey, pixels.x, pixels.y)
            weights = np.square(values[3], dtype=np.float64)
            return values, weights, fit.fit_region_pixels(
                pixels, labels, n, g, weights=weights, extend=1.0, pixel_gradient=values[1:3])

        values, weights, lines = step("fit (with grey and gradient at the region pixels)", fit_step)

        parameters = {"split_rms": DEFAULT_SPLIT_RMS, "min_region_pixels": 9, "end_extension": 1.0}
        cut, _, lines = step(
            "split two-edge regions and fit again",
            lambda: _split_and_refit(pixels, labels, n, weights, values, lines, g, parameters),
        )
        image = pixels.image(cut)
        step("attributes (seed 000, 6.7)",
             lambda: measure_region_pixels(grey, g, pixels, cut, image, lines.endpoints, pixel_values=values))
        step("OpenCV LSD on the camera image", lambda: _lsd_segments(lsd, camera))
    return {name: float(np.median(values)) for name, values in times.items()}


def _timed_regions(step, g, floor: float, bridge_floor: float):
    """`region_pixels` with its defaults, step by step (the same calls in the same order)."""
    from hephaestos.vision import regions

    active = step("regions: ridges, sectors, active pixels (one compiled pass)", lambda: regions._active_pixels(
        g, 8, 0.0, floor, True, 4, bridge_floor))
    schemes = step("regions: labelling both schemes (union-find over the active pixels)", lambda: regions._label_schemes(
        active, 8, 0.0, True, 4, 8))
    return step("regions: resolution of the schemes, small regions", lambda: regions._resolved(active, schemes, 9))


def _stages_table(rows: list[dict[str, float]]) -> str:
    """Median over scenes of each step's time, and its share of our total."""
    names = list(rows[0])
    medians = {name: float(np.median([r[name] for r in rows])) for name in names}
    ours = sum(v for k, v in medians.items() if not k.startswith("OpenCV"))
    out = ["| step | ms | share of ours |", "|---|---:|---:|"]
    out += [f"| {k} | {1000 * v:.2f} | {'' if k.startswith('OpenCV') else f'{v / ours:.0%}'} |" for k, v in medians.items()]
    out.append(f"| sum of our steps | {1000 * ours:.2f} | |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 scenes at 512x512, 1 at 2048x2048, 2 repeats.")
    parser.add_argument("--per-scene", action="store_true", help="Also print one row per scene.")
    parser.add_argument("--stages", action="store_true", help="Only time each step of detect_lines at 512x512.")
    parser.add_argument("--child-memory", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child_memory:
        _child_memory()
        return
    plan = QUICK if args.quick else FULL
    if args.stages:
        lsd = cv2.createLineSegmentDetector()
        detect_image(make_scene(SceneSpec(width=64, height=64)).image)  # warm up
        specs = [SceneSpec(seed=s, rotation=r) for s in plan["seeds"] for r in plan["rotations"]]
        print(f"Command: `python benchmarks/bench_detector.py --stages{' --quick' if args.quick else ''}`\n")
        print(_stages_table([_stage_times(spec, lsd, plan["repeat"]) for spec in specs]))
        return
    child = _start_memory_child()
    lsd = cv2.createLineSegmentDetector()
    detect_image(make_scene(SceneSpec(width=64, height=64)).image)  # warm up
    small_specs = [SceneSpec(seed=s, rotation=r) for s in plan["seeds"] for r in plan["rotations"]]
    small = [_run_scene(spec, lsd, plan["repeat"]) for spec in small_specs]
    large_specs = [SceneSpec(seed=s, rotation=r, width=LARGE, height=LARGE) for s, r in plan["large"]]
    large = [_run_scene(spec, lsd, max(1, plan["repeat"] // 2)) for spec in large_specs]
    memory = _peak_memory(child, make_scene(large_specs[0]).image)
    command = "python benchmarks/bench_detector.py" + (" --quick" if args.quick else "")
    print(_table(small, large, memory, command))
    if args.per_scene:
        print()
        print(_per_scene(small + large))


if __name__ == "__main__":
    main()
