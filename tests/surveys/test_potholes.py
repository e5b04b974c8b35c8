"""Potholes in seed 001's geometry: found at 6 and 12 ft within 5 %, lane lines and white spots rejected."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hephaestos.domain_db import PinholeCamera
from hephaestos.domain_db.conics import expected_ellipse, ground_homography
from hephaestos.domain_db.potholes import MM_PER_FT as FT
from hephaestos.domain_db.potholes import MatchCriteria, PotResult, match_potholes
from hephaestos.surveys.potholes import detect_potholes
from hephaestos.vision.blobs import find_bright_blobs
from hephaestos.simulation.ground import Light, render_ground_frame

LANES = [((-5 * FT, 0.0), (-5 * FT, 80 * FT)), ((5 * FT, 0.0), (5 * FT, 80 * FT))]


@pytest.fixture(scope="module")
def setup(bundled):
    f = bundled
    cams = {c.name: c for c in f.cameras}
    poses = {p.name: p for p in f.poses}
    cam = PinholeCamera.from_records(cams["bearcat-pothole"], poses["bearcat-4ft-12ft"])
    model = {m.name: m for m in f.pothole_models}["pothole-2ft"]
    return cam, model, ground_homography(cam)


def _frame(H, render=render_ground_frame, **kw):
    kw.setdefault("lane_lines", LANES)
    kw.setdefault("supersample", 3)
    return render(H, **kw)


@pytest.mark.parametrize("texture", ["grass", "asphalt", "sand"])
@pytest.mark.parametrize("ahead_ft, side_ft", [(6.0, 0.0), (12.0, 0.0), (12.0, 2.5)])
def test_pothole_found_at_6_and_12_ft_within_5_percent(setup, ground_frame, texture, ahead_ft, side_ft):
    cam, model, H = setup
    x, y = side_ft * FT, ahead_ft * FT
    img, truth = _frame(H, ground_frame, texture=texture, potholes=[(x, y, FT)],
                        light=Light(gain=0.9, ramp=0.3, ramp_angle=60), noise=4.0, seed=int(ahead_ft))
    assert truth.potholes[0].fully_in_view
    result, match, blobs = detect_potholes(img, cam, model)
    assert result.is_present() and result.n_potholes == 1
    true_distance = np.hypot(x, y) / FT
    assert result.get_distance() == pytest.approx(true_distance, rel=0.05)
    assert result.distance_m == pytest.approx(result.distance_ft * 0.3048)
    wx, wy = result.get_result()
    assert np.hypot(wx - x, wy - y) < 0.05 * np.hypot(x, y)
    # The circle centre's image lies off the blob's centre; the match says by how much.
    assert result.blob.centre_offset_px > 0.3
    # Within the model's size tolerance. The light of shadows (vision/_shadow_light.py) reads grass's
    # dark patches around a far pothole as a little shade and widens its blob: 11-13 % at 12 ft on
    # grass (2-4 % with the smooth background alone).
    assert abs(result.blob.major_ratio - 1) < 0.15 and abs(result.blob.minor_ratio - 1) < 0.15


def test_lane_lines_and_small_white_spots_rejected(setup):
    cam, model, H = setup
    spots = [(-1 * FT, 5.5 * FT, 40.0), (1.5 * FT, 7 * FT, 75.0), (0.0, 10 * FT, 100.0)]
    dashes = [((-2 * FT, 6 * FT), (-2 * FT, 8 * FT)), ((2 * FT, 5 * FT), (3.5 * FT, 6 * FT))]
    img, truth = _frame(H, texture="grass", spots=spots, lane_lines=LANES + dashes, seed=3)
    result, match, blobs = detect_potholes(img, cam, model)
    assert not result.is_present()
    assert result.get_distance() is None and result.get_result() is None
    # The far lane lines go as lane lines; dashes and spots reach the match and fail there.
    assert blobs.n_elongated + blobs.n_split >= 1
    assert len(match) >= 3 and not match.is_pothole.any()
    # The 8 in (100 mm radius) spot is located but far too small.
    spot_px = cam.project([[0.0, 10 * FT, 0.0]])[0]
    nearest = np.argmin(np.linalg.norm(blobs.centroid - spot_px, axis=1))
    assert np.linalg.norm(blobs.centroid[nearest] - spot_px) < 2.0
    assert match.major_ratio[nearest] < 0.5 and match.minor_ratio[nearest] < 0.5


def test_pothole_beside_a_spot_and_a_lane_line(setup):
    cam, model, H = setup
    img, _ = _frame(H, texture="asphalt", potholes=[(-1.0 * FT, 8 * FT, FT)], spots=[(2 * FT, 6 * FT, 60.0)],
                    lane_lines=LANES + [((3 * FT, 9 * FT), (3 * FT, 11 * FT))], seed=4)
    result, match, _ = detect_potholes(img, cam, model)
    assert result.n_potholes == 1
    assert result.get_distance() == pytest.approx(np.hypot(1.0, 8.0), rel=0.02)
    assert match.is_pothole.sum() == 1


def test_cut_off_pothole_is_not_reported(setup):
    cam, model, H = setup
    # Centre 4.3 ft ahead: its near rim is below the image's bottom edge (4 ft).
    img, truth = _frame(H, texture="grass", potholes=[(0.0, 4.3 * FT, FT)], seed=5)
    assert truth.potholes[0].in_view and not truth.potholes[0].fully_in_view
    result, match, blobs = detect_potholes(img, cam, model)
    assert not result.is_present()
    assert blobs.touches_border.any()
    kept = match_potholes(blobs, cam, model, criteria=MatchCriteria(reject_border=False))
    assert kept.touches_border.any()


def test_match_columns_against_the_expected_ellipse(setup):
    cam, model, H = setup
    img, _ = _frame(H, texture="sand", potholes=[(1 * FT, 9 * FT, FT)], lane_lines=[], noise=0.0, blur=0.0,
                    supersample=6, seed=6)
    blobs = find_bright_blobs(img)
    match = match_potholes(blobs, cam, model)
    assert match.is_pothole.sum() == 1
    i = int(np.flatnonzero(match.is_pothole)[0])
    exp = expected_ellipse(cam, [[1 * FT, 9 * FT]], FT)
    cols = match.columns()
    assert list(cols)[:3] == ["located", "world_x_mm", "world_y_mm"]
    assert cols["expected_major_px"][i] == pytest.approx(exp.ellipse.semi_major[0], rel=0.01)
    assert cols["expected_minor_px"][i] == pytest.approx(exp.ellipse.semi_minor[0], rel=0.01)
    assert cols["centre_offset_px"][i] == pytest.approx(exp.centre_offset[0], rel=0.02)
    assert cols["world_x_mm"][i] == pytest.approx(1 * FT, abs=15.0)
    assert cols["world_y_mm"][i] == pytest.approx(9 * FT, abs=15.0)
    assert cols["ahead_mm"][i] == pytest.approx(9 * FT, abs=15.0)
    for name in ("major_ratio", "minor_ratio", "area_ratio", "aspect_ratio", "fill_ratio"):
        assert cols[name][i] == pytest.approx(1.0, abs=0.03), name
    assert cols["angle_error"][i] < 3.0 and cols["expected_aspect"][i] < 0.5
    facts = match.facts()
    assert facts[i]["blob"] == i and facts[i]["is_pothole"] is True
    json.dumps(facts)  # plain values


def test_blob_above_the_horizon_is_not_located(setup):
    cam, model, _ = setup

    class _Blobs:  # measured values of a bright blob in the sky band (row 20)
        centroid = np.array([[127.5, 20.0], [127.5, 128.0]])
        semi_major = np.array([20.0, 20.3])
        semi_minor = np.array([6.0, 6.4])
        angle = np.array([0.0, 0.0])
        area = np.array([377, 408])
        fill_ratio = np.array([1.0, 1.0])
        touches_border = np.array([False, False])

    match = match_potholes(_Blobs(), cam, model)
    assert match.located.tolist() == [False, True]
    assert np.isnan(match.world_x_mm[0]) and not match.is_pothole[0]
    assert match.is_pothole[1]
    assert match.facts()[0]["world_x_mm"] is None


def test_blob_where_the_model_is_a_sliver_is_not_verified(bundled):
    """Far toward the horizon the model's image is a few px wide: a blob matching it there is no pothole.

    Seed 5001's false pothole (800x600, frame 30): a scrap of lane line of semi-axes 13.5 x 1.8 px
    matched the model's ellipse far beyond 12 ft.
    """
    cam, model = _camera_in_seed001_pose(bundled, 800, 600, 700.0)
    ahead = np.array([[0.0, 60 * FT], [0.0, 10 * FT]])  # the model's semi-minor axis about 1.7 and 22 px
    e = expected_ellipse(cam, ahead, 0.5 * model.diameter_mm).ellipse

    class _Blobs:  # blobs exactly the model's image at each place
        centroid = e.centre
        semi_major, semi_minor, angle = e.semi_major, e.semi_minor, e.angle
        area = np.round(np.pi * e.semi_major * e.semi_minor)
        fill_ratio = np.ones(2)
        touches_border = np.zeros(2, bool)

    assert e.semi_minor[0] < 2.0 < 20.0 < e.semi_minor[1]
    match = match_potholes(_Blobs(), cam, model)
    assert match.located.all()
    assert match.minor_ratio == pytest.approx(1.0, abs=0.05) and match.major_ratio == pytest.approx(1.0, abs=0.05)
    assert match.is_pothole.tolist() == [False, True]
    assert match_potholes(_Blobs(), cam, model, criteria=MatchCriteria(min_expected_minor_px=0.0)).is_pothole.all()


def test_pot_result_json_uses_the_seed_field_name():
    r = PotResult(present=True, distance_ft=6.0, distance_m=1.8288, world_x_mm=0.0, world_y_mm=1828.8, n_potholes=1)
    data = json.loads(r.model_dump_json())
    assert data["is_present"] is True and "present" not in data
    back = PotResult.model_validate(data)
    assert back.is_present() and back.get_result() == (0.0, 1828.8) and back.get_distance() == 6.0


def test_pothole_grazing_the_edge_but_whole_is_reported(setup):
    cam, model, H = setup
    # At (-720 mm, 6 ft) the rim's leftmost image point is u = -0.13: inside
    # the image (which begins at -0.5), so the blob touches column 0 uncut.
    img, truth = _frame(H, texture="grass", potholes=[(-720.0, 6 * FT, FT)], lane_lines=[], seed=8)
    assert truth.potholes[0].fully_in_view
    result, match, blobs = detect_potholes(img, cam, model)
    assert result.is_present()
    i = result.blob.index
    assert blobs.touches_border[i] and match.expected_inside[i]
    assert result.get_distance() == pytest.approx(np.hypot(720.0, 6 * FT) / FT, rel=0.01)


def test_expected_ellipse_poking_out_by_a_pixels_grain_is_not_cut(bundled):
    """An expected ellipse 1-2 px past the edge: cut there, its centroid would move under half a pixel.

    Seed 5006, 1280x960, frame 17: a lane pothole grazing the left edge, its blob 1.02 and 1.03 of
    the model, located 12 mm off, so that the expected ellipse poked out by about 2 px: it was
    rejected as cut off. A pothole cut by a fifth of its width still is.
    """
    cam, model = _camera_in_seed001_pose(bundled, 640, 480, 600.0)

    class _Blobs:  # blobs of the model's size where they lie, touching column 0
        def __init__(self, centroid, match=None):
            n = len(centroid)
            self.centroid = centroid
            self.semi_major = np.full(n, 40.0) if match is None else match.expected_major_px
            self.semi_minor = np.full(n, 15.0) if match is None else match.expected_minor_px
            self.angle = np.zeros(n) if match is None else match.expected_angle
            self.area = np.round(np.pi * self.semi_major * self.semi_minor)
            self.fill_ratio = np.ones(n)
            self.touches_border = np.ones(n, bool)

    pokes = np.array([0.3, 1.5, 2.0, 8.0])
    blobs = _Blobs(np.column_stack([40.0 - 0.5 - pokes, np.full(4, 300.0)]))
    for _ in range(4):  # the model's ellipse where each blob lies, its leftmost point ``pokes`` px out
        match = match_potholes(blobs, cam, model)
        t = np.radians(match.expected_angle)
        half_w = np.hypot(match.expected_major_px * np.cos(t), match.expected_minor_px * np.sin(t))
        blobs = _Blobs(np.column_stack([half_w - 0.5 - pokes, np.full(4, 300.0)]), match)
    match = match_potholes(blobs, cam, model)
    assert match.located.all() and (20.0 < half_w).all() and (half_w < 80.0).all()
    assert match.expected_inside.tolist() == [True, True, True, False]
    assert match.is_pothole.tolist() == [True, True, True, False]


@pytest.mark.parametrize("texture", ["grass", "sand"])
def test_pothole_across_a_lane_line_is_split_from_it_and_found(setup, texture):
    cam, model, H = setup
    # Centre 0.8 ft inside the right lane line: the line crosses the pothole.
    img, truth = _frame(H, texture=texture, potholes=[(4.2 * FT, 10 * FT, FT)], seed=3)
    assert truth.potholes[0].fully_in_view
    result, _, blobs = detect_potholes(img, cam, model)
    assert result.is_present()
    assert blobs.split[result.blob.index]
    assert result.get_distance() == pytest.approx(np.hypot(4.2, 10.0), rel=0.02)
    # Without the split, pothole and line make one blob that does not match ...
    joined = find_bright_blobs(img, split=0)
    assert not match_potholes(joined, cam, model).is_pothole.any()
    # ... which the model's ellipse on its outline then cuts from the line.
    result, _, blobs = detect_potholes(img, cam, model, split=0)
    assert result.is_present() and not blobs.split[result.blob.index]
    assert result.get_distance() == pytest.approx(np.hypot(4.2, 10.0), rel=0.02)


def test_ground_mask_is_the_view_below_the_horizon(setup):
    # Seed 001's pose looks down: the rows above the ground's horizon see the sky, those below the ground.
    cam, model, _ = setup
    from hephaestos.domain_db.potholes import ground_mask

    mask = ground_mask(cam, model.plane_z_mm)
    assert mask.shape == (cam.height, cam.width)
    rows = np.flatnonzero(mask.all(axis=1))
    far = cam.project(np.array([[0.0, 1e7, 0.0]]))[0, 1]  # a point 10 km ahead: on the horizon
    assert mask[-1].all() and not mask[0].any()
    assert rows[0] == pytest.approx(far, abs=1.0)
    ground = cam.back_project_to_plane(np.array([[cam.width / 2, rows[0] + 1.0], [cam.width / 2, rows[0] - 2.0]]))
    assert np.isfinite(ground[0]).all() and not np.isfinite(ground[1]).all()


def _assert_found_near(match, potholes) -> None:
    """Each truth pothole ``(x, y, diameter)`` has a pothole found within 2 % of its distance."""
    found = np.column_stack([match.world_x_mm[match.is_pothole], match.world_y_mm[match.is_pothole]])
    for x, y, _ in potholes:
        assert len(found) and np.hypot(*(found - [x, y]).T).min() < 0.02 * np.hypot(x, y), (x, y)


def _camera_in_seed001_pose(bundled, width: int, height: int, f: float):
    """A pinhole camera of that size and focal length (px) in seed 001's pose, and the 2 ft pothole model."""
    from hephaestos.domain_db.models import Camera

    pose = next(p for p in bundled.poses if p.name == "bearcat-4ft-12ft")
    model = next(m for m in bundled.pothole_models if m.name == "pothole-2ft")
    record = Camera(name=f"t-{width}x{height}", width=width, height=height,
                    intrinsics=dict(fx=f, fy=f, cx=(width - 1) / 2, cy=(height - 1) / 2))
    return PinholeCamera.from_records(record, pose), model


