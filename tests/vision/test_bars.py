"""Thin bars (hephaestos.vision.bars): the side a faint bar's region growth loses, and both sides on their edges."""

from __future__ import annotations

import cv2
import numpy as np

from hephaestos.geometry.matching import score_segments
from hephaestos.vision.bars import _bar_peaks
from hephaestos.vision.pipeline import detect_image

# A vertical dark bar 2.5 px wide between x = 94.25 and 96.75 (pixel centres at whole numbers).
LEFT, RIGHT = 94.25, 96.75
SIDES = np.array([[LEFT, -0.5, LEFT, 191.5], [RIGHT, -0.5, RIGHT, 191.5]])


def _bar(
    contrast: float, noise: float, blur: float, seed: int, steps: float = 0.0, sides: tuple = (LEFT, RIGHT)
) -> np.ndarray:
    """The bar (antialiased), and with ``steps`` > 0 six isolated vertical steps of that contrast beside it."""
    rng = np.random.default_rng(seed)
    left = np.arange(192.0) - 0.5  # each column's left pixel edge
    cover = np.clip(np.minimum(left + 1.0, sides[1]) - np.maximum(left, sides[0]), 0.0, 1.0)
    row = 100.0 - contrast * cover
    for lo, hi in ((20, 40), (60, 80), (130, 150)):
        row[lo:hi] += steps
    image = cv2.GaussianBlur(np.tile(row, (192, 1)), (0, 0), blur) + rng.normal(0.0, noise, (192, 192))
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def _weaker_side(image: np.ndarray, **options) -> float:
    """The recall of the bar's less found side."""
    found = detect_image(image, **options).detection
    return float(score_segments(found.endpoints, SIDES).truth_matched.min() / 192.0)


def test_the_side_a_faint_bar_loses_is_found_beside_the_other():
    # Contrast 4 in noise 4 under a blur of 1.2: the region of one side often breaks into noise while the
    # other side's holds. Before the bar test the weaker side was found on 0.65 of its length (mean of
    # these 8 draws), with it on 0.80 (0.69 and 0.86 once the ends' long walk followed faint edges on).
    images = [_bar(4.0, 4.0, 1.2, seed) for seed in range(8)]
    without = np.mean([_weaker_side(image, bars=False) for image in images])
    with_bars = np.mean([_weaker_side(image) for image in images])
    assert detect_image(images[0]).detection.parameters["bars"] is True  # a faint scene: the test runs
    assert without < 0.7
    assert with_bars > 0.75


def test_the_other_side_of_a_wider_bar_under_a_stronger_blur_is_looked_for_as_far_as_its_peak():
    # A bar 5 px wide at contrast 4 in noise 4 under a blur of 2 (and the preprocessing's 1.4): its sides'
    # gradient peaks stand about 6.5 px apart, beyond the 5 px the test once looked (DEFAULT_BAR_REACH 6:
    # the weaker side found on 0.89 of its length, mean of these 6 draws, one draw 0.50); now 0.99.
    sides = (93.0, 98.0)
    truth = np.array([[x, -0.5, x, 191.5] for x in sides])
    weaker = []
    for seed in range(6):
        found = detect_image(_bar(4.0, 4.0, 2.0, seed, sides=sides)).detection
        weaker.append(float(score_segments(found.endpoints, truth).truth_matched.min() / 192.0))
    assert min(weaker) > 0.9
    assert np.mean(weaker) > 0.97


def _side_positions(image: np.ndarray, **options) -> np.ndarray:
    """The x of the longest line near each side of the bar (left, right)."""
    found = detect_image(image, **options).detection.endpoints
    x = 0.5 * (found[:, 0] + found[:, 2])
    length = np.hypot(*(found[:, 2:] - found[:, :2]).T)
    vertical = np.abs(found[:, 2] - found[:, 0]) < 0.05 * length
    out = []
    for side in (LEFT, RIGHT):
        near = np.flatnonzero(vertical & (np.abs(x - side) < 2.5) & (np.sign(x - 95.5) == np.sign(side - 95.5)))
        out.append(x[near[np.argmax(length[near])]])
    return np.array(out)


