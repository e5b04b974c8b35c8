"""The engine's time with durable_json's fast path against the token walk it skips.

    python benchmarks/bench_durable_json.py

Every fact text goes to durable_rules through :func:`hephaestos.engine.durable_json.dumps`,
which must give a decimal point to numbers such as ``1e-05`` (durable misreads them). The
peer is the walk over every token of the text (what ``dumps`` did before it first tests
whether the text holds an exponent at all). Both run on the same engine and drawing,
interleaved; medians of the process's CPU time.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_engine import drawing  # noqa: E402

import hephaestos.engine.durable_json as durable_json  # noqa: E402
from hephaestos.engine import Engine  # noqa: E402
from hephaestos.engine.rulebases import resolve_rules  # noqa: E402

CASES = [("default", 300), ("default", 3000), ("linesel-1992", 300), ("linesel-1992", 3000)]


def token_walk(value, **kwargs) -> str:
    """The peer: every string and number of the text visited by the pattern's callback."""
    return durable_json._TOKEN.sub(durable_json._fix, json.dumps(value, **kwargs))


def main(repeat: int = 9) -> None:
    fast = durable_json.dumps
    print("| rule base | lines | token walk (ms CPU) | fast path (ms CPU) | ratio |")
    print("|---|---:|---:|---:|---:|")
    for rules, n in CASES:
        engine, lines = Engine.load(resolve_rules(rules)), drawing(n)
        engine.enhance(lines)
        times: dict[str, list[float]] = {"walk": [], "fast": []}
        try:
            for _ in range(repeat):
                for name, dumps in (("walk", token_walk), ("fast", fast)):
                    durable_json.dumps = dumps
                    start = time.process_time()
                    engine.enhance(lines)
                    times[name].append(time.process_time() - start)
        finally:
            durable_json.dumps = fast
        walk, quick = (sorted(v)[len(v) // 2] * 1000 for v in (times["walk"], times["fast"]))
        print(f"| {rules} | {n:,} | {walk:.1f} | {quick:.1f} | {quick / walk:.2f} |")
    print(f"\nload average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs; medians of {repeat}")


if __name__ == "__main__":
    main()