def _traced_frame(bundled, width: int, height: int, f: float, **frame):
    """The camera and model of `_camera_in_seed001_pose`, and a frame rendered through it (``render_ground_frame``'s
    keywords, a traced benchmark frame's values): (camera, model, image, truth)."""
    cam, model = _camera_in_seed001_pose(bundled, width, height, f)
    img, truth = render_ground_frame(ground_homography(cam, model.plane_z_mm), size=(width, height),
                                     lane_width_mm=76.2, supersample=3, **frame)
    return cam, model, img, truth


def test_pothole_half_in_a_band_that_runs_along_it_is_found(bundled):
    # A 1280 x 960 camera (f = 1100 px) in seed 001's pose; a pole's shadow (0.41 of the light) runs along
    # the pothole, its edge inside it, and ends a little beyond it, with a lane line crossing the band
    # beside it. Beside the white the band's light read from the ground is uneven (the shaded white and
    # the shaded line count in the ground's mean, a read in the penumbra is part lit), so the two sides
    # of the shaded white did not agree on the shadow's light, which reached it only in patches: the
    # white came out trimmed to an upper strip and was rejected.
    from hephaestos.simulation.ground import Shadow

    cam, model = _camera_in_seed001_pose(bundled, 1280, 960, 1100.0)
    band = Shadow(polygon=((11170.0, -2600.0), (430.0, 3180.0), (240.0, 2810.0), (10980.0, -2960.0)), light=0.41,
                  penumbra_mm=24.0)
    lanes = [((-1700.0, -1400.0), (170.0, 24440.0)), ((1340.0, -1625.0), (3210.0, 24215.0))]
    img, truth = render_ground_frame(ground_homography(cam, model.plane_z_mm), size=(1280, 960), texture="asphalt",
                                     potholes=[(1250.0, 2675.0, FT)], lane_lines=lanes, shadows=[band],
                                     light=Light(gain=0.87, ramp=0.28, ramp_angle=9.8, offset=3.0), noise=5.9,
                                     supersample=2, seed=31037)
    assert truth.potholes[0].fully_in_view
    result, _, _ = detect_potholes(img, cam, model)
    assert result.is_present()
    assert result.get_distance() == pytest.approx(np.hypot(1250.0, 2675.0) / FT, rel=0.02)


