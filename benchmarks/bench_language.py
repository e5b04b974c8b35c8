"""Time the rule language: loading and checking a rule base, and evaluating lifted conditions.

The evaluator computes conditions for all lines of a drawing at once (numpy, no loop
over lines); this prints the median time of the linesel-style condition with a
quantifier over N lines and 5 N relations, with 10 % of the contrast values missing.

    python benchmarks/bench_language.py
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from hephaestos.engine.language import RelationEnv, evaluate, load_checked, parse_expression

ROOT = Path(__file__).resolve().parents[1]
CONDITION = (
    "MINLINELENGTH <= length <= MAXLINELENGTH and any(distance < DISTANCE1 and other.probability == 1.0) and contrast > 5"
)


def _median_ms(fn, repeat: int = 9) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1000 * float(np.median(times))


def _env(n: int, rng: np.random.Generator) -> tuple[dict, RelationEnv]:
    contrast = rng.uniform(0, 50, n)
    contrast[rng.random(n) < 0.1] = np.nan
    env = {"length": rng.uniform(0, 100, n), "contrast": contrast, "MINLINELENGTH": 20.0, "MAXLINELENGTH": 50.0, "DISTANCE1": 15.0}
    m = 5 * n
    rows = {"distance": rng.uniform(0, 30, m), "other.probability": rng.choice([0.5, 1.0], m)}
    return env, RelationEnv(np.sort(rng.integers(0, n, m)), n, rows)


def main() -> None:
    rng = np.random.default_rng(0)
    rules = sorted((ROOT / "rules").glob("*.yaml"))
    print("| rule base | load + check (ms, median) |")
    print("|---|---|")
    for path in rules:
        print(f"| {path.name} | {_median_ms(lambda: load_checked(path)):.1f} |")
    expr = parse_expression(CONDITION)
    print()
    print("| lines | relations | evaluate (ms, median) |")
    print("|---|---|---|")
    for n in (300, 3_000, 30_000):
        env, rel = _env(n, rng)
        print(f"| {n} | {5 * n} | {_median_ms(lambda: evaluate(expr, env, relations=rel)):.2f} |")


if __name__ == "__main__":
    main()
