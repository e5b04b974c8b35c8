"""The bundled sample images, as recipes: ``samples/`` holds them, the service's page renders them.

``samples/make_samples.py`` writes ``workpiece-stiff.png`` and ``pothole.png``
from here (``scene.png`` is written by ``hephaestos synth`` with the same
options as :func:`render_sample` ``("scene")``); a plain install has no
``samples/`` folder, so the page renders its samples from the same recipes.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SAMPLE_NAMES", "render_sample"]

SAMPLE_NAMES = ("scene", "workpiece-stiff", "pothole")


def render_sample(name: str) -> np.ndarray:
    """The grey image of sample ``name`` (one of :data:`SAMPLE_NAMES`), deterministic.

    - ``scene``: ``hephaestos synth --seed 4 --rotation 20 --l-struts 3 --brackets 4 --walls 2``.
    - ``workpiece-stiff``: WP-STIFF seen by ``thesis-mx`` from ``top-down-1m`` (vision noise, seed 3).
    - ``pothole``: a 2 ft pothole 8 ft ahead and 1 ft right between two lane lines, a small white
      spot, on grass, through seed 001's camera (4 ft high, looking 12 ft ahead).
    """
    if name == "scene":
        from hephaestos.simulation.scenes import SceneSpec, make_scene

        return make_scene(SceneSpec(width=512, height=512, seed=4, rotation=20,
                                    parts={"l_struts": 3, "brackets": 4, "walls": 2})).image
    from hephaestos.domain_db.fixtures import bundled_fixture

    fixture = bundled_fixture()
    cameras = {c.name: c for c in fixture.cameras}
    poses = {p.name: p for p in fixture.poses}
    if name == "workpiece-stiff":
        from hephaestos.simulation.workpieces import render_workpiece

        workpiece = next(w for w in fixture.workpieces if w.code == "WP-STIFF")
        return render_workpiece(workpiece, cameras["thesis-mx"], poses["top-down-1m"], seed=3).image
    if name == "pothole":
        from hephaestos.domain_db.camera import PinholeCamera
        from hephaestos.domain_db.conics import ground_homography
        from hephaestos.domain_db.potholes import MM_PER_FT as FT
        from hephaestos.simulation.ground import render_ground_frame

        camera = PinholeCamera.from_records(cameras["bearcat-pothole"], poses["bearcat-4ft-12ft"])
        lanes = [((-5 * FT, -5 * FT), (-5 * FT, 80 * FT)), ((5 * FT, -5 * FT), (5 * FT, 80 * FT))]
        image, _ = render_ground_frame(ground_homography(camera), texture="grass", potholes=[(1 * FT, 8 * FT, FT)],
                                       lane_lines=lanes, spots=[(-2 * FT, 6 * FT, 40)], seed=7)
        return image
    raise ValueError(f"no sample {name!r} (known: {', '.join(SAMPLE_NAMES)})")