def test_pothole_beside_a_shadow_over_the_near_ground_is_found(bundled):
    # An 800 x 600 camera (f = 700 px) in seed 001's pose; the vehicle's shadow (0.49 of the light) covers
    # the near left third of the ground. Its blocks are outliers of the light's fit, and the quadratic,
    # held by none there, dove toward 0 under the shadow: the shaded ground read as many times brighter
    # than the lit one, the threshold rose with it, and the pothole in the light was lost.
    from hephaestos.simulation.ground import Shadow

    cam, model = _camera_in_seed001_pose(bundled, 800, 600, 700.0)
    edge = Shadow(polygon=((37370.0, -40870.0), (-8730.0, -80760.0), (-88510.0, 11440.0), (-42410.0, 51330.0)),
                  light=0.49, penumbra_mm=53.0)
    lanes = [((-1090.0, -1720.0), (-5290.0, 23840.0)), ((1910.0, -1230.0), (-2280.0, 24340.0))]
    img, truth = render_ground_frame(ground_homography(cam, model.plane_z_mm), size=(800, 600), texture="grass",
                                     potholes=[(525.0, 2258.0, FT)], lane_lines=lanes, shadows=[edge],
                                     light=Light(gain=0.96, ramp=0.02, ramp_angle=264.0, offset=2.8), noise=4.5,
                                     supersample=3, seed=5003020)
    assert truth.potholes[0].fully_in_view
    result, _, blobs = detect_potholes(img, cam, model)
    assert result.is_present()
    assert result.get_distance() == pytest.approx(np.hypot(525.0, 2258.0) / FT, rel=0.02)
    assert blobs.threshold.threshold < 3.0  # about midway to the white, not among the shaded ground's "whites"


def test_pothole_where_a_shadow_ends_inside_it_is_found_whole(setup):
    # The bundled camera; a pole's shadow (0.59 of the light) ends inside a pothole 10 ft ahead. The
    # shaded part of the white is next to lit ground along the band and no shadow's continuation reaches
    # it, so it read as ground and the white as its lit crescent, too small for the model. The crescent's
    # outline is an arc of the model's ellipse there, and round that whole ellipse, light and shade, the
    # image inside is brighter than outside by the white's contrast: the pothole is found whole.
    from hephaestos.simulation.ground import Shadow

    cam, model, H = setup
    band = Shadow(polygon=((-8243.0, -5289.0), (705.0, 2991.0), (310.0, 3418.0), (-8638.0, -4863.0)), light=0.59,
                  penumbra_mm=20.5)
    lanes = [((-1480.0, -1424.0), (340.0, 24420.0)), ((1560.0, -1638.0), (3380.0, 24206.0))]
    img, truth = _frame(H, size=(256, 256), texture="sand", potholes=[(556.0, 2994.0, FT)], lane_lines=lanes,
                        shadows=[band], light=Light(gain=0.93, ramp=0.02, ramp_angle=200.0, offset=-1.8), noise=5.5,
                        blur=0.48, supersample=4, seed=31022)
    assert truth.potholes[0].fully_in_view
    result, match, blobs = detect_potholes(img, cam, model)
    assert result.is_present()
    assert result.get_distance() == pytest.approx(np.hypot(556.0, 2994.0) / FT, rel=0.02)
    assert match.area_ratio[match.is_pothole][0] == pytest.approx(1.0, abs=0.1)
    from hephaestos.domain_db.potholes import ground_mask

    lit_only = match_potholes(find_bright_blobs(img, ground=ground_mask(cam)), cam, model)  # the crescent alone

    assert not lit_only.is_pothole.any()


