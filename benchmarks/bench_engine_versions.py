"""``Engine.enhance`` of this tree against another commit's: CPU per drawing, in alternating fresh processes.

The machine's speed wanders by tens of per cent from one minute to the next, so single timings
of two versions taken minutes apart compare nothing. Here each round runs one fresh process of
each version, one after the other, on the same drawings (``bench_engine.drawing``: detector-like
segments at the benchmark density) and rule bases; a process reports the median CPU time
(``time.process_time``) of ``--calls`` calls per drawing after two warm-up calls. The table gives
the median over the rounds of each version's time and the median of the per-round ratios.

The other version is checked out with ``git worktree`` into a temporary folder (removed after).

Run: ``python benchmarks/bench_engine_versions.py --against REV [--rounds 7] [--calls 30]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CASES = [("default", 300), ("default", 920), ("linesel-1992", 300), ("linesel-1992", 3000)]

# What one process runs: the version is the tree on the front of sys.path.
_TIMER = """
import json, statistics, sys, time
root = sys.argv[1]
sys.path[:0] = [root, root + "/benchmarks"]
import hephaestos
assert hephaestos.__file__.startswith(root), hephaestos.__file__
from bench_engine import drawing
from hephaestos.engine import Engine
from hephaestos.engine.api import default_rules_path
out = {}
for rules, n in json.loads(sys.argv[2]):
    engine, d = Engine.load(default_rules_path(rules)), drawing(n)
    engine.enhance(d), engine.enhance(d)
    times = []
    for _ in range(int(sys.argv[3])):
        start = time.process_time()
        engine.enhance(d)
        times.append(time.process_time() - start)
    out[f"{rules}:{n}"] = statistics.median(times) * 1e3
print(json.dumps(out))
"""


def _times(root: Path, calls: int) -> dict[str, float]:
    done = subprocess.run([sys.executable, "-c", _TIMER, str(root), json.dumps(CASES), str(calls)],
                          capture_output=True, text=True, check=True, cwd=root)
    return json.loads(done.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", required=True, help="The other commit (a revision git knows).")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--calls", type=int, default=30)
    args = parser.parse_args()
    here = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                          cwd=ROOT).stdout.strip()
    with tempfile.TemporaryDirectory(prefix="engine-versions-") as folder:
        other = Path(folder) / "tree"
        subprocess.run(["git", "worktree", "add", "--detach", str(other), args.against], cwd=ROOT, check=True,
                       capture_output=True)
        try:
            rounds = [(_times(other, args.calls), _times(ROOT, args.calls)) for _ in range(args.rounds)]
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(other)], cwd=ROOT, capture_output=True)
    print(f"this tree ({here}, with its uncommitted changes) against {args.against}; {args.rounds} rounds, "
          f"median CPU of {args.calls} calls per process\n")
    print(f"| rule base | lines | {args.against} (ms CPU) | this tree (ms CPU) | ratio (median of rounds) |")
    print("|---|---:|---:|---:|---:|")
    for rules, n in CASES:
        key = f"{rules}:{n}"
        old = statistics.median(r[0][key] for r in rounds)
        new = statistics.median(r[1][key] for r in rounds)
        ratio = statistics.median(r[1][key] / r[0][key] for r in rounds)
        print(f"| {rules} | {n:,} | {old:.1f} | {new:.1f} | {ratio:.2f} |")


if __name__ == "__main__":
    main()
