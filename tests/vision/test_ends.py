"""Line ends on faint scenes (hephaestos.vision.ends): carried out to where the edge's gradient fades."""

from __future__ import annotations

import cv2
import numpy as np

from hephaestos.geometry.matching import score_segments
from hephaestos.vision.ends import (
    CLEAR_LONG_GAP, CLEAR_LONG_STRIDE, CLEAR_MIN_LENGTH, CLEAR_STRENGTH_SAMPLES, extend_ends,
)
from hephaestos.vision.gradient import compute_gradient
from hephaestos.vision.pipeline import detect_image

# A bright square's outline (pixel centres at whole numbers); each edge runs corner to corner.
LO, HI = 60.5, 130.5
EDGES = np.array([[LO, LO, HI, LO], [HI, LO, HI, HI], [HI, HI, LO, HI], [LO, HI, LO, LO]])


def _square(contrast: float, noise: float, blur: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    left = np.arange(192.0) - 0.5  # each pixel's left (top) edge
    cover = np.clip(np.minimum(left + 1.0, HI) - np.maximum(left, LO), 0.0, 1.0)
    image = cv2.GaussianBlur(100.0 + contrast * np.outer(cover, cover), (0, 0), blur)
    return np.clip(np.rint(image + rng.normal(0.0, noise, image.shape)), 0, 255).astype(np.uint8)


def test_a_blurred_square_is_found_out_to_its_corners():
    # Contrast 12 in noise 4 under a blur of 2: the regions stop a few pixels before each corner, where
    # the gradient turns. Before the ends were carried out these 6 draws had a mean recall of 0.961
    # (none above 0.971); with them 0.989 (none below 0.979).
    recalls = []
    for seed in range(6):
        found = detect_image(_square(12.0, 4.0, 2.0, seed)).detection
        assert found.parameters["coarse"] is True  # a faint scene: the ends are carried out
        recalls.append(score_segments(found.endpoints, EDGES).recall)
    assert min(recalls) > 0.975
    assert np.mean(recalls) > 0.98


def test_on_a_clear_scene_the_ends_walk():
    # Contrast 40 in noise 2 under a blur of 2: a clear scene (no coarse pass), whose regions still stop
    # short of the corners. The walks carry the ends out there too: recall 0.929-0.961 without
    # the ends on these 4 draws, 0.982-0.993 with them.
    for seed in range(4):
        image = _square(40.0, 2.0, 2.0, seed)
        found = detect_image(image).detection
        assert found.parameters["coarse"] is False and found.parameters["ends"] is True
        none = detect_image(image, ends=False).detection
        assert score_segments(found.endpoints, EDGES).recall > score_segments(none.endpoints, EDGES).recall + 0.02


def test_on_a_clear_scene_only_the_lines_of_the_least_length_walk():
    # The clear-scene walk leaves the ends of lines shorter than CLEAR_MIN_LENGTH as fitted; some of the
    # longer ones move out (the square's edges, which the regions stop short of).
    image = _square(40.0, 2.0, 2.0, 0)
    found = detect_image(image).detection
    fitted = detect_image(image, ends=False).detection.endpoints
    assert found.parameters["coarse"] is False and len(found.endpoints) == len(fitted)
    length = np.hypot(fitted[:, 2] - fitted[:, 0], fitted[:, 3] - fitted[:, 1])
    short = length < CLEAR_MIN_LENGTH
    assert short.any() and (~short).any()
    np.testing.assert_array_equal(found.endpoints[short], fitted[short])
    assert (np.abs(found.endpoints[~short] - fitted[~short]).max(axis=1) > 1.0).any()


def test_a_few_strength_samples_move_an_end_as_one_a_pixel_does():
    # The middle third of the top edge, noiseless and then in noise 2: its own mean from 4 samples sets
    # the same stop as from one a pixel to within a pixel; a line below min_length stays.
    for noise in (0.0, 2.0):
        gradient = compute_gradient(_square(40.0, noise, 2.0, 1).astype(np.float32))
        piece = np.array([[HI - 25.0, LO, LO + 25.0, LO]])
        every = extend_ends(gradient, piece)
        few = extend_ends(gradient, piece, strength_samples=CLEAR_STRENGTH_SAMPLES)
        assert np.abs(every - piece).max() > 15 and np.abs(few - every).max() <= 1.0
        np.testing.assert_array_equal(extend_ends(gradient, piece, min_length=21.0), piece)  # 20 px long


def test_an_end_stops_at_the_corner_of_a_noiseless_blurred_edge():
    # The top edge of the square (bright below it: walking -x, the darker side, above, is on the right),
    # given as its middle third only: both ends move out to about the corners, where the gradient along
    # the edge's normal is half its middle's, and no farther.
    grey = _square(40.0, 0.0, 2.0, 0).astype(np.float32)
    short = np.array([[HI - 25.0, LO, LO + 25.0, LO]])
    (x1, y1, x2, y2), = extend_ends(compute_gradient(grey), short)
    assert (y1, y2) == (LO, LO)  # along the line only
    assert abs(x1 - HI) <= 1.5 and abs(x2 - LO) <= 1.5


def test_a_line_of_the_other_polarity_or_no_edge_stays():
    grey = _square(40.0, 0.0, 2.0, 0).astype(np.float32)
    gradient = compute_gradient(grey)
    reversed_edge = np.array([[LO + 25.0, LO, HI - 25.0, LO]])  # its darker side on the wrong side
    flat = np.array([[10.0, 10.0, 40.0, 10.0]])  # no edge there
    for line in (reversed_edge, flat):
        np.testing.assert_array_equal(extend_ends(gradient, line), line)
    assert extend_ends(gradient, np.zeros((0, 4))).shape == (0, 4)


def _faint_edge(x_lo: float, x_hi: float, seed: int, contrast: float = 4.0, noise: float = 4.0):
    """A horizontal edge at y = 100.5 from x_lo to x_hi (brighter below), blurred 1.2, in noise, smoothed as the
    default preprocessing smooths (sigma 1.4); its gradient and the gradient's noise measured off the edge."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:200, 0:256].astype(np.float64)
    image = 100.0 + contrast * ((y > 100.5) & (x > x_lo) & (x < x_hi))
    image = cv2.GaussianBlur(image, (0, 0), 1.2) + rng.normal(0.0, noise, image.shape)
    gradient = compute_gradient(cv2.GaussianBlur(image.astype(np.float32), (7, 7), 1.4))
    return gradient, float(np.std(gradient.gx[:60]))


def test_a_faint_edge_is_followed_past_its_weak_samples_given_the_noise():
    # Contrast 6 in noise 4 (the middle of the low-contrast family's 3-10): a 30 px piece in the middle of a
    # 215 px edge. The first walk stops at the first sample below half the piece's mean (share of the edge
    # covered, mean of these 8 draws: 0.36, none above 0.45); the long walk, given the noise, follows it on
    # through its weak samples (0.79, none below 0.68).
    edge = np.array([[20.5, 100.5, 235.5, 100.5]])
    piece = np.array([[140.0, 100.5, 110.0, 100.5]])  # walking -x: the darker side, above, on the right
    old, new = [], []
    for seed in range(8):
        gradient, noise = _faint_edge(20.5, 235.5, seed, contrast=6.0)
        for out, options in ((old, {}), (new, {"gradient_noise": noise})):
            out.append(score_segments(extend_ends(gradient, piece, **options), edge).recall)
    assert np.mean(old) < 0.4 and max(old) < 0.5
    assert np.mean(new) > 0.75 and min(new) > 0.6


def test_the_long_walk_stops_at_the_edge_end_and_within_the_lines_direction():
    # The edge runs from x = 90.5 to x = 170.5 only: the long walk, free to go 512 px, ends within 8 px
    # of both of its ends and not past them (more than the first walk's half pixel beyond). A line whose
    # direction is uncertain by 0.1 (its fit's sigma_slope) may stray 1 px within 10 px of its centre:
    # no long walk, the first walk's ends.
    for seed in range(4):
        gradient, noise = _faint_edge(90.5, 170.5, seed, contrast=8.0)
        piece = np.array([[140.0, 100.5, 120.0, 100.5]])
        (x1, _, x2, _), = extend_ends(gradient, piece, gradient_noise=noise)
        assert 162.5 <= x1 <= 171.0 and 90.0 <= x2 <= 98.5
        uncertain = extend_ends(gradient, piece, gradient_noise=noise, sigma_slope=np.array([0.1]))
        np.testing.assert_array_equal(uncertain, extend_ends(gradient, piece))


def test_the_long_walk_leaves_noise_alone():
    # No edge at all: lines laid on pure noise move no farther than the first walk moves them.
    rng = np.random.default_rng(5)
    grey = cv2.GaussianBlur(rng.normal(100.0, 4.0, (200, 256)).astype(np.float32), (7, 7), 1.4)
    gradient = compute_gradient(grey)
    noise = float(np.std(gradient.gx))
    x = rng.uniform(40, 216, (200, 1))
    y = rng.uniform(40, 160, (200, 1))
    angle = rng.uniform(0, 2 * np.pi, (200, 1))
    lines = np.hstack([x, y, x + 20 * np.cos(angle), y + 20 * np.sin(angle)])
    np.testing.assert_array_equal(extend_ends(gradient, lines, gradient_noise=noise), extend_ends(gradient, lines))


def _rusty_edge(seed: int, contrast: float = 16.0, rust: float = 8.0, noise: float = 2.0):
    """A horizontal edge at y = 100.5 from x = 20.5 to 235.5 (brighter below) under a rust of standard deviation
    ``rust`` at a scale of 3 px, blurred 1.2, in noise, smoothed as the default preprocessing smooths; its
    gradient and the gradient's noise, measured on the noise alone (the rust is no white noise)."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:200, 0:256].astype(np.float64)
    texture = cv2.GaussianBlur(rng.normal(0.0, 1.0, x.shape), (0, 0), 3.0)
    image = 100.0 + contrast * ((y > 100.5) & (x > 20.5) & (x < 235.5)) + rust * texture / texture.std()
    image = cv2.GaussianBlur(image, (0, 0), 1.2) + rng.normal(0.0, noise, x.shape)
    gradient = compute_gradient(cv2.GaussianBlur(image.astype(np.float32), (7, 7), 1.4))
    alone = cv2.GaussianBlur(rng.normal(100.0, noise, x.shape).astype(np.float32), (7, 7), 1.4)
    return gradient, float(np.std(compute_gradient(alone).gx))


def test_on_a_clear_scene_the_long_walk_follows_an_edge_through_its_rust():
    # Contrast 16 under a rust of 8 (the clutter family's) in noise 2: the rust turns and weakens the
    # edge's gradient every few pixels, and the first walk from a 30 px piece stops at the first weak
    # sample (share of the edge covered, mean of these 8 draws: 0.33, none above 0.45). With the noise,
    # the clear scene's long walk (a reading every CLEAR_LONG_STRIDE px) follows it on (0.80, none below
    # 0.48; the detector walks so on clear scenes since session 15).
    edge = np.array([[20.5, 100.5, 235.5, 100.5]])
    piece = np.array([[140.0, 100.5, 110.0, 100.5]])  # walking -x: the darker side, above, on the right
    clear = {"strength_samples": CLEAR_STRENGTH_SAMPLES, "min_length": CLEAR_MIN_LENGTH}
    old, new = [], []
    for seed in range(8):
        gradient, noise = _rusty_edge(seed)
        old.append(score_segments(extend_ends(gradient, piece, **clear), edge).recall)
        walked = extend_ends(gradient, piece, gradient_noise=noise, long_stride=CLEAR_LONG_STRIDE, gap=CLEAR_LONG_GAP,
                             **clear)
        new.append(score_segments(walked, edge).recall)
    assert np.mean(old) < 0.4 and max(old) < 0.5
    assert np.mean(new) > 0.7 and min(new) > 0.4