def test_both_sides_of_a_bar_are_moved_back_onto_their_edges_by_the_measured_blur():
    # Blurred, the bar's two gradient peaks lie outside its edges (here the lines are 1.25 px out); the
    # blur is measured on the six isolated steps beside it. A bar narrower than the blur tells its width
    # only weakly (its peaks stand near +-sigma whatever the width), so the sides come back to within
    # about 0.3-0.5 px of their edges, its middle exactly.
    image = _bar(20.0, 1.0, 1.5, 0, steps=20.0)
    before = _side_positions(image, bars=False) - [LEFT, RIGHT]
    after = _side_positions(image, bars=True) - [LEFT, RIGHT]
    assert np.all(np.abs(before) > 1.0)
    assert np.all(np.abs(after) < 0.5)
    assert abs(after.sum()) < 0.1  # the middle


def test_the_peak_table_inverts_a_blurred_bar():
    # A bar of half-width 1.25 under sigma 1.8: its gradient peaks where the table says, read back as 1.25.
    peaks, widths = _bar_peaks()
    x = np.linspace(0.0, 10.0, 100001)
    g = np.exp(-0.5 * ((x - 1.25) / 1.8) ** 2) - np.exp(-0.5 * ((x + 1.25) / 1.8) ** 2)
    peak = x[np.argmax(g)]
    assert peak > 1.25 + 0.5
    assert abs(1.8 * np.interp(peak / 1.8, peaks, widths) - 1.25) < 0.02


def _rusty_bar(seed: int, contrast: float = 14.0, rust: float = 8.0) -> np.ndarray:
    """A bright bar 4 px wide (x = 94-98) under a rust of standard deviation ``rust`` at a scale of 3 px, with
    two isolated steps of 30 grey levels beside it that make the scene a clear one; blur 1.2, noise 2."""
    rng = np.random.default_rng(seed)
    left = np.arange(192.0) - 0.5
    row = 100.0 + contrast * np.clip(np.minimum(left + 1.0, 98.0) - np.maximum(left, 94.0), 0.0, 1.0)
    row[20:40] += 30.0
    row[140:160] += 30.0
    texture = cv2.GaussianBlur(rng.normal(0.0, 1.0, (192, 192)), (0, 0), 3.0)
    image = cv2.GaussianBlur(np.tile(row, (192, 1)) + rust * texture / texture.std(), (0, 0), 1.2)
    return np.clip(np.rint(image + rng.normal(0.0, 2.0, image.shape)), 0, 255).astype(np.uint8)


def test_on_a_clear_scene_the_side_a_rusty_bar_loses_is_found_too():
    # Contrast 14 under a rust of 8 (the clutter family's): a clear scene (no coarse pass), where the rust
    # breaks one side's regions. The clear scene's test (lines of CLEAR_MIN_LENGTH or more, their profile
    # from a few samples, no move) finds it beside the other: the weaker side on 0.59 of its length without
    # the test (mean of these 8 draws), 0.66 with it (0.52 before the ends' long walk ran on clear scenes).
    truth = np.array([[x, -0.5, x, 191.5] for x in (94.0, 98.0)])
    without, with_bars = [], []
    for seed in range(8):
        image = _rusty_bar(seed)
        found = detect_image(image).detection
        assert found.parameters["coarse"] is False and found.parameters["bars"] is True
        for out, options in ((without, {"bars": False}), (with_bars, {})):
            lines = detect_image(image, **options).detection.endpoints
            out.append(float(score_segments(lines, truth).truth_matched.min() / 192.0))
    assert np.mean(without) < 0.62
    assert np.mean(with_bars) > np.mean(without) + 0.05


def test_on_a_clear_scene_nothing_moves():
    # The clear bar of the test above (contrast 20 in noise 1, with its isolated steps): the clear scene's
    # test adds no move, so the sides stay where the regions put them; asked for (bars=True), they move.
    image = _bar(20.0, 1.0, 1.5, 0, steps=20.0)
    assert detect_image(image).detection.parameters["coarse"] is False
    np.testing.assert_array_equal(_side_positions(image), _side_positions(image, bars=False))
    assert np.all(np.abs(_side_positions(image, bars=True) - _side_positions(image)) > 0.5)


def test_added_sides_own_their_pixels_and_are_measured_like_every_line():
    image = _bar(4.0, 4.0, 1.2, 2)
    without = detect_image(image, bars=False).detection
    found = detect_image(image).detection
    assert len(found) > len(without)
    counts = np.bincount(found.labels.ravel(), minlength=len(found) + 1)[1:]
    np.testing.assert_array_equal(counts, found.attributes["n_pixels"])
    added = slice(len(without), len(found))
    for name in ("contrast", "steepness", "log10_nfa", "contrast_snr", "fit_rms"):
        assert np.all(np.isfinite(np.asarray(found.attributes[name], float)[added])), name