def test_white_spots_beside_a_shadow_are_not_made_potholes(setup):
    # A band over the ground beside small white spots and a lane line: the outline test fits the model's
    # ellipse to no piece of them (too small an arc, or no white's contrast round the ellipse).
    from hephaestos.simulation.ground import Shadow

    cam, model, H = setup
    band = Shadow(polygon=((-3000.0, 2000.0), (3000.0, 3200.0), (3000.0, 3600.0), (-3000.0, 2400.0)), light=0.5,
                  penumbra_mm=20.0)
    img, _ = _frame(H, size=(256, 256), texture="grass", spots=[(-400.0, 2700.0, 90.0), (600.0, 2950.0, 100.0)],
                    shadows=[band], light=Light(gain=1.0), noise=4.0, seed=77)
    result, _, blobs = detect_potholes(img, cam, model)
    assert blobs.threshold.shadow is not None
    assert not result.is_present()


def test_grass_patch_given_a_shadows_light_beside_a_band_is_no_pothole(setup):
    # Seed 5017, bundled camera, frame 24: a pole's narrow band (0.59 of the light) far ahead on grass. The
    # light of the shadows carried the band's light, between dark grass patches that agree, into a light
    # patch 30 px from it (1.2 times the lit ground, given 0.75): it read as bright as a white and matched
    # the model at 11 ft. Across its moment ellipse's outline the image shows no white's contrast.
    from hephaestos.simulation.ground import Shadow

    cam, model, H = setup
    band = Shadow(polygon=((-4605.6, -41.9), (3192.7, 9329.9), (2863.9, 9603.5), (-4934.4, 231.7)), light=0.594,
                  penumbra_mm=38.4)
    lanes = [((-1506.8, -1770.3), (-5396.8, 23844.0)), ((1506.7, -1312.7), (-2383.4, 24301.6))]
    img, truth = _frame(H, size=(256, 256), texture="grass", potholes=[(-1921.3, 3778.0, FT)], lane_lines=lanes,
                        spots=[(-1224.5, 6818.3, 83.7)], shadows=[band],
                        light=Light(gain=1.1545, ramp=0.2066, ramp_angle=192.46, offset=2.085), noise=4.62,
                        blur=0.753, supersample=4, seed=5017024)
    assert not truth.potholes[0].fully_in_view
    result, match, blobs = detect_potholes(img, cam, model)
    assert not result.is_present()
    # The whites the frame does hold, the lane lines, stay bright: the threshold is the frame's.
    assert blobs.threshold.shadow is not None


def test_far_pothole_on_a_lane_line_is_cut_from_the_lines_stub(setup):
    # Seed 5019, bundled camera, frame 0: a pothole 11 ft ahead on a lane line, grass. Where the line
    # leaves the pothole the two make a stub thicker than the split disc (about the pothole's semi-minor
    # axis), and the blob was 1.25 of the model's width. The model's ellipse fitted to the blob's outline
    # holds the white's contrast round it; cut to it, the blob is the pothole.
    cam, model, H = setup
    lanes = [((-1412.8, -1363.7), (1708.6, 24355.6)), ((1613.0, -1730.9), (4734.4, 23988.3))]
    pothole = (-876.0, 3231.6, FT)
    img, truth = _frame(H, size=(256, 256), texture="grass", potholes=[pothole, (828.7, 2494.3, FT)],
                        lane_lines=lanes, spots=[(1270.2, 5941.9, 26.0), (-1680.6, 1646.1, 30.4), (760.6, 8482.7, 58.5),
                                                 (387.9, 2829.4, 36.2)],
                        light=Light(gain=0.7614, ramp=0.0332, ramp_angle=304.32, offset=7.572), noise=2.01,
                        blur=0.5725, supersample=4, seed=5019000)
    assert truth.potholes[0].fully_in_view
    _, match, blobs = detect_potholes(img, cam, model)
    found = np.column_stack([match.world_x_mm, match.world_y_mm])[match.is_pothole]
    d = np.hypot(*(found - pothole[:2]).T)
    assert len(d) and d.min() < 0.05 * np.hypot(*pothole[:2])
    i = np.flatnonzero(match.is_pothole)[np.argmin(d)]
    assert match.minor_ratio[i] == pytest.approx(1.0, abs=0.15) and match.major_ratio[i] == pytest.approx(1.0, abs=0.15)


def test_pothole_half_under_the_vehicles_shadow_is_measured_in_its_true_light(setup):
    # Seed 5002, bundled camera, frame 6: the vehicle's shadow (0.41 of the light) covers the upper right
    # of the view and half a pothole 6.7 ft ahead, on sand. The smooth light, fitted to every block, bent
    # toward the shade: over it the shadow read 0.76 of the light, its part of the white was found only in
    # part (0.63 of the model's area) and the centroid put the pothole 3.7 % too far. Fitted again to the
    # lit ground alone, the shadow reads its own light and the white is whole.
    from hephaestos.simulation.ground import Shadow

    cam, model, H = setup
    edge = Shadow(polygon=((-28225.6, 56990.0), (25769.7, 85285.5), (82360.6, -22705.1), (28365.3, -51000.5)),
                  light=0.409, penumbra_mm=39.4)
    lanes = [((-918.9, -1643.5), (-3966.2, 24084.7)), ((2108.0, -1285.0), (-939.3, 24443.2))]
    pothole = (563.6, 1962.7, FT)
    img, truth = _frame(H, size=(256, 256), texture="sand", potholes=[(-864.8, 1836.5, FT), pothole],
                        lane_lines=lanes, spots=[(641.1, 7813.5, 43.5)], shadows=[edge],
                        light=Light(gain=1.1439, ramp=0.1789, ramp_angle=162.18, offset=0.34), noise=5.75,
                        blur=0.385, supersample=4, seed=5002006)
    assert truth.potholes[1].fully_in_view
    _, match, blobs = detect_potholes(img, cam, model)
    in_shade = blobs.threshold.shadow[(blobs.threshold.shadow < 0.9) & (blobs.labels == 0)]
    assert np.median(in_shade) == pytest.approx(0.41, abs=0.08)
    found = np.column_stack([match.world_x_mm, match.world_y_mm])[match.is_pothole]
    d = np.hypot(*(found - pothole[:2]).T)
    assert len(d) and d.min() < 0.03 * np.hypot(*pothole[:2])
    i = np.flatnonzero(match.is_pothole)[np.argmin(d)]
    assert match.area_ratio[i] == pytest.approx(1.0, abs=0.12)
    r_true = np.hypot(pothole[0] - cam.C[0], pothole[1] - cam.C[1])
    r_found = np.hypot(match.world_x_mm[i] - cam.C[0], match.world_y_mm[i] - cam.C[1])
    assert r_found == pytest.approx(r_true, rel=0.01)


