"""Bright-blob analysis (seed 001, 2.2.1 and 3.4.3): ellipse parameters, noise and lane-line removal."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hephaestos.vision.blobs import bright_threshold, find_bright_blobs

S = 8  # sub-samples per pixel side of the test renderings


def _render(shape, draw, ground=90.0, white=235.0, noise=3.0, ramp=0.0, seed=0):
    """Area-averaged white shapes (drawn by ``draw`` on an S-times finer mask) on a grey ground."""
    h, w = shape
    fine = np.zeros((h * S, w * S), np.uint8)
    draw(fine)
    cover = cv2.resize(fine.astype(np.float32) / 255.0, (w, h), interpolation=cv2.INTER_AREA)
    light = 1.0 + ramp * (np.arange(w) / (w - 1) - 0.5)[None, :]
    img = (ground + cover * (white - ground)) * light
    img += np.random.default_rng(seed).normal(0.0, noise, img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def _fine(x):
    """Pixel coordinate to the fine grid (pixel centres at (i + 0.5) S - 0.5)."""
    return int(round((x + 0.5) * S - 0.5))


def test_white_ellipse_found_with_its_parameters():
    cx, cy, a, b, ang = 140.0, 95.0, 42.0, 16.0, 25.0
    img = _render((200, 300), lambda m: cv2.ellipse(m, (_fine(cx), _fine(cy)), (int(a * S), int(b * S)), ang, 0, 360, 255, -1))
    blobs = find_bright_blobs(img)
    assert len(blobs) == 1
    np.testing.assert_allclose(blobs.centroid[0], [cx, cy], atol=0.1)
    assert blobs.semi_major[0] == pytest.approx(a, rel=0.02)
    assert blobs.semi_minor[0] == pytest.approx(b, rel=0.03)
    assert blobs.angle[0] == pytest.approx(ang, abs=1.0)
    assert blobs.fill_ratio[0] == pytest.approx(1.0, abs=0.03)
    assert blobs.elongation[0] == pytest.approx(a / b, rel=0.05)
    assert not blobs.touches_border[0]
    assert blobs.area[0] == pytest.approx(np.pi * a * b, rel=0.02)
    x, y, w, h = blobs.bbox[0]
    assert x < cx < x + w and y < cy < y + h


def test_lane_line_and_small_white_spot_removed():
    def draw(m):
        cv2.ellipse(m, (_fine(200), _fine(120)), (30 * S, 14 * S), 0, 0, 360, 255, -1)  # a pothole-sized blob
        cv2.line(m, (_fine(10), _fine(190)), (_fine(150), _fine(5)), 255, 4 * S)  # a lane line 4 px wide
        cv2.circle(m, (_fine(260), _fine(40)), int(1.8 * S), 255, -1)  # a spot of about 10 px

    blobs = find_bright_blobs(_render((200, 300), draw))
    assert len(blobs) == 1
    np.testing.assert_allclose(blobs.centroid[0], [200, 120], atol=0.2)
    assert blobs.n_split == 1  # the line, opened away by the 7 px disc
    assert blobs.n_small >= 1
    assert not blobs.split.any()
    # Without the split the line goes as elongated.
    assert find_bright_blobs(_render((200, 300), draw), split=0).n_elongated == 1
    # Without lane-line removal the line is a blob too, a long thin one.
    every = find_bright_blobs(_render((200, 300), draw), max_elongation=np.inf, split=0)
    assert len(every) == 2 and every.elongation.max() > 15
    # ...and a length limit removes it as well.
    assert len(find_bright_blobs(_render((200, 300), draw), max_elongation=np.inf, max_length=150, split=0)) == 1


def test_blob_touching_a_lane_line_is_split_from_it():
    cx, cy, a, b = 150.0, 100.0, 30.0, 12.0

    def draw(m):
        cv2.ellipse(m, (_fine(cx), _fine(cy)), (int(a * S), int(b * S)), 0, 0, 360, 255, -1)
        cv2.line(m, (_fine(60), _fine(195)), (_fine(200), _fine(5)), 255, 4 * S)  # crosses the ellipse's left part

    img = _render((200, 300), draw)
    joined = find_bright_blobs(img, split=0, max_elongation=np.inf)
    assert len(joined) == 1 and joined.fill_ratio[0] < 0.9
    blobs = find_bright_blobs(img)
    assert len(blobs) == 1 and blobs.split[0]
    # The line is cut away: the ellipse's own size and centre come back.
    assert blobs.semi_major[0] == pytest.approx(a, rel=0.1)
    assert blobs.semi_minor[0] == pytest.approx(b, rel=0.1)
    np.testing.assert_allclose(blobs.centroid[0], [cx, cy], atol=2.0)


def test_thin_blob_on_the_same_lane_line_as_a_thick_one_keeps_its_size():
    """A lane line joining a near, thick white and a far, thin one: each is split off by a disc of its own size.

    Seed 5009, bundled camera, frame 14: the split disc of the near pothole (partly in view) trimmed
    the far one on the same line to 0.65 of its length, and it was rejected.
    """
    big, small = (80.0, 150.0, 40.0, 30.0), (230.0, 60.0, 24.0, 7.5)  # cx, cy, a, b

    def draw(m):
        for cx, cy, a, b in (big, small):
            cv2.ellipse(m, (_fine(cx), _fine(cy)), (int(a * S), int(b * S)), 0, 0, 360, 255, -1)
        cv2.line(m, (_fine(60), _fine(170)), (_fine(260), _fine(50)), 255, 3 * S)  # through both

    img = _render((220, 300), draw)
    blobs = find_bright_blobs(img)
    assert blobs.split.all()
    for cx, cy, a, b in (big, small):
        i = int(np.argmin(np.hypot(*(blobs.centroid - [cx, cy]).T)))
        np.testing.assert_allclose(blobs.centroid[i], [cx, cy], atol=2.0)
        assert blobs.semi_major[i] == pytest.approx(a, rel=0.1)
        assert blobs.semi_minor[i] == pytest.approx(b, rel=0.1)
    assert len(blobs) == 2


def test_ground_alone_makes_no_blob_on_textured_dim_and_bright_ground():
    rng = np.random.default_rng(3)
    for ground, texture in ((60.0, 8.0), (170.0, 10.0), (110.0, 14.0)):
        smooth = cv2.GaussianBlur(rng.normal(0.0, 1.0, (240, 320)), (0, 0), 2.0)
        img = ground + texture * smooth / smooth.std()
        img = np.clip(img + rng.normal(0, 3, img.shape), 0, 255).astype(np.uint8)
        assert len(find_bright_blobs(img)) == 0


def test_threshold_follows_uneven_light():
    # A 50 % light ramp across the frame: sand (140 x 1.25) on the bright
    # side is brighter than the white (200 x 0.75) on the dim side.
    def draw(m):
        cv2.circle(m, (_fine(50), _fine(100)), 20 * S, 255, -1)
        cv2.circle(m, (_fine(250), _fine(100)), 20 * S, 255, -1)

    img = _render((200, 300), draw, ground=140.0, white=200.0, ramp=0.5)
    assert img[100, 50] < img[20, 280]
    blobs = find_bright_blobs(img)
    assert len(blobs) == 2
    assert blobs.area == pytest.approx(np.pi * 400, rel=0.05)
    # A global threshold cannot separate both whites from the ground.
    for t in range(100, 256, 2):
        fixed = find_bright_blobs(img, threshold=t)
        assert not (len(fixed) == 2 and np.allclose(fixed.area, np.pi * 400, rtol=0.05)), t
    assert bright_threshold(img).background is not None


def test_fixed_threshold_and_bad_input():
    img = _render((100, 100), lambda m: cv2.circle(m, (_fine(50), _fine(50)), 15 * S, 255, -1))
    fixed = bright_threshold(img, threshold=200)
    assert fixed.threshold == 200 and fixed.background is None
    assert len(find_bright_blobs(img, threshold=200)) == 1
    with pytest.raises(ValueError, match="2-D"):
        find_bright_blobs(np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(ValueError, match="too small"):
        find_bright_blobs(np.zeros((10, 10), np.uint8))


def test_border_blob_is_flagged():
    img = _render((120, 160), lambda m: cv2.circle(m, (_fine(5), _fine(60)), 20 * S, 255, -1))
    blobs = find_bright_blobs(img)
    assert len(blobs) == 1 and bool(blobs.touches_border[0])
    cols = blobs.columns()
    assert set(cols) >= {"area", "centroid_x", "semi_major", "fill_ratio", "touches_border"}


def test_blob_a_third_of_the_image_is_found_whole():
    # Issue 9: the background must not be estimated over the blob itself, or a near pothole is cut in half.
    h, w = 240, 320
    a, b = 80.0, 58.0  # pi a b = 14,600 px: about a fifth of the image's 76,800 px, a third of its height across
    img = _render((h, w), lambda m: cv2.ellipse(m, (_fine(160), _fine(130)), (int(a * S), int(b * S)), 0, 0, 360, 255, -1),
                  ramp=0.3)
    blobs = find_bright_blobs(img)
    assert len(blobs) == 1
    assert blobs.area[0] == pytest.approx(np.pi * a * b, rel=0.03)
    assert blobs.semi_minor[0] == pytest.approx(b, rel=0.03)


def test_blob_crossed_by_a_shadow_band_is_found_whole():
    # A pole's shadow (half the light, sharp edges) across a white ellipse: a smooth background alone
    # leaves the shaded part no brighter than the lit ground, and the blob comes out cut in two.
    h, w = 240, 320
    img = _render((h, w), lambda m: cv2.ellipse(m, (_fine(160), _fine(120)), (50 * S, 35 * S), 0, 0, 360, 255, -1),
                  noise=2.0).astype(np.float32)
    band = (np.arange(w)[None, :] >= 150) & (np.arange(w)[None, :] < 175)
    img = np.clip(np.rint(np.where(band, 0.5 * img, img)), 0, 255).astype(np.uint8)
    shadows = find_bright_blobs(img)
    smooth = find_bright_blobs(img, light="smooth")
    # One blob, most of it: the white just inside the shadow's edges is lost (measured: 89 % of the area).
    assert len(shadows) == 1 and shadows.area[0] == pytest.approx(np.pi * 50 * 35, rel=0.15)
    assert len(smooth) == 2  # the smooth background alone (issue 4's) cuts it in two


def test_blob_crossed_by_shadow_edges_at_full_resolution_is_one_blob():
    # The light of the shadows is measured on a working image of about 256 px a side: at 600 x 800 its
    # edges lie a few px off the true ones, and a white that a wide band crosses came out in three pieces,
    # split by dark seams along the band's edges. Bridged there, it is one blob of the right size.
    h, w = 600, 800
    a, b = 110.0, 60.0
    img = _render((h, w), lambda m: cv2.ellipse(m, (_fine(400), _fine(330)), (int(a * S), int(b * S)), 0, 0, 360,
                                                255, -1), noise=3.0).astype(np.float32)
    x, y = np.meshgrid(np.arange(w), np.arange(h))
    across = (x - 400) * np.cos(np.radians(35)) + (y - 330) * np.sin(np.radians(35))  # a band at 35 degrees
    band = (across > -20) & (across < 40)
    img = np.clip(np.rint(np.where(band, 0.45 * img, img)), 0, 255).astype(np.uint8)
    blobs = find_bright_blobs(img)
    big = blobs.area > 500
    assert big.sum() == 1
    assert blobs.area[big][0] == pytest.approx(np.pi * a * b, rel=0.06)
    assert blobs.semi_major[big][0] == pytest.approx(a, rel=0.05)


def test_sky_is_no_shadow_when_the_ground_is_given():
    # Above the horizon the sky is darker than the ground, flat and sharp-edged: read as a shadow, it
    # agreed with a pole's shadow near the horizon across the ground between them, whose texture then
    # read as a large white. Given the ground (below the horizon), nothing there is white.
    h, w = 480, 640
    rng = np.random.default_rng(1)
    tex = cv2.GaussianBlur(rng.normal(0, 1, (h, w)).astype(np.float32), (0, 0), 3)
    img = 120 * (1 + 0.08 * tex / tex.std())
    y, x = np.mgrid[0:h, 0:w]
    sky = y < 60
    img[sky] = 0.7 * 120
    band = np.abs((y - 150) - 0.15 * (x - 320)) < 12
    img = np.where(band & ~sky, 0.5 * img, img) + rng.normal(0, 3, img.shape)
    img = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    assert find_bright_blobs(img).area.max() > 10_000  # without it: the ground beyond the band is "white"
    assert len(find_bright_blobs(img, ground=~sky)) == 0
