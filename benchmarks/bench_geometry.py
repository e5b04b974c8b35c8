"""Speed of ``candidate_pairs`` (grid spatial index) against brute force O(n^2).

Drawings: segments of uniform random length 5-100 px and direction, centres
uniform over a square image whose side grows with n so that the density
stays that of 3,000 lines in 1024x1024 px (seed 000, 7.2 speaks of drawings
of ~100 lines; a 1024x1024 detector output holds a few thousand). The peer
measures the exact segment distance of every pair i < j with the same
numpy code (in blocks of rows, to bound memory) and keeps those within the
radius; both return the same sorted (k, 2) array, which is checked.

Run: ``python benchmarks/bench_geometry.py [--radius 20] [--repeat 7] [--brute-repeat 3]``
(about a minute; the brute force at 10,000 segments runs once).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from hephaestos.engine.geometry import candidate_pairs, segment_distance

DENSITY = 3000 / 1024**2  # lines per px^2


def drawing(n: int, seed: int = 0) -> np.ndarray:
    """n segments of 5-100 px at the benchmark density."""
    rng = np.random.default_rng(seed)
    side = math.sqrt(n / DENSITY)
    centre = rng.uniform(0, side, (n, 2))
    half = rng.uniform(5, 100, n) / 2
    theta = rng.uniform(0, np.pi, n)
    d = np.stack([np.cos(theta), np.sin(theta)], axis=1) * half[:, None]
    return np.concatenate([centre - d, centre + d], axis=1)


def brute_force_pairs(segs: np.ndarray, radius: float, block: int = 256) -> np.ndarray:
    """Every pair i < j measured exactly; same output format as candidate_pairs."""
    n = len(segs)
    found_i, found_j = [], []
    for start in range(0, n, block):
        rows = np.arange(start, min(start + block, n))
        cols = np.arange(start + 1, n)
        i = np.repeat(rows, len(cols))
        j = np.tile(cols, len(rows))
        upper = j > i
        i, j = i[upper], j[upper]
        keep = segment_distance(segs[i], segs[j]) <= radius
        found_i.append(i[keep])
        found_j.append(j[keep])
    i, j = np.concatenate(found_i), np.concatenate(found_j)
    code = np.sort(np.concatenate([i * n + j, j * n + i]))
    return np.stack([code // n, code % n], axis=1).astype(np.int64)


def median_time(fn, repeat: int) -> tuple[float, np.ndarray]:
    """Median wall time of ``repeat`` calls and the last result."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--radius", type=float, default=20.0, help="pair radius in px (linesel: max of its distances)")
    parser.add_argument("--repeat", type=int, default=7, help="runs of candidate_pairs per size")
    parser.add_argument(
        "--brute-repeat", type=int, default=3, help="runs of the brute force at 1,000 and 3,000 (10,000: once, ~20 s)"
    )
    args = parser.parse_args()

    candidate_pairs(drawing(1000, 99), args.radius)  # warm up
    print(f"candidate_pairs vs brute force, radius {args.radius:g} px, density 3,000 lines / 1024^2 px")
    print(f"{'segments':>9} {'pairs':>9} {'grid ms':>9} {'brute ms':>10} {'ratio':>7}  equal")
    sizes, grid_times = [], []
    for n in (1000, 3000, 10000, 30000):
        segs = drawing(n)
        t_grid, pairs = median_time(lambda: candidate_pairs(segs, args.radius), args.repeat)
        sizes.append(n)
        grid_times.append(t_grid)
        if n <= 10000:
            runs = args.brute_repeat if n < 10000 else 1
            t_brute, want = median_time(lambda: brute_force_pairs(segs, args.radius), runs)
            same = "yes" if np.array_equal(pairs, want) else "NO"
            ratio = t_brute / t_grid
            print(f"{n:>9,} {len(pairs):>9,} {t_grid * 1e3:>9.1f} {t_brute * 1e3:>10.0f} {ratio:>7.0f}  {same}")
        else:
            print(f"{n:>9,} {len(pairs):>9,} {t_grid * 1e3:>9.1f} {'-':>10} {'-':>7}  -")
    exponent = np.polyfit(np.log(sizes), np.log(grid_times), 1)[0]
    print(f"medians of {args.repeat} (grid) and {args.brute_repeat} (brute; 1 at 10,000) runs; "
          f"grid time ~ n^{exponent:.2f} over {sizes[0]:,}-{sizes[-1]:,} segments")


if __name__ == "__main__":
    main()
