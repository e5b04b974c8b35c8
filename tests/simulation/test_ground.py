"""Ground-plane frames (seed 001's obstacle course): rendering through a homography, exact edges, truth."""

from __future__ import annotations

import numpy as np
import pytest

from hephaestos.simulation.ground import Light, render_ground_frame

# Top-down: 2 mm per px, ground +y is image up, origin at pixel (127.5, 127.5).
TOP = np.array([[0.5, 0.0, 127.5], [0.0, -0.5, 127.5], [0.0, 0.0, 1.0]])


def _tilted() -> np.ndarray:
    """Seed 001's view: 4 ft high, the axis meeting the ground 12 ft ahead (+y), f = 256 px."""
    K = np.array([[256.0, 0.0, 127.5], [0.0, 256.0, 127.5], [0.0, 0.0, 1.0]])
    C = np.array([0.0, 0.0, 1219.2])
    z = np.array([0.0, 3657.6, -1219.2])
    z /= np.linalg.norm(z)
    x = np.array([1.0, 0.0, 0.0])
    R = np.stack([x, np.cross(z, x), z])
    t = -R @ C
    return K @ np.column_stack([R[:, 0], R[:, 1], t])


TILT = _tilted()  # the horizon is 256 tan(atan(1/3)) = 85.3 px above the centre: row 42.2


def test_white_disc_has_exact_area_and_centre():
    options = dict(texture="asphalt", noise=0.0, blur=0.0, supersample=8, seed=2)
    img, truth = render_ground_frame(TOP, potholes=[(10.0, -20.0, 80.0)], **options)
    bare, _ = render_ground_frame(TOP, **options)
    # A disc of radius 40 px at (132.5, 137.5): its coverage from the two renderings.
    cover = (img.astype(float) - bare) / (235.0 - bare)
    yy, xx = np.mgrid[:256, :256]
    inner = np.hypot(xx - 132.5, yy - 137.5) < 39
    assert (img[inner] == 235).all()
    assert cover.sum() == pytest.approx(np.pi * 40 ** 2, rel=0.002)
    cx, cy = (cover * xx).sum() / cover.sum(), (cover * yy).sum() / cover.sum()
    assert (cx, cy) == pytest.approx((132.5, 137.5), abs=0.02)
    p = truth.potholes[0]
    assert p.fully_in_view and p.in_view
    np.testing.assert_allclose(p.centre_px, (132.5, 137.5), atol=1e-9)


def test_truth_tells_fully_partly_and_not_in_view():
    _, truth = render_ground_frame(TOP, potholes=[(0.0, 0.0, 100.0), (250.0, 0.0, 30.0), (400.0, 0.0, 50.0),
                                                   (0.0, 253.0, 10.0)], noise=0.0)
    flags = [(p.fully_in_view, p.in_view) for p in truth.potholes]
    assert flags == [(True, True), (False, True), (False, False), (False, True)]
    # Beyond the horizon of a tilted view: not in front of the camera.
    # Seed 001's view: the bottom row sees the ground 4 ft ahead, and the
    # ground at depth zero is 4/3 ft behind the camera.
    _, truth = render_ground_frame(TILT, potholes=[(0.0, -1000.0, 100.0), (0.0, 1300.0, 150.0),
                                                    (0.0, 3657.6, 304.8), (0.0, 1900.0, 304.8)])
    assert [p.fully_in_view for p in truth.potholes] == [False, False, True, True]
    assert truth.potholes[0].centre_px is None and not truth.potholes[0].in_view
    assert truth.potholes[1].in_view  # its far half is seen
    np.testing.assert_allclose(truth.potholes[2].centre_px, (127.5, 127.5), atol=1e-9)


def test_lane_line_is_three_inches_wide_and_sky_above_the_horizon():
    img, _ = render_ground_frame(TOP, lane_lines=[((-100.0, -300.0), (-100.0, 300.0))], texture="grass",
                                 noise=0.0, blur=0.0, supersample=8)
    # 76.2 mm at 2 mm per px: 38.1 px wide, centred on column 77.5.
    row = img[128].astype(float)
    ground = np.median(row)
    width = np.clip((row - ground) / (235.0 - ground), 0, 1)[40:120].sum()
    assert width == pytest.approx(38.1, abs=1.0)
    img, _ = render_ground_frame(TILT, texture="sand", noise=0.0, blur=0.0, sky=30.0)
    assert (img[:42] == 30).all() and (img[43:] > 100).all()


