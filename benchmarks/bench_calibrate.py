"""Calibrating the default rule base's evidence weights: held-out F1 before and after, on families not fitted on.

Two set-ups, each fitting the weights (``hephaestos.surveys.rule_fitting.calibrate``, a seeded
30 % of the fit items held out of the fit) and then scoring the default parameters (the peer)
and the fitted ones in the same run:

1. fitted on the tuning seeds of ``default`` and ``clutter``, reported on the held-out seeds of
   ``low-contrast`` and ``high-noise`` (families the fit never saw; not looked at while this
   was developed);
2. (``--in-family``) fitted on the tuning seeds of ``low-contrast``, reported on its held-out
   seeds: whether fitting to a family's own scenes helps it.

Length-weighted precision, recall and F1 over each corpus
(:func:`hephaestos.surveys.evaluation.summarise`), and the median of the items' own F1 with the
ratio fitted/default; the machine load is printed.

Run: ``.venv/bin/python benchmarks/bench_calibrate.py [--size 512] [--count 8] [--in-family]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from hephaestos.engine import Engine, default_rules_path
from hephaestos.simulation.corpus import write_corpus
from hephaestos.simulation.families import HELD_OUT_SEEDS, TUNING_SEEDS
from hephaestos.surveys.corpus import read_corpus
from hephaestos.surveys.rule_fitting import calibrate, prepare_items, score_parameters

SETUPS = {"across": (("default", "clutter"), ("low-contrast", "high-noise")),
          "in-family": (("low-contrast",), ("low-contrast",))}


def _items(root: Path, family: str, seeds, size: int):
    folder = root / f"{family}-{seeds[0]}"
    if not folder.exists():
        write_corpus(folder, len(seeds), family=family, size=size, first_seed=seeds[0])
    return prepare_items(read_corpus(folder))


def _row(label: str, n: int, before: dict, after: dict) -> str:
    mb, ma = statistics.median(before["item_f1"]), statistics.median(after["item_f1"])
    return (f"| {label} | {n} | {before['precision']:.3f} -> {after['precision']:.3f} | "
            f"{before['recall']:.3f} -> {after['recall']:.3f} | {before['f1']:.3f} | {after['f1']:.3f} | "
            f"{after['f1'] - before['f1']:+.3f} | {mb:.3f} -> {ma:.3f} ({ma / mb if mb else float('nan'):.3f}) |")


def run_setup(engine, root: Path, fit_families, report_families, size: int, count: int) -> None:
    fit_items = [it for f in fit_families for it in _items(root, f, TUNING_SEEDS[:count], size)]
    start = time.perf_counter()
    fitted = calibrate(default_rules_path(), fit_items, holdout=0.3, seed=0, engine=engine)
    seconds = time.perf_counter() - start
    print(f"\nfitted on {'+'.join(fit_families)} tuning seeds in {seconds:.1f} s; chosen: {fitted.chosen}; "
          f"load average {os.getloadavg()[0]:.2f}")
    print("parameters: " + ", ".join(f"{k}={v}" for k, v in fitted.parameters.items()))
    print("| items | n | precision | recall | F1 default | F1 fitted | F1 change | median item F1 (ratio) |")
    print("|---|---|---|---|---|---|---|---|")
    print(_row("fit: training", len(fitted.training), fitted.before["training"], fitted.after["training"]))
    print(_row("fit: held-out", len(fitted.held_out), fitted.before["held_out"], fitted.after["held_out"]))
    for family in report_families:
        items = _items(root, family, HELD_OUT_SEEDS[:count], size)
        print(_row(f"{family} held-out seeds", len(items), score_parameters(engine, items, None)[0],
                   score_parameters(engine, items, fitted.parameters)[0]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--count", type=int, default=8, help="Seeds per family (at most 8).")
    parser.add_argument("--in-family", action="store_true", help="Also the in-family set-up (2).")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; {args.size} px, {args.count} seeds/family")
    engine = Engine.load(default_rules_path())
    setups = ["across"] + (["in-family"] if args.in_family else [])
    with tempfile.TemporaryDirectory() as tmp:
        for name in setups:
            run_setup(engine, Path(tmp), *SETUPS[name], args.size, args.count)


if __name__ == "__main__":
    main()
