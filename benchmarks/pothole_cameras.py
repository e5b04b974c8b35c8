"""Potholes at any size (issue 9): frames from several cameras, near and far, crossed by shadows and lane lines.

The frames of ``python benchmarks/bench_potholes.py --any-size``. Every
camera is in seed 001's pose ``bearcat-4ft-12ft`` (4 ft high, the optical
axis meeting the ground 12 ft ahead); they differ in size and focal length,
so that the same 2 ft pothole 6 ft ahead covers about 2,500 px in the
bundled ``bearcat-pothole`` (256 x 256, f = 256 px) and about 46,000 px in a
1280 x 960 camera with f = 1100 px. The camera records other than the
bundled one are made here (:data:`CAMERAS`).

Each frame draws at random (seeded), on grass, asphalt, sand or gravel:

* the vehicle's place in a 10 ft track (yaw within +-10 degrees, offset
  within +-1.5 ft) and the track's two white lane lines, 3 in wide;
* 0 (a quarter of the frames), 1 (half) or 2 (a quarter) 2 ft potholes,
  their centres 4 to 14 ft ahead and anywhere across the view from 10 %
  beyond its left edge to 10 % beyond its right (so some are partly outside
  the image, at the sides or below its bottom row); a quarter of them are
  put on a lane line, which crosses them (where one is in view);
* in half of the frames a shadow: three times in four a band (a pole's or a
  trunk's shadow, 0.3 to 2.5 ft wide, 40 ft long, in any direction), put
  across a pothole when there is one (its pole's end at least 3 ft before the
  pothole, its far end 0 to 37 ft beyond, so that some bands end inside it); otherwise the straight edge of a
  large shadow (the vehicle's) covering at most 40 % of the ground in view.
  The shadow lets through 35 % to 75 % of the light, with a penumbra of 10
  to 60 mm;
* 0 to 6 small white spots (1 to 8 in across) 4 to 30 ft ahead;
* light: gain 0.7 to 1.2, a ramp of 0 to 30 % across the frame in any
  direction, an offset of -10 to 10 grey levels; defocus sigma 0.3 to 1.0
  px; sensor noise sigma 2 to 6.

The scoring is :func:`bench_potholes._score`'s: a detection hits a pothole
fully in view within 1 ft of its centre; detections near a pothole partly in
view are counted apart; any other is false.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench_potholes import LANE_WIDTH, TRACK_HALF_WIDTH, Track
from hephaestos.domain_db import PinholeCamera, bundled_fixture
from hephaestos.domain_db.conics import ground_homography
from hephaestos.domain_db.models import Camera
from hephaestos.domain_db.potholes import MM_PER_FT as FT
from hephaestos.simulation.ground import Light, Shadow, render_ground_frame

__all__ = ["CAMERAS", "TEXTURES", "CameraSetup", "camera_setups", "draw_frame"]

TEXTURES = ("grass", "asphalt", "sand", "gravel")
# name: (width, height, focal length px, sub-samples per pixel side); None: the bundled record.
CAMERAS = {
    "bearcat-pothole": None,
    "pothole-640x480": (640, 480, 600.0, 3),  # the camera of issue 9's report
    "pothole-800x600": (800, 600, 700.0, 3),
    "pothole-1280x960": (1280, 960, 1100.0, 2),
}
_BUNDLED_SUPERSAMPLE = 4
RANGES = dict(ahead_ft=(4.0, 14.0), across=(-0.1, 1.1), on_lane=0.25, shadow=0.5, band=0.75,
              band_width_ft=(0.3, 2.5), shadow_light=(0.35, 0.75), penumbra_mm=(10.0, 60.0), edge_cover=0.4,
              spots=6, spot_radius=(12.7, 101.6), gain=(0.7, 1.2), ramp=(0.0, 0.3), offset=(-10.0, 10.0),
              noise=(2.0, 6.0), blur=(0.3, 1.0))


@dataclass(frozen=True)
class CameraSetup:
    """A camera of the benchmark: its record, the pinhole model in the pose, the ground homography."""

    name: str
    record: Camera
    camera: PinholeCamera
    homography: np.ndarray
    supersample: int


def camera_setups(names=None) -> tuple[list[CameraSetup], object, object]:
    """The cameras (all of :data:`CAMERAS`, or those named), the pose and the pothole model records."""
    f = bundled_fixture()
    pose = next(p for p in f.poses if p.name == "bearcat-4ft-12ft")
    model = next(m for m in f.pothole_models if m.name == "pothole-2ft")
    out = []
    for name in names or CAMERAS:
        spec = CAMERAS[name]
        if spec is None:
            record, ss = next(c for c in f.cameras if c.name == name), _BUNDLED_SUPERSAMPLE
        else:
            w, h, fl, ss = spec
            record = Camera(name=name, width=w, height=h, description=f"{w} x {h}, f = {fl:g} px (issue 9 benchmark)",
                            intrinsics=dict(fx=fl, fy=fl, cx=(w - 1) / 2, cy=(h - 1) / 2))
        cam = PinholeCamera.from_records(record, pose)
        out.append(CameraSetup(name, record, cam, ground_homography(cam, model.plane_z_mm), ss))
    return out, pose, model


def _ground_of_pixels(cam: PinholeCamera, uv: np.ndarray) -> np.ndarray:
    """Ground (x, y) mm of pixels ``(N, 2)``; NaN above the horizon."""
    return cam.back_project_to_plane(np.asarray(uv, float).reshape(-1, 2))[:, :2]


def _view_sample(cam: PinholeCamera, n: int = 24) -> np.ndarray:
    """Ground points of an ``n`` x ``n`` grid of pixels, those below the horizon."""
    u, v = np.meshgrid(np.linspace(0, cam.width - 1, n), np.linspace(0, cam.height - 1, n))
    g = _ground_of_pixels(cam, np.column_stack([u.ravel(), v.ravel()]))
    return g[np.isfinite(g).all(axis=1) & (np.hypot(*g.T) < 60 * FT)]


def _pothole_at(rng, cam: PinholeCamera, ahead_ft: float) -> tuple[float, float]:
    """A pothole centre ``ahead_ft`` ahead, across the view from 10 % beyond one edge to 10 % beyond the other."""
    row = cam.project(np.array([[0.0, ahead_ft * FT, 0.0]]))[0, 1]
    u = rng.uniform(*RANGES["across"]) * cam.width
    x, y = _ground_of_pixels(cam, [[u, row]])[0]
    # The pixel's ray meets the ground at another distance off the axis: keep the drawn distance ahead.
    return float(x * ahead_ft * FT / y), float(ahead_ft * FT)


def _shadow(rng, cam: PinholeCamera, potholes, view: np.ndarray) -> Shadow | None:
    light = rng.uniform(*RANGES["shadow_light"])
    penumbra = rng.uniform(*RANGES["penumbra_mm"])
    if rng.random() < RANGES["band"]:
        if potholes:
            px, py, r = potholes[int(rng.integers(len(potholes)))]
            a, d = rng.uniform(0, 2 * np.pi), 0.8 * r * np.sqrt(rng.random())
            through = (px + d * np.cos(a), py + d * np.sin(a))
        else:
            through = tuple(view[int(rng.integers(len(view)))])
        theta = rng.uniform(0, np.pi)
        direction = np.array([np.cos(theta), np.sin(theta)])
        # The pole may stand in view, but not within 3 ft of the point the
        # band crosses; the far end falls 0-37 ft beyond it, so a band may end
        # inside the pothole (a shadow's tip), the harder case.
        start = np.asarray(through) - rng.uniform(3 * FT, 40 * FT) * direction
        end = start + 40 * FT * direction
        return Shadow.band(tuple(start), tuple(end), rng.uniform(*RANGES["band_width_ft"]) * FT, light=light,
                           penumbra_mm=penumbra)
    for _ in range(50):  # rejection sampling of an edge that shades at most 40 % of the view
        centre = view[int(rng.integers(len(view)))]
        theta = rng.uniform(0, 2 * np.pi)
        n = np.array([np.cos(theta), np.sin(theta)])
        t = np.array([-n[1], n[0]])
        far = 200 * FT
        poly = [centre + far * t, centre + far * t + far * n, centre - far * t + far * n, centre - far * t]
        shadow = Shadow(polygon=tuple(tuple(map(float, p)) for p in poly), light=light, penumbra_mm=penumbra)
        if np.mean(shadow.distance(view[:, 0], view[:, 1]) < 0) <= RANGES["edge_cover"]:
            return shadow
    return None


def draw_frame(rng: np.random.Generator, setup: CameraSetup, texture: str, seed: int):
    """One frame of the benchmark through ``setup``: (image, truth)."""
    cam = setup.camera
    track = Track.draw(rng)
    lanes = track.lane_lines()
    n = rng.choice([0, 1, 1, 2])
    potholes: list[tuple[float, float, float]] = []
    for _ in range(200):  # rejection sampling of a few positions
        if len(potholes) == n:
            break
        ahead = rng.uniform(*RANGES["ahead_ft"])
        on_lane = rng.random() < RANGES["on_lane"]
        if on_lane:  # centre within 0.8 ft of a lane line: the line crosses it
            u = rng.choice([-1, 1]) * TRACK_HALF_WIDTH + rng.uniform(-0.8, 0.8) * FT
            x, y = track.to_world(u, ahead * FT / np.cos(track.yaw))
            col = cam.project(np.array([[x, y, 0.0]]))[0, 0]
            on_lane = 0 <= col < cam.width  # a lane line out of view at that distance: anywhere else instead
        if not on_lane:
            x, y = _pothole_at(rng, cam, ahead)
        if any(np.hypot(x - p[0], y - p[1]) < 2.5 * FT for p in potholes):
            continue
        potholes.append((x, y, FT))
    view = _view_sample(cam)
    shadows = []
    if rng.random() < RANGES["shadow"]:
        shadow = _shadow(rng, cam, potholes, view)
        shadows = [shadow] if shadow is not None else []
    spots: list[tuple[float, float, float]] = []
    for _ in range(int(rng.integers(0, RANGES["spots"] + 1))):
        x, y, r = rng.uniform(-6, 6) * FT, rng.uniform(4, 30) * FT, rng.uniform(*RANGES["spot_radius"])
        if all(np.hypot(x - p[0], y - p[1]) > FT + r + 50 for p in potholes):
            spots.append((x, y, r))
    light = Light(gain=rng.uniform(*RANGES["gain"]), ramp=rng.uniform(*RANGES["ramp"]),
                  ramp_angle=rng.uniform(0, 360), offset=rng.uniform(*RANGES["offset"]))
    return render_ground_frame(setup.homography, size=(cam.width, cam.height), texture=texture, potholes=potholes,
                               lane_lines=lanes, spots=spots, shadows=shadows, light=light,
                               noise=rng.uniform(*RANGES["noise"]), blur=rng.uniform(*RANGES["blur"]),
                               lane_width_mm=LANE_WIDTH, supersample=setup.supersample, seed=seed)
