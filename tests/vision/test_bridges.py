"""Pieces of one edge joined across their gap (hephaestos.vision.bridges)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from hephaestos.geometry.matching import score_segments
from hephaestos.simulation.families import family_scene
from hephaestos.vision.bridges import bridge_candidates, bridge_gaps
from hephaestos.vision.detector import detect_lines
from hephaestos.vision.gradient import compute_gradient
from hephaestos.vision.pipeline import detect_image
from hephaestos.vision.significance import z_one_in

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
    first, second, _, z = bridge_candidates(gradient, short, NOISE)
    assert list(first) == [0] and list(second) == [1] and z[0] > 10
    np.testing.assert_array_equal(bridge_gaps(gradient, short, NOISE, tests=TESTS), short)


def test_on_noise_fewer_than_one_candidate_per_image_passes_the_gap_test():
    # The a contrario count alone (no piece's significance asked): one test per line, the z at least one in that.
    passed = []
    for seed in range(4):
        rng = np.random.default_rng(seed)
        image = np.clip(np.rint(128.0 + rng.normal(0.0, 4.0, (512, 512))), 0, 255).astype(np.uint8)
        found = detect_image(image, bridges=False).detection
        *_, z = bridge_candidates(found.gradient, found.endpoints, found.noise.gradient)
        passed.append(int(np.sum(z >= z_one_in(len(found)))))
    assert np.mean(passed) < 1.0


def test_on_a_cluttered_scene_the_bridges_find_more_of_the_edges():
    # Rust of standard deviation 8 turns faint edges out of their sectors over stretches of 10-80 px.
    # The ends' walk off in both: it carries some of the same ends out (with it the gain here is 0.021).
    scene = family_scene("clutter", 1004)
    without = detect_image(scene.image, bridges=False, ends=False).detection
    with_bridges = detect_image(scene.image, ends=False).detection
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


def _partners_by_brute_force(endpoints: np.ndarray, max_angle_deg: float = 7.5, max_gap: float = 64.0) -> np.ndarray:
    """Each line's partner as the search over every pair defines it (-1: none).

    The candidates of line i: copy k of line j (its direction + (k - 1) 2 pi, the directions'
    layout three times over) within +-tol of i's direction; ahead of i's end by more than 0.5 px
    and at most max_gap, across both lines within 1.5 px or the angle; the least gap wins, and
    of equal gaps the last in the layout's order (copy, then rank of direction).
    """
    tol, slope = math.radians(max_angle_deg), math.tan(math.radians(max_angle_deg))
    d = endpoints[:, 2:] - endpoints[:, :2]
    length = np.hypot(d[:, 0], d[:, 1])
    unit = np.where(length[:, None] > 0, d / np.where(length > 0, length, 1.0)[:, None], 0.0)
    angle = np.arctan2(d[:, 1], d[:, 0])
    rank = np.empty(len(angle), np.int64)
    rank[np.argsort(angle, kind="stable")] = np.arange(len(angle))
    partner = np.full(len(endpoints), -1)
    shifted = angle[None, :] + (np.arange(3)[:, None] - 1) * 2.0 * math.pi  # (copy k, line j)
    key = np.arange(3)[:, None] * len(endpoints) + rank[None, :]
    for i in np.flatnonzero(length > 0):
        s = endpoints[:, :2] - endpoints[i, 2:]  # every line's start from i's end
        gap = s[:, 0] * unit[i, 0] + s[:, 1] * unit[i, 1]
        allowed = np.maximum(1.5, gap * slope)
        ok = (gap > 0.5) & (gap <= max_gap) & (length > 0) & (np.arange(len(endpoints)) != i)
        ok &= (np.abs(s[:, 1] * unit[i, 0] - s[:, 0] * unit[i, 1]) <= allowed)
        ok &= (np.abs(s[:, 1] * unit[:, 0] - s[:, 0] * unit[:, 1]) <= allowed)
        ok = ok[None, :] & (angle[i] - tol <= shifted) & (shifted <= angle[i] + tol)
        if ok.any():
            least = gap[ok.any(axis=0)].min()
            tied = ok & (gap == least)[None, :]
            partner[i] = np.argmax(np.where(tied, key, -1)) % len(endpoints)
    return partner


def _crafted_pieces() -> np.ndarray:
    """Pieces whose partners lie at the grid search's cell boundaries, the gap's and angle's limits, and the wrap at pi."""
    cell = math.hypot(64.0, 64.0 * math.tan(math.radians(7.5))) + 1.0  # the search's cell: the reach of a gap
    x0, y0 = 20.0, 30.0  # the least start: the cells' origin
    lines = [[x0, y0, x0 - 5.0, y0 - 5.0]]
    for c in range(1, 5):
        edge = x0 + c * cell  # a cell boundary in x, and in y
        for dx in (-1e-9, 0.0, 1e-9, -0.3, 0.7):
            # Horizontal, left to right: the next piece starts on the boundary (ends just before it).
            lines.append([edge - 40.0 + dx, y0 + 10.0 * c, edge - 3.0 + dx, y0 + 10.0 * c])
            lines.append([edge + dx, y0 + 10.0 * c + 0.2, edge + 30.0 + dx, y0 + 10.0 * c + 0.2])
            # Vertical, upward, and leftward (directions -pi/2 and +-pi) across the y and x boundaries.
            lines.append([x0 + 15.0 * c, edge + 35.0 + dx, x0 + 15.0 * c, edge + 60.0 * dx + 1.0])
            lines.append([x0 + 15.0 * c + 1.0, edge - 20.0 + dx, x0 + 15.0 * c + 1.0, edge - 50.0])
            lines.append([edge + 50.0, y0 + 200.0 + c, edge + 10.0 + dx, y0 + 200.0 + c + 1e-7])
            lines.append([edge + 9.0 + dx, y0 + 200.0 + c - 1e-7, edge - 30.0, y0 + 200.0 + c])
    # Diagonal chains with gaps of just under and over 64 px, and across offsets at the angle's limit.
    for g, across in ((63.9, 0.0), (64.1, 0.0), (20.0, 1.49), (20.0, 1.51), (40.0, 40.0 * math.tan(math.radians(7.4)))):
        u = np.array([math.cos(0.6), math.sin(0.6)])
        n = np.array([-u[1], u[0]])
        a = np.array([x0 + 300.0, y0 + 10.0 * g / 10]) + 3.0 * across * n
        b = a + 50.0 * u
        c = b + g * u + across * n
        lines += [[*a, *b], [*c, *(c + 30.0 * u)]]
    # Two pieces at one gap exactly, of different directions: the tie.
    lines += [[400.0, 400.0, 430.0, 400.0], [450.0, 400.0, 480.0, 400.5], [450.0, 400.0, 480.0, 399.5]]
    return np.array(lines)


