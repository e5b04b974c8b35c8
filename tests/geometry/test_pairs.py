"""Tests of the line-pair geometry of the rule engine (seed 000, 7.2)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from hephaestos.geometry.pairs import candidate_pairs, candidate_relations, pair_relations, segment_distance

# --------------------------------------------------------------------------
# helpers


def random_segments(n: int, seed: int, *, lengths=(5.0, 100.0), density: float = 3000 / 1024**2) -> np.ndarray:
    """Segments of uniform random length and direction, at the given density (lines per px^2)."""
    rng = np.random.default_rng(seed)
    side = math.sqrt(n / density)
    centre = rng.uniform(0, side, (n, 2))
    half = rng.uniform(*lengths, n) / 2
    theta = rng.uniform(0, np.pi, n)
    d = np.stack([np.cos(theta), np.sin(theta)], axis=1) * half[:, None]
    return np.concatenate([centre - d, centre + d], axis=1)


def integer_segments(n: int, seed: int, side: int = 60) -> np.ndarray:
    """Axis-parallel and diagonal segments on the integer grid: many distances land exactly on integers."""
    rng = np.random.default_rng(seed)
    start = rng.integers(0, side, (n, 2))
    step = np.array([[1, 0], [0, 1], [1, 1], [3, 4]])[rng.integers(0, 4, n)] * rng.integers(1, 6, (n, 1))
    return np.concatenate([start, start + step], axis=1).astype(np.float64)


def brute_force_pairs(segs: np.ndarray, radius: float) -> np.ndarray:
    """All ordered pairs within radius, by comparing every pair."""
    i, j = np.triu_indices(len(segs), 1)
    keep = segment_distance(segs[i], segs[j]) <= radius
    pairs = np.concatenate([np.stack([i[keep], j[keep]], 1), np.stack([j[keep], i[keep]], 1)])
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))].astype(np.int64)


def relations_of(a, b) -> dict[str, float]:
    rel = pair_relations(np.array([a, b], float), np.array([[0, 1]]))
    return {k: v[0].item() for k, v in rel.items()}


# --------------------------------------------------------------------------
# segment_distance


@pytest.mark.parametrize(
    "p, q, expected",
    [
        ([0, 0, 10, 0], [5, -5, 5, 5], 0.0),  # crossing
        ([0, 0, 10, 10], [0, 10, 10, 0], 0.0),  # crossing diagonals
        ([0, 0, 10, 0], [5, 0, 5, 5], 0.0),  # T junction: touching
        ([0, 0, 10, 0], [2, 3, 8, 3], 3.0),  # parallel, offset 3
        ([0, 0, 10, 0], [13, 0, 20, 0], 3.0),  # collinear, gap 3
        ([0, 0, 10, 0], [20, 0, 13, 0], 3.0),  # collinear gap, b reversed
        ([0, 0, 10, 0], [13, 4, 20, 4], 5.0),  # endpoint to endpoint, 3-4-5
        ([0, 0, 10, 0], [4, 2, 4, 7], 2.0),  # endpoint of b above the interior of a
        ([3, 4, 3, 4], [0, 0, 0, 0], 5.0),  # two points
        ([0, 0, 10, 0], [5, 2, 5, 2], 2.0),  # a point above a segment
        ([0, 0, 10, 0], [2, 0, 6, 0], 0.0),  # collinear and overlapping
    ],
)
def test_segment_distance_hand_computed(p, q, expected):
    assert segment_distance([p], [q]).tolist() == [expected]
    assert segment_distance([q], [p]).tolist() == [expected]


def test_segment_distance_matches_dense_sampling():
    rng = np.random.default_rng(7)
    p = rng.uniform(0, 50, (300, 4))
    q = rng.uniform(0, 50, (300, 4))
    exact = segment_distance(p, q)
    s = np.linspace(0, 1, 801)
    pts_p = p[:, None, :2] + s[None, :, None] * (p[:, None, 2:] - p[:, None, :2])
    pts_q = q[:, None, :2] + s[None, :, None] * (q[:, None, 2:] - q[:, None, :2])
    # Sampled distance from p's samples to the exact segment q, and vice versa: an upper bound
    # that comes within one sample spacing of the true minimum.
    sampled = np.minimum(
        segment_distance(np.concatenate([pts_p, pts_p], 2).reshape(-1, 4), np.repeat(q, 801, 0))
        .reshape(300, 801)
        .min(1),
        segment_distance(np.concatenate([pts_q, pts_q], 2).reshape(-1, 4), np.repeat(p, 801, 0))
        .reshape(300, 801)
        .min(1),
    )
    spacing = np.maximum(np.hypot(*(p[:, 2:] - p[:, :2]).T), np.hypot(*(q[:, 2:] - q[:, :2]).T)) / 800
    assert np.all(exact <= sampled + 1e-12)
    assert np.all(sampled - exact <= spacing + 1e-9)
    assert np.any(exact == 0.0) and np.any(exact > 0)


def test_segment_distance_bad_input():
    with pytest.raises(ValueError, match=r"p must have shape \(n, 4\)"):
        segment_distance([[0, 0, 1]], [[0, 0, 1, 1]])
    with pytest.raises(ValueError, match="same shape"):
        segment_distance([[0, 0, 1, 1]], [[0, 0, 1, 1], [1, 1, 2, 2]])
    with pytest.raises(ValueError, match=r"q\[1\] is not finite"):
        segment_distance([[0, 0, 1, 1]] * 2, [[0, 0, 1, 1], [np.nan, 0, 1, 1]])


# --------------------------------------------------------------------------
# pair_relations


@pytest.mark.parametrize("direction, expected", [(0, 0), (45, 45), (90, 90), (135, 45), (180, 0), (170, 10), (100, 80)])
def test_angle_is_acute_between_directions(direction, expected):
    t = math.radians(direction)
    b = [50, 50, 50 + 20 * math.cos(t), 50 + 20 * math.sin(t)]
    assert relations_of([0, 0, 10, 0], b)["angle"] == pytest.approx(expected, abs=1e-12)


def test_angle_exact_at_0_45_90():
    got = [relations_of([0, 0, 10, 0], b)["angle"] for b in ([0, 5, 7, 5], [0, 5, 7, 12], [3, 5, 3, 9], [9, 0, 2, 7])]
    assert got == [0.0, 45.0, 90.0, 45.0]


@pytest.mark.parametrize(
    "b, overlap",
    [
        ([5, 3, 15, 3], 5.0),  # half of b over a
        ([15, 3, 5, 3], 5.0),  # the same, b reversed
        ([-5, 1, 15, 1], 10.0),  # b longer than a on both sides: a's length of b
        ([2, 1, 8, 1], 6.0),  # b within a
        ([12, 0, 20, 0], 0.0),  # beyond a's end
        ([10, 0, 20, 0], 0.0),  # touching a's end: a single point
        ([0, 0, 20, 20], 10 * math.sqrt(2)),  # diagonal: the half whose projection falls on a
        ([5, 1, 5, 9], 8.0),  # perpendicular, foot on a: all of b
        ([15, 1, 15, 9], 0.0),  # perpendicular, foot beyond a
    ],
)
def test_overlap_is_length_of_b_over_a(b, overlap):
    assert relations_of([0, 0, 10, 0], b)["overlap"] == pytest.approx(overlap, abs=1e-12)


def test_overlap_is_not_symmetric():
    a, b = [0, 0, 10, 0], [5, 0, 5, 8]
    assert (relations_of(a, b)["overlap"], relations_of(b, a)["overlap"]) == (8.0, 10.0)
    a, b = [0, 0, 10, 0], [0, 5, 20, 25]
    assert relations_of(a, b)["overlap"] == pytest.approx(10 * math.sqrt(2), abs=1e-12)
    assert relations_of(b, a)["overlap"] == pytest.approx(5.0, abs=1e-12)


def test_parallel_offset_is_distance_of_b_midpoint_from_a_line():
    assert relations_of([0, 0, 10, 0], [20, 4, 30, 6])["parallel_offset"] == 5.0
    assert relations_of([0, 0, 10, 0], [20, -4, 30, -6])["parallel_offset"] == 5.0
    diagonal = relations_of([0, 0, 10, 10], [-5, 10, 5, 10])
    assert diagonal["parallel_offset"] == pytest.approx(10 / math.sqrt(2), abs=1e-12)
    # a's infinite line, not the segment: far along the line the offset stays.
    assert relations_of([0, 0, 1, 0], [1000, 3, 1010, 3])["parallel_offset"] == 3.0


def test_endpoint_distance_and_nearest_ends():
    rel = relations_of([0, 0, 10, 0], [13, 4, 30, 4])
    assert (rel["endpoint_distance"], rel["near_a"], rel["near_b"]) == (5.0, 1, 0)
    rel = relations_of([0, 0, 10, 0], [30, 4, 13, 4])
    assert (rel["endpoint_distance"], rel["near_a"], rel["near_b"]) == (5.0, 1, 1)
    rel = relations_of([10, 0, 0, 0], [-3, -4, -20, -4])
    assert (rel["endpoint_distance"], rel["near_a"], rel["near_b"]) == (5.0, 1, 0)
    # Crossing lines: distance 0, endpoint distance is still between endpoints.
    rel = relations_of([0, 0, 10, 0], [5, -5, 5, 5])
    assert rel["distance"] == 0.0
    assert rel["endpoint_distance"] == pytest.approx(math.hypot(5, 5))


def test_pair_relations_many_pairs_match_single_pairs():
    segs = random_segments(60, 3, density=0.01)
    pairs = candidate_pairs(segs, 20.0)
    rel = pair_relations(segs, pairs)
    assert set(rel) == {"distance", "endpoint_distance", "angle", "overlap", "parallel_offset", "near_a", "near_b"}
    assert all(v.shape == (len(pairs),) for v in rel.values())
    for k in range(0, len(pairs), 17):
        one = relations_of(segs[pairs[k, 0]], segs[pairs[k, 1]])
        assert {name: rel[name][k].item() for name in rel} == one
    assert np.all((rel["angle"] >= 0) & (rel["angle"] <= 90))
    assert np.all(rel["distance"] <= rel["endpoint_distance"])


def test_pair_relations_no_pairs():
    rel = pair_relations(np.zeros((0, 4)), [])
    assert all(v.shape == (0,) for v in rel.values()) and len(rel) == 7


def test_pair_relations_bad_input():
    segs = np.zeros((3, 4))
    with pytest.raises(ValueError, match="pairs must be a"):
        pair_relations(segs, np.array([0, 1]))
    with pytest.raises(ValueError, match="outside 0..2"):
        pair_relations(segs, np.array([[0, 3]]))


# --------------------------------------------------------------------------
# candidate_pairs


@pytest.mark.parametrize("radius", [0.0, 2.5, 10.0, 37.5])
@pytest.mark.parametrize("seed", [1, 2])
def test_candidate_pairs_equal_brute_force_random(radius, seed):
    segs = random_segments(700, seed, density=0.004)
    got = candidate_pairs(segs, radius)
    assert got.dtype == np.int64 and got.shape[1] == 2
    assert np.array_equal(got, brute_force_pairs(segs, radius))


@pytest.mark.parametrize("radius", [0.0, 1.0, 3.0, 5.0])
def test_candidate_pairs_equal_brute_force_on_exact_boundaries(radius):
    # Integer geometry: many pairs lie at exactly the radius and must be included.
    segs = integer_segments(500, int(radius * 10))
    got = candidate_pairs(segs, radius)
    assert np.array_equal(got, brute_force_pairs(segs, radius))
    d = segment_distance(segs[got[:, 0]], segs[got[:, 1]])
    assert np.any(d == radius)


def test_candidate_pairs_boundary_distance_equal_to_radius_is_included():
    segs = np.array([[0, 0, 10, 0], [0, 15, 10, 15], [13, 19, 20, 19]], float) + 1000.25
    # Pair (0, 1) is 15 apart; (1, 2) is 5 apart endpoint to endpoint (3-4-5).
    assert candidate_pairs(segs, 15.0).tolist() == [[0, 1], [1, 0], [1, 2], [2, 1]]
    assert candidate_pairs(segs, 5.0).tolist() == [[1, 2], [2, 1]]
    assert candidate_pairs(segs, np.nextafter(5.0, 0)).tolist() == []


def test_candidate_pairs_long_and_degenerate_segments():
    segs = random_segments(300, 5, density=0.002)
    long = np.array([[0, 0, 400, 390], [10, 300, 390, 5], [0, 200, 400, 200]], float)
    points = np.repeat(segs[:20, :2], 2, axis=0).reshape(20, 4)  # zero-length segments
    segs = np.concatenate([segs, long, points])
    for radius in (0.0, 8.0, 30.0):
        assert np.array_equal(candidate_pairs(segs, radius), brute_force_pairs(segs, radius))


def test_candidate_pairs_small_and_bad_input():
    assert candidate_pairs(np.zeros((0, 4)), 5.0).shape == (0, 2)
    assert candidate_pairs([], 5.0).shape == (0, 2)
    assert candidate_pairs([[0, 0, 1, 1]], 5.0).shape == (0, 2)
    assert candidate_pairs([[0, 0, 1, 1], [0, 0, 1, 1]], 0.0).tolist() == [[0, 1], [1, 0]]
    with pytest.raises(ValueError, match="radius must be a finite number >= 0"):
        candidate_pairs([[0, 0, 1, 1]], -1.0)
    with pytest.raises(ValueError, match="radius must be a finite number >= 0"):
        candidate_pairs([[0, 0, 1, 1]], float("nan"))
    with pytest.raises(ValueError, match=r"segments\[1\] is not finite"):
        candidate_pairs([[0, 0, 1, 1], [0, np.inf, 1, 1]], 1.0)


def test_candidate_pairs_30000_segments_fast():
    segs = random_segments(30_000, 11)
    candidate_pairs(segs[:2000], 20.0)  # warm up
    start = time.perf_counter()
    pairs = candidate_pairs(segs, 20.0)
    elapsed = time.perf_counter() - start
    assert elapsed < 3.0, f"{elapsed:.2f} s for 30,000 segments"
    # A sample of the result checked against brute force of its rows.
    for i in (0, 12_345, 29_999):
        d = segment_distance(np.repeat(segs[i : i + 1], len(segs), 0), segs)
        want = np.flatnonzero(d <= 20.0)
        assert np.array_equal(pairs[pairs[:, 0] == i, 1], want[want != i])


@pytest.mark.parametrize("n", [300, 3000])  # the sweep finds the pairs of the first, the grid those of the second
def test_candidate_relations_equal_the_pairs_and_their_relations_measured_apart(n):
    segs = random_segments(n, 7)
    pairs, relations = candidate_relations(segs, 20.0)
    assert np.array_equal(pairs, candidate_pairs(segs, 20.0)) and np.array_equal(pairs, brute_force_pairs(segs, 20.0))
    measured = pair_relations(segs, pairs)
    assert relations.keys() == measured.keys()
    for name in measured:  # the search's own distances, to the bit
        assert np.array_equal(relations[name], measured[name]), name
