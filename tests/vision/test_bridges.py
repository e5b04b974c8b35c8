"""Pieces of one edge joined across their gap (hephaestos.vision.bridges)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hephaestos.geometry.matching import score_segments
from hephaestos.simulation.families import family_scene
from hephaestos.vision.bridges import bridge_candidates, bridge_gaps
from hephaestos.vision.detector import detect_lines
from hephaestos.vision.gradient import compute_gradient
from hephaestos.vision.pipeline import detect_image

EDGE_X = 79.5  # a vertical step between columns 79 and 80, darker on the left
# Walking down (+y) the darker side (-x) is on the right: a line's orientation in the detector's convention.
TOP, BOTTOM = np.array([EDGE_X, 10.0, EDGE_X, 60.0]), np.array([EDGE_X, 90.0, EDGE_X, 150.0])
NOISE = 0.5  # the gradient noise the tests state (the images are noiseless)
TESTS = 800  # the a contrario count's tests: about the lines of a 512x512 scene


def _gradient(bright: np.ndarray, ramp: float = 0.0):
    grey = 100.0 + 12.0 * bright.astype(np.float64)
    y = np.arange(bright.shape[0], dtype=np.float64)[:, None]
    grey = grey + ramp * np.clip((y - 60.0) / 30.0, 0.0, 1.0)  # a smooth ramp along the edge over the gap
    return compute_gradient(cv2.GaussianBlur(grey, (0, 0), 2.0).astype(np.float32))


def _step(shape=(160, 160)) -> np.ndarray:
    return np.broadcast_to(np.arange(shape[1]) >= 80, shape)


def test_two_pieces_of_one_edge_are_carried_halfway_across_their_gap():
    out = bridge_gaps(_gradient(_step()), np.stack([TOP, BOTTOM]), NOISE, tests=TESTS)
    np.testing.assert_allclose(out[0], [EDGE_X, 10.0, EDGE_X, 75.0])
    np.testing.assert_allclose(out[1], [EDGE_X, 75.0, EDGE_X, 150.0])


def test_a_gradient_along_the_edge_does_not_stop_the_bridge():
    # A ramp of 36 grey levels over the gap's 30 px: 1.2 grey levels per px along the edge against its
    # 2.4 across, which turns the gradient 27 degrees, out of the edge's sector (22.5): regions break there.
    gradient = _gradient(_step(), ramp=36.0)
    in_gap = gradient.orientation[75, 78:82]
    assert np.all(np.abs(((in_gap - gradient.orientation[30, 78:82]) + 180) % 360 - 180) > 22.5)
    out = bridge_gaps(gradient, np.stack([TOP, BOTTOM]), NOISE, tests=TESTS)
    assert out[0, 3] == 75.0 and out[1, 1] == 75.0


def test_no_bridge_where_the_edge_stops_or_the_pieces_do_not_line_up():
    gap = np.array(_step())
    gap[60:90] = False  # no edge between the pieces
    pieces = np.stack([TOP, BOTTOM])
    np.testing.assert_array_equal(bridge_gaps(_gradient(gap), pieces, NOISE, tests=TESTS), pieces)
    gradient = _gradient(_step())
    reversed_bottom = np.stack([TOP, BOTTOM[[2, 3, 0, 1]]])  # the other polarity
    beside = np.stack([TOP, BOTTOM + [4.0, 0.0, 4.0, 0.0]])  # 4 px across: another edge
    far = np.stack([TOP, BOTTOM + [0.0, 70.0, 0.0, 70.0]])  # beyond the largest gap
    for lines in (reversed_bottom, beside, far):
        np.testing.assert_array_equal(bridge_gaps(gradient, lines, NOISE, tests=TESTS), lines)
    assert bridge_gaps(gradient, np.zeros((0, 4)), NOISE).shape == (0, 4)


def test_a_bridge_needs_a_significant_piece():
    # Both pieces 6 px long on a faint edge: the gap stands out, neither piece does by itself.
    short = np.stack([[EDGE_X, 54.0, EDGE_X, 60.0], [EDGE_X, 90.0, EDGE_X, 96.0]])
    gradient = _gradient(_step())
    first, second, _, z, _ = bridge_candidates(gradient, short, NOISE)
    assert list(first) == [0] and list(second) == [1] and z[0] > 10
    np.testing.assert_array_equal(bridge_gaps(gradient, short, NOISE, tests=TESTS), short)


def test_on_noise_fewer_than_one_candidate_per_image_passes_the_gap_test():
    # The a contrario count alone (no piece's significance asked): one test per line, times the tail, below 1.
    passed = []
    for seed in range(4):
        rng = np.random.default_rng(seed)
        image = np.clip(np.rint(128.0 + rng.normal(0.0, 4.0, (512, 512))), 0, 255).astype(np.uint8)
        found = detect_image(image, bridges=False).detection
        *_, tail = bridge_candidates(found.gradient, found.endpoints, found.noise.gradient)
        passed.append(int(np.sum(len(found) * tail < 1.0)))
    assert np.mean(passed) < 1.0


def test_on_a_cluttered_scene_the_bridges_find_more_of_the_edges():
    # Rust of standard deviation 8 turns faint edges out of their sectors over stretches of 10-80 px.
    scene = family_scene("clutter", 1004)
    without = detect_image(scene.image, bridges=False).detection
    with_bridges = detect_image(scene.image).detection
    assert with_bridges.parameters["bridges"] is True and without.parameters["bridges"] is False
    before = score_segments(without.endpoints, scene.truth_segments)
    after = score_segments(with_bridges.endpoints, scene.truth_segments)
    assert after.recall > before.recall + 0.03
    assert after.precision > before.precision


@pytest.mark.parametrize("step", ["bridges", "bars"])
def test_asking_for_a_step_that_needs_the_noise_without_it_is_an_error(step):
    # Before, the step was skipped silently and the parameters still said True.
    with pytest.raises(ValueError, match=f"{step}=True needs the image's noise level"):
        detect_lines(np.full((32, 32), 100.0, np.float32), **{step: True})