def test_pothole_under_a_band_the_shadow_light_misses_is_completed_by_its_own_white(bundled):
    # Seed 5005, 800 x 600 camera (f = 700 px), frame 25: a pole's band (0.62 of the light) along a pothole
    # 6.9 ft ahead near the image's right edge, on asphalt. Beyond the white the band has too little ground
    # before the edge for its light to be carried in, so only the middle of the shaded white is found (0.53
    # of the model's area). The model's ellipse fits the piece's outline and the contrast shows round it,
    # but the light of the shadows says the rest is lit (0.98): it was not completed. The rest is itself
    # brighter than the lit ground by the white's contrast bar: a white, dimmed.
    from hephaestos.simulation.ground import Shadow

    cam, model = _camera_in_seed001_pose(bundled, 800, 600, 700.0)
    band = Shadow(polygon=((3866.1, 746.5), (-7197.8, 5868.4), (-7372.1, 5492.0), (3691.8, 370.1)), light=0.618,
                  penumbra_mm=55.8)
    lanes = [((-1276.6, -1555.3), (-1902.5, 24345.1)), ((1770.5, -1481.7), (1144.6, 24418.8))]
    pothole = (888.1, 1911.4, FT)
    img, truth = render_ground_frame(ground_homography(cam, model.plane_z_mm), size=(800, 600), texture="asphalt",
                                     potholes=[pothole], lane_lines=lanes, shadows=[band],
                                     spots=[(-406.7, 4693.6, 99.2), (-1057.4, 5258.6, 96.7)],
                                     light=Light(gain=1.0838, ramp=0.1375, ramp_angle=75.8, offset=-5.57), noise=2.70,
                                     blur=0.593, supersample=3, seed=5005025)
    assert truth.potholes[0].fully_in_view
    result, match, _ = detect_potholes(img, cam, model)
    assert result.is_present()
    assert result.get_distance() == pytest.approx(np.hypot(*pothole[:2]) / FT, rel=0.02)
    assert match.area_ratio[match.is_pothole][0] == pytest.approx(1.0, abs=0.1)


def test_lit_crescent_of_a_quarter_of_the_model_is_completed(bundled):
    # Seed 5005, 800 x 600 camera (f = 700 px), frame 16, grass: a pole's band (0.57 of the light) ends
    # across a pothole 10.8 ft ahead, and the lit crescent is 0.24 of the model's area, under the outline
    # step's old floor of a quarter: no ellipse was tried. The floor is now the fit's own error: the
    # crescent's arc fixes the centre well within the reads across the outline.
    from hephaestos.simulation.ground import Shadow

    cam, model = _camera_in_seed001_pose(bundled, 800, 600, 700.0)
    band = Shadow(polygon=((-4191.78, -8296.73), (-715.50, 3389.17), (-1248.95, 3547.86), (-4725.23, -8138.04)),
                  light=0.5676, penumbra_mm=41.31)
    lanes = [((-1119.23, -1532.03), (-1304.20, 24375.31)), ((1928.69, -1510.27), (1743.72, 24397.07))]
    pothole = (-937.05, 3142.40, FT)
    img, truth = render_ground_frame(ground_homography(cam, model.plane_z_mm), size=(800, 600), texture="grass",
                                     potholes=[pothole], lane_lines=lanes, shadows=[band],
                                     light=Light(gain=0.74645, ramp=0.07511, ramp_angle=127.644, offset=-5.408),
                                     noise=4.688, blur=0.4314, lane_width_mm=76.2, supersample=3, seed=5005016)
    assert truth.potholes[0].fully_in_view
    result, match, _ = detect_potholes(img, cam, model)
    assert result.is_present() and result.n_potholes == 1
    assert result.get_distance() == pytest.approx(np.hypot(*pothole[:2]) / FT, rel=0.02)


def test_vehicle_shadow_over_the_far_ground_with_the_sky_is_no_majority(setup):
    # Seed 5025, bundled camera, frame 18, sand: the vehicle's shadow (0.47 of the light) covers the far
    # ground, two potholes 11.5 and 12.3 ft ahead in it. With the sky's blocks, as dark and flat as the
    # shadow, the shade was the majority the smooth light was fitted to: the lit near ground read as one
    # white blob (ground level 0.82), no shadow was found and neither pothole. The sky is now left out of
    # the fit, as it is of the light of the shadows.
    from hephaestos.simulation.ground import Shadow

    cam, model, H = setup
    shadow = Shadow(polygon=((-56854.67, -17107.80), (-77372.17, 40295.63), (37434.70, 81330.62), (57952.19, 23927.19)),
                    light=0.4744, penumbra_mm=55.30)
    lanes = [((-1504.51, -1644.36), (-3493.59, 24187.17)), ((1534.49, -1410.35), (-454.59, 24421.18))]
    potholes = [(-967.64, 3616.56, FT), (44.72, 3500.94, FT)]
    img, truth = render_ground_frame(H, size=(256, 256), texture="sand", potholes=potholes, lane_lines=lanes,
                                     shadows=[shadow], light=Light(gain=1.02312, ramp=0.23313, ramp_angle=42.3315,
                                                                   offset=3.5653),
                                     noise=4.063, blur=0.757, lane_width_mm=76.2, supersample=4, seed=5025018)
    assert all(p.fully_in_view for p in truth.potholes)
    result, match, blobs = detect_potholes(img, cam, model)
    assert blobs.threshold.shadow is not None and blobs.threshold.shadow.min() < 0.6
    assert result.n_potholes == 2
    _assert_found_near(match, potholes)


def test_faint_band_ending_inside_a_pothole_is_completed(bundled):
    # Seed 5028, 800 x 600 camera (f = 700 px), frame 38, sand: a faint band (0.75 of the light) ends inside
    # a pothole 11.2 ft ahead. No shadow's light is carried into the shaded white (1.08 of the lit ground,
    # under the contrast bar 1.2), so the lit piece (0.33 of the model) was fitted and the contrast showed
    # round 0.94 of its ellipse, but the rest was read as lit ground and the ellipse was dropped. The rest
    # is a white because its own stretch of the outline shows the white's contrast.
    from hephaestos.simulation.ground import Shadow

    cam, model = _camera_in_seed001_pose(bundled, 800, 600, 700.0)
    band = Shadow(polygon=((-11763.19, 2310.13), (391.40, 3264.52), (362.67, 3630.34), (-11791.91, 2675.95)),
                  light=0.7479, penumbra_mm=16.41)
    lanes = [((-1950.68, -1385.57), (-63.18, 24453.59)), ((1089.22, -1607.63), (2976.72, 24231.53))]
    potholes = [(1342.45, 2871.88, FT), (181.54, 3398.05, FT)]
    img, truth = render_ground_frame(ground_homography(cam, model.plane_z_mm), size=(800, 600), texture="sand",
                                     potholes=potholes, lane_lines=lanes, shadows=[band],
                                     spots=[(422.64, 6869.87, 83.16), (-1697.36, 6680.74, 55.09)],
                                     light=Light(gain=0.96434, ramp=0.07065, ramp_angle=203.709, offset=5.2207),
                                     noise=5.0003, blur=0.3885, lane_width_mm=76.2, supersample=3, seed=5028038)
    assert all(p.fully_in_view for p in truth.potholes)
    result, match, _ = detect_potholes(img, cam, model)
    assert result.n_potholes == 2
    _assert_found_near(match, potholes)