def _pairs_at_the_box_edges() -> np.ndarray:
    """Pairs whose second piece starts at a far edge of the rectangle ahead, one cell from the first's end.

    The search looks in the cells under the box of the rectangle ahead of a line's end (0 .. 64 px
    along, up to 8.4 px across, 1 px wider); here each edge of that box lies within a few px of a
    cell boundary, with the partner on the far side of it.
    """
    cell = math.hypot(64.0, 64.0 * math.tan(math.radians(7.5))) + 1.0  # the search's cells (origin: the least start)
    lines = [[0.0, 0.0, -3.0, -3.0]]  # its start at (0, 0): the cells' origin
    for k in range(2, 9):  # every start at x, y >= 0
        c, o = k * cell, 2.5 * k * cell  # a cell boundary; another line of cells, away from the others
        down, right = np.array([0.0, 1.0]), np.array([1.0, 0.0])
        for end, unit, start in (
            ((c + 7.0, o), down, (c - 1.3, o + 63.5)),  # across to the left, 8.3 px at a gap of 63.5 px
            ((c - 7.0, o + 150.0), down, (c + 1.3, o + 213.5)),  # across to the right
            ((o, c + 7.0), right, (o + 63.5, c - 1.3)),  # across upward
            ((o + 150.0, c - 7.0), right, (o + 213.5, c + 1.3)),  # across downward
            ((c - 63.0, o + 300.0), right, (c + 0.9, o + 300.0)),  # ahead, a gap of 63.9 px
            ((c + 63.0, o + 320.0), -right, (c - 0.9, o + 320.0)),
            ((o + 340.0, c - 63.0), down, (o + 340.0, c + 0.9)),
            ((o + 360.0, c + 63.0), -down, (o + 360.0, c - 0.9)),
        ):
            end, start = np.array(end), np.array(start)
            lines += [[*(end - 20.0 * unit), *end], [*start, *(start + 10.0 * unit)]]
    return np.array(lines)


def test_the_grid_search_finds_the_partners_the_search_over_every_pair_finds():
    flat = compute_gradient(np.zeros((600, 600), np.float32))
    rng = np.random.default_rng(12)
    crafted = _crafted_pieces()
    chains = crafted[rng.permutation(len(crafted))]
    scattered = rng.uniform(0.0, 600.0, (300, 4))
    snapped = np.round(rng.uniform(0.0, 600.0, (300, 4)) / 8.0) * 8.0  # many exact directions, starts on a lattice
    # Pairs at the edges of the rectangle ahead: gaps up to 64 px, across up to the angle's allowance.
    end, turn = rng.uniform(20.0, 580.0, (150, 2)), rng.uniform(-math.pi, math.pi, 150)
    u = np.stack([np.cos(turn), np.sin(turn)], axis=1)
    n = np.stack([-u[:, 1], u[:, 0]], axis=1)
    gap = rng.uniform(0.6, 64.0, 150)
    across = rng.uniform(-0.999, 0.999, 150) * np.maximum(1.5, gap * math.tan(math.radians(7.5)))
    start = end + gap[:, None] * u + across[:, None] * n
    edges = np.concatenate([np.hstack([end - 20.0 * u, end]), np.hstack([start, start + 10.0 * u])])
    boxed = _pairs_at_the_box_edges()
    for endpoints in (crafted, chains, scattered, snapped, edges, boxed, np.concatenate([crafted, scattered, snapped])):
        for angle, gap in ((7.5, 64.0), (30.0, 20.0), (120.0, 64.0)):
            first, second, *_ = bridge_candidates(flat, endpoints, 1.0, max_angle_deg=angle, max_gap=gap)
            found = np.full(len(endpoints), -1)
            found[first] = second
            expected = _partners_by_brute_force(endpoints, angle, gap)
            np.testing.assert_array_equal(found, expected)
            if (endpoints is crafted or endpoints is edges) and angle == 7.5:
                assert np.sum(expected >= 0) > 40  # the crafted pieces do find partners
            if endpoints is boxed and angle == 7.5:
                np.testing.assert_array_equal(expected[1::2], np.arange(2, len(boxed), 2))  # each pair's own
