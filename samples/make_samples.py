"""Regenerate the bundled sample images (deterministic).

    python samples/make_samples.py

- ``scene.png`` (+ ``scene.truth.json``): ``hephaestos synth --out samples/scene.png --seed 4
  --rotation 20 --l-struts 3 --brackets 4 --walls 2``, made by the command, not by this script.
- ``workpiece-stiff.png`` and ``pothole.png``: :func:`hephaestos.simulation.samples.render_sample`
  (the recipes the service's page renders its samples from).
- ``sequence-stiff/`` (20 frames and ``truth.json``): ``hephaestos render-sequence --workpiece WP-STIFF
  --camera thesis-mx --trajectory sweep-xy-1m --out samples/sequence-stiff`` (seed 0), made by the
  command, not by this script.
"""

from pathlib import Path

import cv2

from hephaestos.simulation.samples import render_sample

HERE = Path(__file__).resolve().parent


def main() -> None:
    for name in ("workpiece-stiff", "pothole"):
        cv2.imwrite(str(HERE / f"{name}.png"), render_sample(name))


if __name__ == "__main__":
    main()
