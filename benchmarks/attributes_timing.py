"""Time and peak memory of ``measure_attributes`` (seed 000, 6.7) on realistic regions.

The regions and lines come from the project's detector
(``detect_lines(..., attributes=False)``, defaults) run on a scene of
plates with low-contrast edges (6-25 grey levels), smooth texture, blur
1.2, noise sigma 4 and the 7x7 Gaussian of preprocessing.

Run: ``python benchmarks/attributes_timing.py [--size 512] [--repeat 30]``.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import cv2
import numpy as np

from hephaestos.vision.attributes import measure_attributes
from hephaestos.vision.detector import detect_lines


def scene(size: int, seed: int = 0) -> np.ndarray:
    """Grey plates (contrast 6-25) with texture, blur 1.2 and noise sigma 4, then 7x7 Gaussian."""
    rng = np.random.default_rng(seed)
    img = np.full((size, size), 90.0, np.float32)
    for _ in range(max(6, size // 40)):
        centre = rng.uniform(0, size, 2)
        w, h = rng.uniform(size / 12, size / 3, 2)
        box = cv2.boxPoints(((float(centre[0]), float(centre[1])), (float(w), float(h)), float(rng.uniform(0, 180))))
        cv2.fillPoly(img, [box.astype(np.int32)], float(90 + rng.choice([-1, 1]) * rng.uniform(6, 25)))
    texture = cv2.GaussianBlur(rng.normal(0, 6, img.shape).astype(np.float32), (0, 0), 6)
    img = cv2.GaussianBlur(img + texture, (0, 0), 1.2) + rng.normal(0, 4, img.shape).astype(np.float32)
    return cv2.GaussianBlur(img, (7, 7), 0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--repeat", type=int, default=30)
    args = parser.parse_args()
    grey = scene(args.size)
    detection = detect_lines(grey, attributes=False)
    grad, labels, endpoints = detection.gradient, detection.labels, detection.endpoints
    grey8 = np.clip(grey, 0, 255).astype(np.uint8)
    lsd = cv2.createLineSegmentDetector()
    measure_attributes(grey, grad, labels, endpoints)  # warm up
    lsd.detect(grey8)
    ours, theirs = [], []
    for _ in range(args.repeat):  # interleaved, so that load on the machine hits both alike
        t0 = time.perf_counter()
        measure_attributes(grey, grad, labels, endpoints)
        t1 = time.perf_counter()
        lsd.detect(grey8)
        t2 = time.perf_counter()
        ours.append(t1 - t0)
        theirs.append(t2 - t1)
    tracemalloc.start()
    measure_attributes(grey, grad, labels, endpoints)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    ratio = np.median(np.array(ours) / np.array(theirs))
    print(
        f"size {args.size}x{args.size}: {endpoints.shape[0]} regions, {np.count_nonzero(labels)} labelled pixels\n"
        f"  measure_attributes  median {np.median(ours) * 1e3:7.2f} ms  (min {min(ours) * 1e3:.2f})\n"
        f"  OpenCV LSD detect   median {np.median(theirs) * 1e3:7.2f} ms  (min {min(theirs) * 1e3:.2f})\n"
        f"  median ratio attributes / LSD over {args.repeat} interleaved runs: {ratio:.3f}\n"
        f"  peak traced memory (numpy allocations inside measure_attributes): {peak / 2**20:.1f} MiB"
    )


if __name__ == "__main__":
    main()