def test_pothole_holed_by_a_band_across_its_middle_is_completed(bundled):
    # Seed 5034, 640 x 480 camera (f = 600 px), frame 17, grass: a pole's band (0.41 of the light) crosses
    # a pothole 10.5 ft ahead along its major axis, with a lane line. The lit rims above and below the band
    # join round its ends into one ring about the model's size (0.80 of its area, fill 0.75): not small
    # enough to be tried as a lit piece, too holed for the fill check. The model's ellipse fits its outline,
    # the contrast shows round it and the hole lies in the shadow: it is completed.
    from hephaestos.simulation.ground import Shadow

    cam, model = _camera_in_seed001_pose(bundled, 640, 480, 600.0)
    band = Shadow(polygon=((-10514.60, -2478.11), (96.85, 3525.40), (-167.54, 3992.71), (-10778.99, -2010.79)),
                  light=0.41121, penumbra_mm=32.594)
    lanes = [((-1917.02, -1275.85), (1595.92, 24392.88)), ((1102.83, -1689.14), (4615.77, 23979.60))]
    pothole = (-1125.07, 2985.66, FT)
    spots = [(761.35, 5897.41, 82.63), (532.91, 7952.56, 54.07), (-1324.42, 5127.50, 61.69), (-1282.40, 7513.20, 43.77),
             (144.63, 1730.59, 40.37), (302.62, 8382.05, 50.33)]
    img, truth = render_ground_frame(ground_homography(cam, model.plane_z_mm), size=(640, 480), texture="grass",
                                     potholes=[pothole], lane_lines=lanes, spots=spots, shadows=[band],
                                     light=Light(gain=1.14250, ramp=0.21545, ramp_angle=304.1729, offset=5.7583),
                                     noise=4.2000, blur=0.7559, lane_width_mm=76.2, supersample=3, seed=5034068)
    assert truth.potholes[0].fully_in_view
    result, match, _ = detect_potholes(img, cam, model)
    assert result.is_present() and result.n_potholes == 1
    assert result.get_distance() == pytest.approx(np.hypot(*pothole[:2]) / FT, rel=0.02)
    assert match.fill_ratio[match.is_pothole][0] >= 0.9


def test_pothole_cut_by_a_band_shows_its_contrast_beyond_the_blur(setup):
    # Seed 5046, bundled camera, frame 24, grass: a pole's band (0.67 of the light) cuts a pothole 7.9 ft
    # ahead into two lit pieces (0.19 and 0.36 of the model). The larger is fitted, but 2 px either side
    # of the outline both reads lay within the edge's blur (the camera's defocus, 0.83 px here, and the
    # ratio image's own 1 px smoothing), so the white's contrast fell short of the bar round too much of
    # the ellipse. Read half a pixel further out, it shows round most of it and the pothole is completed.
    from hephaestos.simulation.ground import Shadow

    cam, model, H = setup
    band = Shadow(polygon=((-4897.31, -7486.67), (1286.73, 3020.59), (1062.46, 3152.59), (-5121.58, -7354.68)),
                  light=0.67181, penumbra_mm=11.961)
    lanes = [((-1456.31, -1492.11), (-882.54, 24409.53)), ((1590.94, -1559.62), (2164.72, 24342.03))]
    potholes = [(701.48, 1246.36, FT), (761.50, 2293.22, FT)]
    img, truth = render_ground_frame(H, size=(256, 256), texture="grass", potholes=potholes, lane_lines=lanes,
                                     shadows=[band], light=Light(gain=0.71498, ramp=0.25993, ramp_angle=337.9941,
                                                                 offset=-1.1136),
                                     noise=3.1400, blur=0.8255, lane_width_mm=76.2, supersample=4, seed=5046096)
    assert truth.potholes[1].fully_in_view
    _, match, _ = detect_potholes(img, cam, model)
    _assert_found_near(match, potholes[1:])


@pytest.mark.parametrize("size, f, x_mm, band_x", [((640, 480), 600.0, 1121.32, 0.0), ((800, 600), 700.0, 1200.82, 79.51)])
def test_pothole_under_a_band_along_it_is_fitted_on_its_whole_outline(bundled, size, f, x_mm, band_x):
    # Seed 5044, frame 13, asphalt, 640 x 480 and 800 x 600 cameras: a pole's band (0.47 of the light), 0.7
    # of the pothole's width, runs along its major axis 10.7 ft ahead and ends just short of it; a lane line
    # crosses it. Most of the white's outline lies within a shadow's edge reach, and the fit on what is
    # left (the band's ends, the lane line's stub) went astray (83 px off on 800 x 600, yet within its own
    # error bar). The white's outline in the shade is its own: the whole outline is fitted next, the
    # contrast shows round the ellipse and the pothole is completed.
    from hephaestos.simulation.ground import Shadow

    cam, model = _camera_in_seed001_pose(bundled, *size, f)
    band = Shadow(polygon=((12157.20 + band_x, -572.81), (642.18 + band_x, 3433.33), (504.05 + band_x, 3036.31),
                           (12019.07 + band_x, -969.83)), light=0.47241, penumbra_mm=31.838)
    lanes = [((-1579.55, -1714.40), (-4520.77, 24026.10)), ((1448.74, -1368.38), (-1492.48, 24372.13))]
    pothole = (x_mm, 3064.03, FT)
    img, truth = render_ground_frame(ground_homography(cam, model.plane_z_mm), size=size, texture="asphalt",
                                     potholes=[pothole], lane_lines=lanes, shadows=[band],
                                     light=Light(gain=0.92299, ramp=0.22049, ramp_angle=165.2087, offset=-7.2280),
                                     noise=4.3655, blur=0.4327, lane_width_mm=76.2, supersample=3, seed=5044013)
    assert truth.potholes[0].fully_in_view
    _, match, _ = detect_potholes(img, cam, model)
    _assert_found_near(match, [pothole])


