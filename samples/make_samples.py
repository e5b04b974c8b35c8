"""Regenerate the bundled sample images (deterministic).

    python samples/make_samples.py

- ``scene.png`` (+ ``scene.truth.json``): ``hephaestos synth --out samples/scene.png --seed 4
  --rotation 20 --l-struts 3 --brackets 4 --walls 2``, made by the command, not by this script.
- ``workpiece-stiff.png``: workpiece WP-STIFF of the bundled domain database seen by camera
  ``thesis-mx`` from pose ``top-down-1m``, rendered with the vision noise model (seed 3).
- ``pothole.png``: a 2 ft pothole 8 ft ahead and 1 ft right, between two lane lines, with a small
  white spot, on grass, seen by the seed 001 camera (4 ft high, looking 12 ft ahead).
- ``sequence-stiff/`` (20 frames and ``truth.json``): ``hephaestos render-sequence --workpiece WP-STIFF
  --camera thesis-mx --trajectory sweep-xy-1m --out samples/sequence-stiff`` (seed 0), made by the
  command, not by this script.
"""

from pathlib import Path

import cv2

from hephaestos.domain_db.camera import PinholeCamera
from hephaestos.domain_db.conics import ground_homography
from hephaestos.domain_db.fixtures import bundled_fixture
from hephaestos.simulation.workpieces import render_workpiece
from hephaestos.simulation.ground import render_ground_frame

HERE = Path(__file__).resolve().parent
FT = 304.8  # mm


def main() -> None:
    fixture = bundled_fixture()
    cameras = {c.name: c for c in fixture.cameras}
    poses = {p.name: p for p in fixture.poses}
    workpieces = {w.code: w for w in fixture.workpieces}

    scene = render_workpiece(workpieces["WP-STIFF"], cameras["thesis-mx"], poses["top-down-1m"], seed=3)
    cv2.imwrite(str(HERE / "workpiece-stiff.png"), scene.image)

    camera = PinholeCamera.from_records(cameras["bearcat-pothole"], poses["bearcat-4ft-12ft"])
    lanes = [((-5 * FT, -5 * FT), (-5 * FT, 80 * FT)), ((5 * FT, -5 * FT), (5 * FT, 80 * FT))]
    image, _ = render_ground_frame(ground_homography(camera), texture="grass", potholes=[(1 * FT, 8 * FT, FT)],
                                   lane_lines=lanes, spots=[(-2 * FT, 6 * FT, 40)], seed=7)
    cv2.imwrite(str(HERE / "pothole.png"), image)


if __name__ == "__main__":
    main()
