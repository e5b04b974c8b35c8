"""The a-contrario significance of lines: binomial tails, hand-counted rectangles, and the model on pure noise."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from hephaestos.vision.attributes import measure_attributes
from hephaestos.vision.gradient import Gradient, compute_gradient
from hephaestos.vision.pipeline import detect_image
from hephaestos.vision.significance import line_significance, log10_binomial_tail, log10_tests, z_one_in


def _exact_log10_tail(n: int, k: int, p: Fraction) -> float:
    """log10 P(X >= k), X ~ Binomial(n, p), from an exact rational sum."""
    if k <= 0:
        return 0.0
    if k > n:
        return -math.inf
    tail = sum(math.comb(n, i) * p**i * (1 - p) ** (n - i) for i in range(k, n + 1))
    return math.log10(tail.numerator) - math.log10(tail.denominator)


@pytest.mark.parametrize("p", [Fraction(1, 8), Fraction(1, 4), Fraction(1, 2), Fraction(1, 16)])
def test_binomial_tail_matches_exact_rational_sums(p):
    pairs = [(n, k) for n in range(0, 80, 3) for k in range(-1, n + 2)]
    n, k = np.array(pairs).T
    got = log10_binomial_tail(n, k, float(p))
    want = np.array([_exact_log10_tail(int(a), int(b), p) for a, b in pairs])
    finite = np.isfinite(want)
    assert np.array_equal(np.isinf(got), ~finite) and np.all(got[~finite] < 0)
    assert np.max(np.abs(got[finite] - want[finite]) / np.maximum(1.0, np.abs(want[finite]))) < 1e-12


def test_binomial_tail_of_large_counts_neither_under_nor_overflows():
    n = np.array([100_000, 100_000, 100_000, 100_000])
    k = np.array([1, 12_500, 50_000, 100_000])
    got = log10_binomial_tail(n, k, 0.125)
    assert np.all(np.isfinite(got))
    assert got[0] == pytest.approx(0.0, abs=1e-9)  # at least one success: certain
    assert -0.32 < got[1] < -0.28  # k at the mean: about one half
    assert got[3] == pytest.approx(100_000 * math.log10(0.125), rel=1e-12)  # all of them: p^n
    with pytest.raises(ValueError, match="p must lie"):
        log10_binomial_tail(n, k, 1.0)


def _axis_gradient(width: int, height: int, orientation: np.ndarray, magnitude: np.ndarray) -> Gradient:
    theta = np.deg2rad(orientation)
    gx, gy = -magnitude * np.cos(theta), -magnitude * np.sin(theta)  # orientation points along (-gx, -gy)
    as32 = lambda a: np.ascontiguousarray(a, np.float32)  # noqa: E731
    return Gradient(as32(gx), as32(gy), as32(magnitude), as32(orientation))


@pytest.mark.parametrize("tests", [2, 37, 1000, 10**6, 10**12])
def test_z_one_in_is_where_tests_times_the_gaussian_tail_crosses_one(tests):
    z = z_one_in(tests)

    def expected(at):
        return tests * 0.5 * math.erfc(at / math.sqrt(2.0))

    assert expected(z) < 1.0 <= expected(z - 1e-9)
    # 1000 tests: the normal quantile 0.999 (3.090232...).
    assert z_one_in(1000) == pytest.approx(3.0902323, abs=1e-7)


def test_hand_counted_rectangle_of_ten_samples_eight_aligned():
    # A line along y = 4 from x = 2.5 to 12.5, walking +x: its darker side is
    # on the right, +y, so its normal toward the darker side points at 90
    # degrees. One pixel row wide, spacing 1: the samples are the pixels
    # x = 3..12 of row 4.
    width, height = 16, 9
    orientation = np.zeros((height, width))
    magnitude = np.ones((height, width))
    orientation[4, 3:13] = 90.0
    orientation[4, 5] = 110.0  # 20 degrees off: within 22.5, aligned
    orientation[4, 7] = 115.0  # 25 degrees off: not aligned
    magnitude[4, 9] = 0.0  # no gradient: never aligned
    orientation[4, 11] = 270.0  # the other polarity: not aligned
    gradient = _axis_gradient(width, height, orientation, magnitude)
    out = line_significance(gradient, np.array([[2.5, 4.0, 12.5, 4.0]]), np.array([[-0.5, 0.5]]), spacing=1.0)
    assert (int(out["nfa_samples"][0]), int(out["nfa_aligned"][0])) == (10, 7)
    want = 2.5 * math.log10(width * height) + _exact_log10_tail(10, 7, Fraction(1, 8))
    assert out["log10_nfa"][0] == pytest.approx(want, rel=1e-12)
    # Walked the other way, the darker side is on the left: only the reversed pixel agrees.
    back = line_significance(gradient, np.array([[12.5, 4.0, 2.5, 4.0]]), np.array([[-0.5, 0.5]]), spacing=1.0)
    assert (int(back["nfa_samples"][0]), int(back["nfa_aligned"][0])) == (10, 1)
    # Four sectors: the tolerance is 45 degrees, and the pixel 25 degrees off agrees too.
    wide = line_significance(gradient, np.array([[2.5, 4.0, 12.5, 4.0]]), np.array([[-0.5, 0.5]]), spacing=1.0,
                             n_sectors=4)
    assert int(wide["nfa_aligned"][0]) == 8
    assert wide["log10_nfa"][0] == pytest.approx(
        2.5 * math.log10(width * height) + _exact_log10_tail(10, 8, Fraction(1, 4)), rel=1e-12)


def _aligned_by_branches(orientation: float, magnitude: float, normal: float, tolerance: float) -> bool:
    """The agreement test as first written: the turn wrapped into [-180, 180] by branches."""
    turn = orientation - normal
    if turn > 180.0:
        turn -= 360.0
    elif turn < -180.0:
        turn += 360.0
    return abs(turn) <= tolerance and magnitude > 0


@pytest.mark.parametrize("normal", [90.0, 0.0])
def test_aligned_samples_agree_with_the_wrapped_turn_at_every_boundary(normal):
    # A one-pixel rectangle on each pixel of a row of chosen orientations, so
    # that each count is one pixel's agreement: a line walking toward +x has
    # its darker side (the normal) at 90 degrees, one walking toward -y at 0,
    # where the turn wraps around the circle.
    tolerance = 22.5
    turns = (0.0, 22.5, -22.5, 22.500002, -22.500002, 180.0, -180.0, 179.9, 202.5, -202.5, 337.5, -337.5, 359.99997)
    orientation = np.array([(normal + d) % 360.0 for d in turns] + [0.0, 359.99997], np.float32)
    n = orientation.size
    for magnitude in (np.ones(n, np.float32), np.r_[np.zeros(3), np.ones(n - 5), np.zeros(2)].astype(np.float32)):
        g = Gradient(np.zeros((1, n), np.float32), np.zeros((1, n), np.float32), magnitude[None, :],
                     orientation[None, :])
        for k in range(n):
            line = [k - 0.5, 0.0, k + 0.5, 0.0] if normal == 90.0 else [k, 0.5, k, -0.5]
            out = line_significance(g, np.array([line]), np.array([[-0.5, 0.5]]), spacing=1.0)
            want = _aligned_by_branches(float(orientation[k]), float(magnitude[k]), normal, tolerance)
            assert int(out["nfa_samples"][0]) == 1 and int(out["nfa_aligned"][0]) == int(want), (k, orientation[k])


def test_samples_outside_the_image_are_not_counted_and_spacing_sets_the_grid():
    gradient = _axis_gradient(16, 9, np.full((9, 16), 90.0), np.ones((9, 16)))
    inside = line_significance(gradient, np.array([[-4.5, 4.0, 11.5, 4.0]]), np.array([[-1.5, 1.5]]), spacing=1.0)
    assert int(inside["nfa_samples"][0]) == 12 * 3  # 16 columns x 3 rows, of which x = -4..-1 are outside
    coarse = line_significance(gradient, np.array([[0.5, 4.0, 12.5, 4.0]]), np.array([[-1.5, 1.5]]), spacing=2.0)
    assert int(coarse["nfa_samples"][0]) == 6 * 2  # 12 px x 3 px in cells of about 2 px: 6 x 2 (3 / 2 rounds up)
    assert int(coarse["nfa_aligned"][0]) == 12


def test_measure_attributes_rectangle_is_the_segment_times_the_region_width():
    # A region of 3 rows x 10 columns along a horizontal step (darker above);
    # the line walks -x so that the darker side is on its right.
    grey = np.zeros((12, 20), np.float32)
    grey[6:] = 10.0
    labels = np.zeros(grey.shape, np.int32)
    labels[4:7, 5:15] = 1
    gradient = compute_gradient(grey)
    out = measure_attributes(grey, gradient, labels, np.array([[14.5, 5.0, 4.5, 5.0]]), nfa_spacing=1.0)
    assert out["region_width"][0] == pytest.approx(3.0)
    assert int(out["nfa_samples"][0]) == 10 * 3
    # Rows 5 and 6 hold the step's gradient (toward the darker side, up: 270 degrees); row 4 is flat.
    assert int(out["nfa_aligned"][0]) == 20
    assert out["log10_nfa"][0] == pytest.approx(log10_tests(20, 12) + _exact_log10_tail(30, 20, Fraction(1, 8)))


def test_a_step_of_contrast_10_at_noise_4_is_highly_significant():
    rng = np.random.default_rng(7)
    image = np.full((512, 512), 120.0)
    image[:, 256:] += 10.0
    image = np.clip(np.rint(image + rng.normal(0.0, 4.0, image.shape)), 0, 255).astype(np.uint8)
    detection = detect_image(image).detection
    lengths = np.hypot(*(detection.endpoints[:, 2:] - detection.endpoints[:, :2]).T)
    edge = int(np.argmax(lengths))
    assert lengths[edge] > 500 and abs(detection.endpoints[edge, 0] - 255.5) < 1
    nfa = detection.attributes["log10_nfa"]
    assert nfa[edge] < -100
    # Everything else is noise, and none of it is significant.
    assert np.all(np.delete(nfa, edge) > 0)


def _noise_image(seed: int, sigma: float = 4.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.clip(np.rint(128.0 + rng.normal(0.0, sigma, (512, 512))), 0, 255).astype(np.uint8)


def test_pure_noise_gives_fewer_than_one_significant_line_per_image():
    # The a-contrario promise: on images of the background model, fewer than
    # one false alarm per image on average. Default preprocessing, sigma 4.
    counts, lines = [], []
    for seed in range(6):
        nfa = detect_image(_noise_image(100 + seed)).detection.attributes["log10_nfa"]
        counts.append(int(np.count_nonzero(nfa < 0)))
        lines.append(nfa.size)
    assert min(lines) > 500  # the detector does find noise lines: they are just not significant
    assert np.mean(counts) < 1.0


@pytest.mark.parametrize(
    "options", [dict(filter="none"), dict(filter="median"), dict(preprocess_options=dict(sigma=2.0))],
    ids=["no filter", "median", "gaussian 2"],
)
def test_pure_noise_stays_insignificant_when_the_preprocessing_changes(options):
    # detect_image scales the sample spacing with the smoothing (noise.sample_spacing).
    counts = [int(np.count_nonzero(detect_image(_noise_image(200 + seed), **options)
                                   .detection.attributes["log10_nfa"] < 0)) for seed in range(3)]
    assert np.mean(counts) < 1.0


def test_bad_spacing_and_sectors_are_refused_with_their_names():
    from hephaestos.vision.detector import detect_lines

    gradient = _axis_gradient(16, 9, np.full((9, 16), 90.0), np.ones((9, 16)))
    with pytest.raises(ValueError, match="nfa_spacing must be a number > 0"):
        detect_lines(np.zeros((16, 16), np.float32), nfa_spacing=0.0)
    with pytest.raises(ValueError, match="spacing must be > 0"):
        line_significance(gradient, np.array([[0.5, 4.0, 12.5, 4.0]]), np.array([[-0.5, 0.5]]), spacing=-1.0)
    with pytest.raises(ValueError, match="n_sectors must be an integer from 2 to 63"):
        line_significance(gradient, np.array([[0.5, 4.0, 12.5, 4.0]]), np.array([[-0.5, 0.5]]), n_sectors=1)