def test_near_pothole_cut_by_a_band_is_fitted_though_its_vote_is_off(bundled):
    # Seed 5041, frame 26, sand, 640 x 480 camera: a pole's band (0.38 of the light) cuts a pothole 6.1 ft
    # ahead into two lit pieces (0.42 and 0.24 of the model). So near, the model's image grows fast down
    # the view: at the upper piece's centroid its semi-minor axis is 42.7 px, at the white's centre 49.9,
    # and the centre voted with the first shape fell 7 px off, too far for the fit's 2 px band. The first
    # fit now starts from a band widened by that change of shape; it holds and the pothole is completed.
    from hephaestos.simulation.ground import Shadow

    cam, model = _camera_in_seed001_pose(bundled, 640, 480, 600.0)
    band = Shadow(polygon=((8678.15, -317.86), (-3107.13, 2804.97), (-3197.66, 2463.31), (8587.62, -659.51)),
                  light=0.38000, penumbra_mm=50.586)
    lanes = [((-1852.47, -1622.40), (-3198.08, 24250.63)), ((1191.41, -1464.10), (-154.20, 24408.94))]
    pothole = (471.50, 1805.89, FT)
    img, truth = render_ground_frame(ground_homography(cam, model.plane_z_mm), size=(640, 480), texture="sand",
                                     potholes=[pothole], lane_lines=lanes, shadows=[band],
                                     spots=[(1059.96, 6897.95, 87.09), (-1376.15, 4687.96, 85.50)],
                                     light=Light(gain=1.13530, ramp=0.12899, ramp_angle=27.8114, offset=7.3763),
                                     noise=2.2901, blur=0.8905, lane_width_mm=76.2, supersample=3, seed=5041026)
    assert truth.potholes[0].fully_in_view
    _, match, _ = detect_potholes(img, cam, model)
    _assert_found_near(match, [pothole])


def test_pothole_under_a_band_along_its_side_near_the_image_edge_is_completed(bundled):
    # Seed 5051, frame 18, sand, 640 x 480 camera: a pole's band (0.37 of the light) ends inside a
    # pothole 11.3 ft ahead near the right edge of the view; only a lit tip is left (0.20 of the model).
    # The outline fit is right (0.6 px off), but the contrast showed round only 0.67 of it: the band's
    # side runs just outside the white's upper outline, so there the inside read is shaded and the outside
    # one lit (15 of 72 points), and 5 outside reads fall beyond the image's edge. Neither says anything
    # of the white: those points no longer count against it.
    from hephaestos.simulation.ground import Shadow

    band = Shadow(polygon=((-7416.35, -4836.41), (1761.39, 3189.42), (1301.0, 3715.88), (-7876.74, -4309.95)),
                  light=0.3729, penumbra_mm=29.39)
    lanes = [((-1493.11, -1357.39), (1562.27, 24369.82)), ((1533.62, -1716.84), (4589.00, 24010.36))]
    potholes = [(-1230.08, 2109.99, FT), (1433.58, 3118.62, FT)]
    cam, model, img, truth = _traced_frame(bundled, 640, 480, 600.0, texture="sand",
                                           potholes=potholes, lane_lines=lanes, shadows=[band],
                                           spots=[(155.24, 3176.38, 17.89), (-1630.52, 6474.67, 19.48),
                                                  (-1243.59, 6405.33, 39.28)],
                                           light=Light(gain=0.73546, ramp=0.13398, ramp_angle=310.5437, offset=1.4245),
                                           noise=2.3732, blur=0.3945, seed=5051018)
    assert [p.fully_in_view for p in truth.potholes] == [False, True]
    _, match, _ = detect_potholes(img, cam, model)
    _assert_found_near(match, potholes[1:])


def test_far_pothole_on_a_near_ones_lane_line_keeps_its_ends(bundled):
    # Seed 5053, frame 37, asphalt, 800 x 600 camera: a lane line joins a near pothole partly in view
    # (8.2 ft) and a far one fully in view (11.8 ft) into one blob, split by the near one's disc (38 px).
    # The far one's middle outlasted that disc, but its ends, opened again by their own smaller discs,
    # touched it and were left out as stubs of the line: a disc of 0.45 of the model's area was left.
    # A kept piece thinner than its disc is now opened again with what was removed round it.
    from hephaestos.simulation.ground import Shadow

    shadow = Shadow(polygon=((38615.65, -45484.94), (-8242.56, -84477.63), (-86227.94, 9238.78),
                             (-39369.74, 48231.47)), light=0.4021, penumbra_mm=33.0)
    lanes = [((-1594.52, -1667.72), (-3828.75, 24143.76)), ((1442.12, -1404.87), (-792.11, 24406.61))]
    potholes = [(1295.00, 2127.41, FT), (900.88, 3471.56, FT)]
    cam, model, img, truth = _traced_frame(bundled, 800, 600, 700.0, texture="asphalt",
                                           potholes=potholes, lane_lines=lanes, shadows=[shadow],
                                           spots=[(-1438.09, 1781.54, 15.51), (1490.12, 3522.27, 77.76),
                                                  (-107.27, 8446.49, 80.12), (1181.15, 4805.27, 44.07),
                                                  (-1197.24, 4577.00, 72.72)],
                                           light=Light(gain=1.03893, ramp=0.23217, ramp_angle=342.6383, offset=6.9050),
                                           noise=3.5368, blur=0.3845, seed=5053037)
    assert [p.fully_in_view for p in truth.potholes] == [False, True]
    _, match, _ = detect_potholes(img, cam, model)
    _assert_found_near(match, potholes[1:])


def test_pothole_under_a_faint_band_that_is_not_found_is_completed(bundled):
    # Seed 5053, frame 29, asphalt, 800 x 600 camera: a pole's band lets 0.61 of the light through across
    # the lower half of a pothole 7.9 ft ahead. On dark asphalt the white's contrast is high (about 2.9
    # times the ground), the blob threshold halfway, and the shaded half (0.61 of the white) falls below
    # it; the band itself is too faint against the asphalt for the light of the shadows to find it, so
    # the outline step never ran: the lit half (0.53 of the model) was rejected. A frame with no shadow
    # found now has its large pieces tried too, the rest a white by its own contrast.
    from hephaestos.simulation.ground import Shadow

    band = Shadow(polygon=((10407.79, -4362.87), (404.03, 2606.31), (246.14, 2379.68), (10249.91, -4589.5)),
                  light=0.61, penumbra_mm=38.56)
    lanes = [((-1743.53, -1601.18), (-2868.04, 24282.40)), ((1301.59, -1468.89), (177.09, 24414.69))]
    pothole = (1022.32, 2167.80, FT)
    cam, model, img, truth = _traced_frame(bundled, 800, 600, 700.0, texture="asphalt",
                                           potholes=[pothole], lane_lines=lanes, shadows=[band],
                                           spots=[(-1341.15, 2939.53, 37.36), (115.33, 8805.30, 94.81),
                                                  (-933.35, 1237.74, 45.61), (1664.37, 1703.33, 96.76),
                                                  (325.79, 2538.95, 23.03)],
                                           light=Light(gain=0.88995, ramp=0.01179, ramp_angle=8.5873, offset=1.8372),
                                           noise=2.6808, blur=0.5973, seed=5053029)
    assert truth.potholes[0].fully_in_view
    result, match, blobs = detect_potholes(img, cam, model)
    assert blobs.threshold.shadow is None  # the band is not found: the case the step now covers
    _assert_found_near(match, [pothole])