def test_light_gain_ramp_noise_and_seed():
    a, _ = render_ground_frame(TOP, texture="sand", noise=0.0, blur=0.0, seed=5)
    b, _ = render_ground_frame(TOP, texture="sand", noise=0.0, blur=0.0, seed=5, light=Light(gain=0.5))
    assert np.abs(b.astype(float) - 0.5 * a.astype(float)).max() <= 1.0
    c, _ = render_ground_frame(TOP, texture="sand", noise=0.0, blur=0.0, seed=5, light=Light(ramp=0.5))
    t = np.arange(256) / 255.0 - 0.5  # -1/2 at the left column, +1/2 at the right
    assert np.abs(c - a * (1 + 0.5 * t)[None, :]).max() <= 0.5 + 0.5 * 1.25  # two roundings
    n1, _ = render_ground_frame(TOP, noise=5.0, seed=1)
    n2, _ = render_ground_frame(TOP, noise=5.0, seed=1)
    n3, _ = render_ground_frame(TOP, noise=5.0, seed=2)
    assert np.array_equal(n1, n2) and not np.array_equal(n1, n3)
    # Over the wide tilted view the textures average near their albedos.
    means = {}
    for texture in ("asphalt", "grass", "sand"):
        img, _ = render_ground_frame(TILT, texture=texture, seed=3)
        means[texture] = img[50:].mean()
    assert means["asphalt"] + 10 < means["grass"] < means["sand"] - 40
    assert means == pytest.approx({"asphalt": 75.0, "grass": 95.0, "sand": 160.0}, abs=10.0)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="texture 'snow'"):
        render_ground_frame(TOP, texture="snow")
    with pytest.raises(ValueError, match="3 x 3"):
        render_ground_frame(np.eye(4))


def test_shadow_band_darkens_ground_and_white_by_its_light_with_a_linear_penumbra():
    from hephaestos.simulation.ground import Shadow

    options = dict(texture="sand", noise=0.0, blur=0.0, supersample=4, seed=5, potholes=[(0.0, 0.0, 60.0)])
    # A band 40 mm (20 px) wide along ground x = 0, top to bottom, letting through 40 % of the light.
    band = Shadow.band((0.0, -300.0), (0.0, 300.0), 40.0, light=0.4, penumbra_mm=10.0)
    lit, _ = render_ground_frame(TOP, **options)
    shaded, truth = render_ground_frame(TOP, shadows=[band], **options)
    ratio = shaded.astype(float) / np.maximum(lit, 1)
    # Column 127.5 is ground x = 0: the band covers x in [-20, 20] mm = columns 117.5-137.5.
    assert np.median(ratio[:, 122:134]) == pytest.approx(0.4, abs=0.01)  # the white disc (rows 97-158) too
    assert np.median(ratio[110:145, 122:134]) == pytest.approx(0.4, abs=0.01)
    assert (ratio[:, :112] == 1).all() and (ratio[:, 144:] == 1).all()
    # The penumbra (10 mm = 5 px centred on the edge) is half way at the edge itself.
    assert np.median(ratio[:, 117:119].mean(axis=1)) == pytest.approx(0.7, abs=0.06)
    assert truth.shadows == [band]
    # The band's factor itself: light inside, 1 outside, linear across the penumbra.
    np.testing.assert_allclose(band.factor(np.array([0.0, 19.0, 20.0, 21.0, 40.0]), np.zeros(5)),
                               [0.4, 0.4 + 0.6 * 0.4, 0.7, 0.4 + 0.6 * 0.6, 1.0], atol=1e-9)


def test_gravel_is_stones_of_their_own_grey_with_dark_gaps():
    img, _ = render_ground_frame(TOP, texture="gravel", noise=0.0, blur=0.0, supersample=2, seed=1)
    values = img.astype(float)
    # Stones of about 24 mm (12 px here) and darker gaps: a wide spread, a dark tail, and the
    # texture's structure at the stones' scale (neighbouring pixels alike, 12 px apart not).
    assert values.std() > 15
    assert np.percentile(values, 5) < np.median(values) - 25
    near = np.corrcoef(values[:, :-1].ravel(), values[:, 1:].ravel())[0, 1]
    far = np.corrcoef(values[:, :-24].ravel(), values[:, 24:].ravel())[0, 1]
    assert near > 0.6 and far < 0.3
    other, _ = render_ground_frame(TOP, texture="gravel", noise=0.0, blur=0.0, supersample=2, seed=2)
    assert (other != img).mean() > 0.5
