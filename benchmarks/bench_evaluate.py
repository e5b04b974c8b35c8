"""``hephaestos evaluate`` on a corpus (issue 10): wall time against the single-image survey time.

Target (issue 10): ``evaluate`` on a corpus of 200 512x512 images, on a 2-core machine,
within 1.3 x (single-image survey time x 200 / cores), with a progress bar.

- A corpus of N scenes of the default family (512x512, seeds 0 ... N-1) is written
  with :func:`hephaestos.simulation.corpus.write_corpus` into a temporary folder.
- The single-image survey time is the median, over a sample of items, of
  :func:`hephaestos.surveys.evaluation.evaluate_item` (what ``evaluate`` runs per item:
  detection, the default rule base's ``enhance``, the scoring) in this process, the rule
  base loaded beforehand (as each worker loads it once).
- The measured time is the wall time of the real CLI, ``hephaestos evaluate CORPUS
  --rules default --jobs 2 --json FILE``, in a subprocess: process start, imports, the
  workers' start and rule base loading included. The time the CLI reports itself
  (from the start of the progress bar to the end) is shown beside it.

Expected = median x N / cores (cores = ``os.cpu_count()``); the target is met when
measured / expected <= 1.3. ``--quick`` also times ``--jobs 1`` for the parallel
speed-up. The load average (``os.getloadavg``) is printed before and after: on a
shared machine, other work slows every figure.

Run: ``python benchmarks/bench_evaluate.py [--quick] [--count N] [--sample K]``
(``--quick``: 40 items, about 1.5 minutes; the full 200 items about 5 minutes on a loaded 2-CPU machine,
a minute of it writing the corpus).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hephaestos.engine import default_rules_path
from hephaestos.simulation.corpus import write_corpus
from hephaestos.surveys.corpus import read_corpus
from hephaestos.surveys.evaluation import cached_engine, evaluate_item

TARGET = 1.3
SIZE = 512
CLI = Path(sys.executable).with_name("hephaestos")


def _load() -> str:
    return " / ".join(f"{x:.2f}" for x in os.getloadavg())


def single_item_seconds(items, rules: str, sample: int) -> list[float]:
    """Wall seconds of evaluate_item on the first ``sample`` items, the rule base loaded first."""
    cached_engine(rules)
    evaluate_item(items[0], [rules])  # warm caches (imports, first detection)
    out = []
    for item in items[:sample]:
        start = time.perf_counter()
        evaluate_item(item, [rules])
        out.append(time.perf_counter() - start)
    return out


def run_cli(corpus: Path, jobs: int, json_out: Path) -> tuple[float, float, float]:
    """Wall seconds of ``hephaestos evaluate`` in a subprocess, the seconds it reports, and the items' summed seconds."""
    command = [str(CLI) if CLI.exists() else sys.executable, *([] if CLI.exists() else ["-m", "hephaestos"]),
               "evaluate", str(corpus), "--rules", "default", "--jobs", str(jobs), "--json", str(json_out)]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({done.returncode}):\n{done.stderr}")
    evaluation = json.loads(json_out.read_text(encoding="utf-8"))
    return wall, evaluation["seconds"], evaluation["item_seconds"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="40 items, and --jobs 1 timed too.")
    parser.add_argument("--count", type=int, help="Items of the corpus (default 200, --quick 40).")
    parser.add_argument("--sample", type=int, default=10, help="Items timed one by one for the median (default 10).")
    parser.add_argument("--jobs", type=int, default=2, help="Worker processes of the timed evaluate (default 2).")
    args = parser.parse_args(argv)
    count = args.count or (40 if args.quick else 200)
    cores = os.cpu_count() or 1
    rules = str(default_rules_path().resolve())
    load_start = _load()
    with tempfile.TemporaryDirectory(prefix="bench-evaluate-") as tmp:
        corpus = Path(tmp) / "corpus"
        start = time.perf_counter()
        write_corpus(corpus, count, size=SIZE)
        written = time.perf_counter() - start
        items = read_corpus(corpus)
        singles = single_item_seconds(items, rules, min(args.sample, count))
        median = statistics.median(singles)
        measured, reported, item_sum = run_cli(corpus, args.jobs, Path(tmp) / "eval.json")
        serial = run_cli(corpus, 1, Path(tmp) / "eval1.json") if args.quick else None
    load_end = _load()
    expected = median * count / cores
    ratio = measured / expected
    command = "python benchmarks/bench_evaluate.py" + (" --quick" if args.quick else "")
    print(f"Command: `{command}`\n")
    print(f"{count} items of {SIZE}x{SIZE} (default family, seeds 0-{count - 1}; written in {written:.1f} s), "
          f"{cores} cores, `evaluate --rules default --jobs {args.jobs}`; load average (1/5/15 min) "
          f"{load_start} before, {load_end} after.\n")
    print("| quantity | seconds |")
    print("|---|---:|")
    print(f"| single-image survey (evaluate_item), median of {len(singles)} "
          f"(min {min(singles):.3f}, max {max(singles):.3f}) | {median:.3f} |")
    print(f"| expected = median x {count} / {cores} | {expected:.1f} |")
    print(f"| measured: `evaluate --jobs {args.jobs}` wall time (process start included) | {measured:.1f} |")
    print(f"| of which the CLI reports (progress bar start to end) | {reported:.1f} |")
    print(f"| items' own seconds in the workers, summed / {args.jobs} (mean {item_sum / count:.3f} per item) "
          f"| {item_sum / args.jobs:.1f} |")
    if serial is not None:
        print(f"| `evaluate --jobs 1` wall time | {serial[0]:.1f} |")
    print()
    print(f"Ratio measured / expected: {ratio:.2f} (target <= {TARGET}): "
          f"{'target met' if ratio <= TARGET else 'target NOT met'}; reported / expected {reported / expected:.2f}.")
    if serial is not None:
        print(f"Speed-up of --jobs {args.jobs} over --jobs 1: {serial[0] / measured:.2f} x (wall).")
    return 0 if ratio <= TARGET else 1


if __name__ == "__main__":
    sys.exit(main())