def test_lit_piece_accepted_by_its_axes_is_completed_to_the_whole_white(bundled):
    # Seed 5050, frame 8, grass, 800 x 600 camera: a pole's band (0.60 of the light) across a pothole 9.2 ft
    # ahead leaves a lit piece of 0.63 of the model's area whose axes (0.89, 0.82 of the model's) and fill
    # (0.87) pass the match: accepted, its centre 17 px off and its distance 3.2 % off. The outline step
    # took only rejected pieces; a piece under the area's tolerance is now tried whether accepted or not.
    from hephaestos.simulation.ground import Shadow

    band = Shadow(polygon=((4076.61, 235.06), (-4746.64, 8649.03), (-4978.11, 8406.31), (3845.14, -7.67)),
                  light=0.6025, penumbra_mm=27.26)
    lanes = [((-1319.51, -1754.49), (-5412.54, 23828.15)), ((1690.22, -1272.96), (-2402.82, 24309.68))]
    pothole = (1232.66, 2514.58, FT)
    cam, model, img, truth = _traced_frame(bundled, 800, 600, 700.0, texture="grass",
                                           potholes=[pothole], lane_lines=lanes, shadows=[band],
                                           spots=[(426.45, 2821.81, 42.53)],
                                           light=Light(gain=0.95994, ramp=0.18975, ramp_angle=273.5259, offset=-0.4243),
                                           noise=4.6483, blur=0.3387, seed=5050008)
    assert truth.potholes[0].fully_in_view
    result, match, _ = detect_potholes(img, cam, model)
    assert result.n_potholes == 1
    assert result.get_distance() == pytest.approx(np.hypot(*pothole[:2]) / FT, rel=0.01)


def test_far_pothole_on_a_wide_near_lane_line_is_cut_from_its_stub(setup):
    # Seed 5066, frame 6, gravel, bundled camera: a pothole 11.1 ft ahead lies in a pole's band (0.49 of the
    # light) with a lane line across its end. Near the camera the line is wider (4.6 px in inscribed radius
    # below the band) than the split disc the white's own size gives (7 px), so the line's stub down to the
    # image's bottom stays joined to it: a blob of 1.23 of the model's area, 0.46 of it the stub, beyond
    # trim_to_outline's tolerance; and the band hides most of the white's outline, so the fit on the lit
    # arcs (the stub's) went astray. The whole outline is now fitted too, and a stub thinner than the
    # white is no part of the tolerance.
    from hephaestos.simulation.ground import Shadow

    cam, model, H = setup
    band = Shadow(polygon=((10681.85, 773.42), (-1032.60, 4152.24), (-1230.05, 3467.70), (10484.41, 88.87)),
                  light=0.4894, penumbra_mm=32.88)
    lanes = [((-1732.65, -1662.88), (-3734.88, 24167.64)), ((1306.24, -1427.32), (-696.00, 24403.20))]
    pothole = (1273.56, 3141.98, FT)
    img, truth = render_ground_frame(H, size=(256, 256), texture="gravel", potholes=[pothole], lane_lines=lanes,
                                     shadows=[band], spots=[(-774.36, 1612.26, 85.88), (-581.08, 1306.48, 82.56),
                                                            (426.07, 2144.97, 54.27), (389.43, 4174.71, 54.41),
                                                            (1715.80, 1906.11, 61.31), (-990.84, 2696.92, 62.25)],
                                     light=Light(gain=0.88273, ramp=0.19535, ramp_angle=29.8887, offset=-3.5146),
                                     noise=3.2227, blur=0.6060, lane_width_mm=76.2, supersample=4, seed=5066027)
    assert truth.potholes[0].fully_in_view
    _, match, _ = detect_potholes(img, cam, model)
    _assert_found_near(match, [pothole])


def test_pothole_joined_to_a_grass_patch_lifted_by_a_false_shade_is_cut_to_its_outline(setup):
    # Seed 5068, frame 22, grass, bundled camera: a pothole 11.7 ft ahead in the light just before the edge
    # of the vehicle's shadow (0.48 of the light) over the far ground. The light of the shadows is carried
    # wrongly into the lit grass beside the white (0.80), which reads as bright as it and joins it: a blob
    # of 1.74 of the model's area, its major axis 1.66 of the model's, past what trim_to_outline took
    # (1.56). The model's ellipse fits the white's outline (contrast all round), and cuts the patch away.
    from hephaestos.simulation.ground import Shadow

    cam, model, H = setup
    shadow = Shadow(polygon=((-52525.61, 34107.54), (-22358.02, 87079.59), (83586.08, 26744.40),
                             (53418.48, -26227.64)), light=0.4818, penumbra_mm=33.41)
    lanes = [((-1325.96, -1556.49), (-1951.88, 24343.95)), ((1721.16, -1482.85), (1095.24, 24417.59))]
    potholes = [(130.64, 3566.07, FT), (-292.23, 1492.98, FT)]
    img, truth = render_ground_frame(H, size=(256, 256), texture="grass", potholes=potholes, lane_lines=lanes,
                                     shadows=[shadow], spots=[(1715.95, 3136.39, 35.62), (-1478.94, 5635.16, 50.11),
                                                              (-632.59, 5587.15, 63.69), (878.57, 5233.71, 26.93)],
                                     light=Light(gain=0.87527, ramp=0.02496, ramp_angle=165.9415, offset=8.2696),
                                     noise=2.4194, blur=0.3136, lane_width_mm=76.2, supersample=4, seed=5068088)
    assert [p.fully_in_view for p in truth.potholes] == [True, False]
    _, match, _ = detect_potholes(img, cam, model)
    _assert_found_near(match, potholes[:1])


def test_grass_under_a_sky_read_as_its_ground_level_makes_no_pothole(setup):
    # Seed 5069, frame 19, grass, bundled camera, no pothole: the vehicle's shadow (0.55 of the light) over
    # the near left corner. Over the fitted light the sky, flat, made a tall narrow peak at 0.78, within the
    # ground's window of the histogram, and was taken for the ground's level (the ground's own peak is at
    # 1.02): the threshold fell into the grass's texture (1.07) and a patch of it passed for a pothole.
    # The ground's level is now read on the pixels below the horizon only.
    from hephaestos.simulation.ground import Shadow

    cam, model, H = setup
    shadow = Shadow(polygon=((58626.20, -15126.46), (42276.72, -73853.08), (-75176.52, -41154.12),
                             (-58827.04, 17572.50)), light=0.5532, penumbra_mm=30.54)
    lanes = [((-1143.29, -1601.36), (-2820.17, 24252.32)), ((1898.32, -1404.08), (221.43, 24449.60))]
    img, _ = render_ground_frame(H, size=(256, 256), texture="grass", potholes=[], lane_lines=lanes, shadows=[shadow],
                                 spots=[(-660.20, 3030.15, 90.02), (-1201.26, 6106.69, 94.38), (1068.68, 8745.60, 83.44),
                                        (-1708.06, 7225.46, 71.84), (-1664.97, 1836.05, 53.50)],
                                 light=Light(gain=0.89989, ramp=0.13975, ramp_angle=64.6150, offset=5.5854),
                                 noise=3.4842, blur=0.5621, lane_width_mm=76.2, supersample=4, seed=5069076)
    result, _, blobs = detect_potholes(img, cam, model)
    assert blobs.threshold.ground > 0.9  # the ground's level, not the sky's
    assert result.n_potholes == 0
