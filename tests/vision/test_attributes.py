"""Tests of the line attributes of seed 000, 6.7 (`hephaestos.vision.attributes`).

The small cases build the gradient by hand, so each expected value can be
worked out on paper; the comments give the arithmetic. The straightness
cases use rendered edges and the project's `compute_gradient`.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from hephaestos.models import LineAttributes
from hephaestos.vision.attributes import ATTRIBUTE_NAMES, measure_attributes, measure_region_pixels
from hephaestos.vision.gradient import Gradient, compute_gradient
from hephaestos.vision.regions import ActivePixels


def gradient_from(orientation_deg: np.ndarray, magnitude: np.ndarray) -> Gradient:
    """A consistent Gradient from orientation (toward the darker side) and magnitude."""
    theta = np.radians(orientation_deg.astype(np.float64))
    gx = (-magnitude * np.cos(theta)).astype(np.float32)  # (gx, gy) points to the brighter side
    gy = (-magnitude * np.sin(theta)).astype(np.float32)
    return Gradient(gx, gy, magnitude.astype(np.float32), (orientation_deg % 360).astype(np.float32))


def horizontal_edge() -> tuple[np.ndarray, Gradient, np.ndarray, np.ndarray]:
    """Rows 0-2 grey 10, rows 3-5 grey 30; region 1 = rows 2-3, columns 1-6.

    The gradient points to the darker side (up, 270 degrees); its magnitude
    is 8 in row 2 and 12 in row 3. The line runs from (1, 2.5) to (6, 2.5):
    walking right, the left side is up.
    """
    grey = np.full((6, 8), 10.0, np.float32)
    grey[3:] = 30.0
    labels = np.zeros((6, 8), np.int32)
    labels[2:4, 1:7] = 1
    magnitude = np.zeros((6, 8))
    magnitude[2, 1:7], magnitude[3, 1:7] = 8.0, 12.0
    gradient = gradient_from(np.full((6, 8), 270.0), magnitude)
    return grey, gradient, labels, np.array([[1.0, 2.5, 6.0, 2.5]])


def test_returns_every_attribute_named_as_the_model_fields():
    out = measure_attributes(*horizontal_edge())
    assert set(out) == set(ATTRIBUTE_NAMES)
    assert set(ATTRIBUTE_NAMES) <= set(LineAttributes.model_fields)
    assert all(len(out[name]) == 1 for name in ATTRIBUTE_NAMES)


def test_grey_mean_and_variance_of_the_region():
    out = measure_attributes(*horizontal_edge())
    # Six pixels of 10 and six of 30: mean 20, every deviation is 10, variance 100.
    assert out["grey_mean"][0] == pytest.approx(20.0)
    assert out["grey_variance"][0] == pytest.approx(100.0)


def test_grey_left_and_right_and_contrast_of_a_horizontal_line():
    out = measure_attributes(*horizontal_edge())
    # Region rows 2 and 3 lie at s = +0.5 and -0.5 from y = 2.5 (s > 0 on the
    # left, which is up when walking right). Left samples at s = 0.5 + 1 = 1.5,
    # i.e. y = 1 (grey 10); right samples at s = -1.5, y = 4 (grey 30).
    assert out["grey_left"][0] == pytest.approx(10.0)
    assert out["grey_right"][0] == pytest.approx(30.0)
    assert out["contrast"][0] == pytest.approx(20.0)


def test_left_is_plus_x_when_walking_down():
    # Columns 0-3 grey 40, columns 4-7 grey 20; region columns 3-4, rows 1-5;
    # line from (3.5, 1) to (3.5, 5). Walking down (+y) the left hand is +x:
    # left samples at x = 3.5 + 0.5 + 1 = 5 (grey 20), right at x = 2 (grey 40).
    grey = np.full((7, 8), 40.0, np.float32)
    grey[:, 4:] = 20.0
    labels = np.zeros((7, 8), np.int32)
    labels[1:6, 3:5] = 1
    gradient = gradient_from(np.zeros((7, 8)), np.where(labels > 0, 5.0, 0.0))
    out = measure_attributes(grey, gradient, labels, np.array([[3.5, 1.0, 3.5, 5.0]]))
    assert out["grey_left"][0] == pytest.approx(20.0)
    assert out["grey_right"][0] == pytest.approx(40.0)
    reverse = measure_attributes(grey, gradient, labels, np.array([[3.5, 5.0, 3.5, 1.0]]))
    assert reverse["grey_left"][0] == pytest.approx(40.0)
    assert reverse["grey_right"][0] == pytest.approx(20.0)


def test_side_samples_of_a_diagonal_line_are_bilinear():
    # grey = 2x + 3y (bilinear interpolation reproduces it exactly). Region:
    # the diagonal pixels (3,3)..(7,7), all at s = 0 from the line (3,3)-(7,7).
    # Left normal (dy, -dx) = (1, -1)/sqrt 2; the samples at s = +1 are evenly
    # spread along the line, so their mean sits at (5, 5) + (1, -1)/sqrt 2:
    # 2x + 3y = 25 - 1/sqrt 2. On the right, 25 + 1/sqrt 2.
    y, x = np.mgrid[:11, :11]
    grey = (2.0 * x + 3.0 * y).astype(np.float32)
    labels = np.zeros((11, 11), np.int32)
    labels[np.arange(3, 8), np.arange(3, 8)] = 1
    gradient = gradient_from(np.full((11, 11), 225.0), np.where(labels > 0, 1.0, 0.0))
    out = measure_attributes(grey, gradient, labels, np.array([[3.0, 3.0, 7.0, 7.0]]))
    assert out["grey_left"][0] == pytest.approx(25.0 - 1 / math.sqrt(2), abs=1e-4)
    assert out["grey_right"][0] == pytest.approx(25.0 + 1 / math.sqrt(2), abs=1e-4)


def test_orientation_is_the_magnitude_weighted_circular_mean():
    # Three pixels at 0 degrees with magnitude 1 and one at 90 degrees with
    # magnitude 3: the resultant is (3, 3), so the mean is 45 degrees (the
    # unweighted mean of the four would be atan2(1, 3) = 18.4 degrees).
    orientation = np.zeros((3, 6))
    magnitude = np.zeros((3, 6))
    orientation[1, 1:5] = [0.0, 0.0, 0.0, 90.0]
    magnitude[1, 1:5] = [1.0, 1.0, 1.0, 3.0]
    labels = np.zeros((3, 6), np.int32)
    labels[1, 1:5] = 1
    grey = np.zeros((3, 6), np.float32)
    out = measure_attributes(grey, gradient_from(orientation, magnitude), labels, np.array([[1.0, 1.0, 4.0, 1.0]]))
    assert out["orientation"][0] == pytest.approx(45.0)


def test_orientation_mean_wraps_around_zero_degrees():
    # 10 and 350 degrees with equal weight average to 0 (not 180).
    orientation = np.zeros((4, 4))
    orientation[1, 1], orientation[2, 1] = 10.0, 350.0
    labels = np.zeros((4, 4), np.int32)
    labels[1:3, 1] = 1
    out = measure_attributes(
        np.zeros((4, 4), np.float32),
        gradient_from(orientation, np.where(labels > 0, 2.0, 0.0)),
        labels,
        np.array([[1.0, 1.0, 1.0, 2.0]]),
    )
    wrapped = (out["orientation"][0] + 180.0) % 360.0 - 180.0
    assert wrapped == pytest.approx(0.0, abs=1e-4)  # float32 gradient components
    assert 0.0 <= out["orientation"][0] < 360.0


def test_steepness_is_the_gradient_across_the_line():
    grey, gradient, labels, endpoints = horizontal_edge()
    out = measure_attributes(grey, gradient, labels, endpoints)
    # The gradient is perpendicular to the line: |g . n| is 8 in row 2 and 12
    # in row 3, six pixels each, mean 10.
    assert out["steepness"][0] == pytest.approx(10.0)
    # Turn every gradient by 60 degrees off the normal: |g . n| = |g| cos 60.
    turned = gradient_from(np.full(grey.shape, 270.0 + 60.0), gradient.magnitude)
    assert measure_attributes(grey, turned, labels, endpoints)["steepness"][0] == pytest.approx(5.0, abs=1e-5)


def test_pixel_count_length_width_and_moments_of_a_horizontal_region():
    out = measure_attributes(*horizontal_edge())
    # 2 rows x 6 columns; along the line x spans 1..6 (5 + 1 px), across y
    # spans 2..3 (1 + 1 px).
    assert out["n_pixels"][0] == 12
    assert out["region_length"][0] == pytest.approx(6.0)
    assert out["region_width"][0] == pytest.approx(2.0)
    # sum x = 2 (1+...+6) = 42; sum y = 6*2 + 6*3 = 30; sum x^2 = 2 * 91;
    # sum xy = 21*2 + 21*3 = 105; sum y^2 = 6*4 + 6*9 = 78.
    np.testing.assert_allclose(out["moments"][0], [12, 42, 30, 182, 105, 78])


def test_length_and_width_of_a_diagonal_region():
    # Pixels (0,0),(1,1),(2,2),(3,3) on the line (0,0)-(3,3), plus (1,0).
    # Along d = (1,1)/sqrt 2 the centres span 0..3 sqrt 2; across, (1,0) lies
    # at s = (1,0).(1,-1)/sqrt 2 = 1/sqrt 2 and the others at 0.
    labels = np.zeros((5, 5), np.int32)
    labels[[0, 1, 2, 3, 0], [0, 1, 2, 3, 1]] = 1
    gradient = gradient_from(np.full((5, 5), 45.0), np.ones((5, 5)))
    out = measure_attributes(np.zeros((5, 5), np.float32), gradient, labels, np.array([[0.0, 0.0, 3.0, 3.0]]))
    assert out["region_length"][0] == pytest.approx(3 * math.sqrt(2) + 1, abs=1e-5)
    assert out["region_width"][0] == pytest.approx(1 / math.sqrt(2) + 1, abs=1e-5)


def test_neighbours_are_8_connected_sorted_and_symmetric():
    # 1 touches 2 only at a corner; 2 touches 3 side by side; 4 is alone.
    labels = np.array(
        [
            [1, 1, 0, 0, 0, 0, 0],
            [1, 1, 0, 0, 0, 0, 0],
            [0, 0, 2, 2, 3, 0, 0],
            [0, 0, 2, 2, 3, 0, 4],
        ],
        np.int32,
    )
    grey = np.zeros(labels.shape, np.float32)
    gradient = gradient_from(np.zeros(labels.shape), np.ones(labels.shape))
    endpoints = np.array([[0, 0, 1, 1], [2, 2, 3, 3], [4, 2, 4, 3], [6, 3, 6, 3]], float)
    out = measure_attributes(grey, gradient, labels, endpoints)
    assert [a.tolist() for a in out["neighbours"]] == [[2], [1, 3], [2], []]


def test_neighbours_do_not_wrap_across_rows():
    # Region 1 ends a row, region 2 starts the next: in the flattened image
    # they are adjacent, in the image they are not.
    labels = np.zeros((4, 5), np.int32)
    labels[1, 3:] = 1
    labels[2, :2] = 2
    grey = np.zeros(labels.shape, np.float32)
    gradient = gradient_from(np.zeros(labels.shape), np.ones(labels.shape))
    out = measure_attributes(grey, gradient, labels, np.array([[3, 1, 4, 1], [0, 2, 1, 2]], float))
    assert [a.tolist() for a in out["neighbours"]] == [[], []]


def profile_case(orientations: list[float], magnitudes: list[float]) -> dict:
    """A one-row region from (0, 2) to (len - 1, 2) with the given per-pixel gradient."""
    width = len(orientations)
    orientation = np.zeros((5, width))
    magnitude = np.zeros((5, width))
    orientation[2], magnitude[2] = orientations, magnitudes
    labels = np.zeros((5, width), np.int32)
    labels[2] = 1
    return measure_attributes(
        np.zeros((5, width), np.float32),
        gradient_from(orientation, magnitude),
        labels,
        np.array([[0.0, 2.0, width - 1.0, 2.0]]),
        mos_pieces=2,
        mos_confidence=0.0,
    )


def test_mos_is_the_largest_deviation_of_the_orientation_profile():
    # 8 pixels, 2 pieces of 4 px: pieces at 80 and 100 degrees, mean 90, both
    # deviate by 10 degrees.
    out = profile_case([80.0] * 4 + [100.0] * 4, [1.0] * 8)
    assert out["mos"][0] == pytest.approx(10.0)
    assert not out["straight"][0]  # 10 > max_mos = 7.5


def test_mos_threshold_is_a_parameter():
    orientations, magnitudes = [80.0] * 4 + [100.0] * 4, [1.0] * 8
    labels = np.zeros((5, 8), np.int32)
    labels[2] = 1
    orientation = np.zeros((5, 8))
    orientation[2] = orientations
    magnitude = np.zeros((5, 8))
    magnitude[2] = magnitudes
    args = (np.zeros((5, 8), np.float32), gradient_from(orientation, magnitude), labels, np.array([[0, 2, 7, 2.0]]))
    assert measure_attributes(*args, mos_pieces=2, mos_confidence=0.0, max_mos=12.0)["straight"][0]
    assert not measure_attributes(*args, mos_pieces=2, mos_confidence=0.0, max_mos=9.0)["straight"][0]


def test_mos_profile_pieces_are_magnitude_weighted():
    # Piece 1 (x = 0..3): 90 degrees; piece 2 (x = 4..7): three pixels at 90
    # with magnitude 1 and one at 150 with magnitude 3. Piece 2's resultant:
    # (3 cos 150, 3 + 3 sin 150) = (-2.598, 4.5), 120 degrees. The region's:
    # (-2.598, 8.5), 106.996 degrees. Deviations: piece 1 106.996 - 90 =
    # 16.996, piece 2 120 - 106.996 = 13.004; the MOS is the larger. (Without
    # weights piece 2 would be at 105 and the region at 97.5.)
    out = profile_case([90.0] * 7 + [150.0], [1.0] * 7 + [3.0])
    region = math.degrees(math.atan2(8.5, 3 * math.cos(math.radians(150))))
    assert out["orientation"][0] == pytest.approx(region, abs=1e-4)
    assert out["mos"][0] == pytest.approx(region - 90.0, abs=1e-4)


def test_mos_confidence_keeps_noisy_pieces_straight():
    # The same step as above, but each piece's orientations scatter by +-30
    # degrees: the pooled within-piece resultant per unit weight is
    # R = cos 30, so s = sqrt(-2 ln cos 30) = 30.8 degrees, and a piece of 4
    # equal weights has a standard error of s / 2 = 15.4 degrees. A deviation
    # of 10 is then no evidence of a bend.
    orientations = [50.0, 110.0] * 2 + [70.0, 130.0] * 2
    noisy = profile_case(orientations, [1.0] * 8)
    assert noisy["mos"][0] == pytest.approx(10.0)
    labels = np.zeros((5, 8), np.int32)
    labels[2] = 1
    orientation = np.zeros((5, 8))
    orientation[2] = orientations
    args = (np.zeros((5, 8), np.float32), gradient_from(orientation, labels * 1.0), labels, np.array([[0, 2, 7, 2.0]]))
    assert measure_attributes(*args, mos_pieces=2, mos_confidence=2.0)["straight"][0]
    assert not measure_attributes(*args, mos_pieces=2, mos_confidence=0.0)["straight"][0]


# --------------------------------------------------------------------------- rendered edges


def render(bright: np.ndarray, contrast: float, *, noise: float = 4.0, seed: int = 0) -> np.ndarray:
    """Grey 100 + contrast on ``bright``, blurred (sigma 1.2), noisy, then the 7x7 Gaussian of 6.4."""
    image = cv2.GaussianBlur(100.0 + contrast * bright.astype(np.float32), (0, 0), 1.2)
    image += np.random.default_rng(seed).normal(0.0, noise, image.shape).astype(np.float32)
    return cv2.GaussianBlur(image, (7, 7), 0)


def band(distance: np.ndarray, half_width: float = 3.0) -> np.ndarray:
    """Labels: region 1 where |distance| <= half_width."""
    return (np.abs(distance) <= half_width).astype(np.int32)


def principal_line(labels: np.ndarray) -> np.ndarray:
    """The principal axis of region 1, from its lowest to its highest projection."""
    ys, xs = np.nonzero(labels == 1)
    centre = np.array([xs.mean(), ys.mean()])
    pts = np.stack([xs, ys], 1) - centre
    u = np.linalg.eigh(pts.T @ pts)[1][:, -1]
    t = pts @ u
    return np.concatenate([centre + t.min() * u, centre + t.max() * u])[None, :]


SIZE = 96
YY, XX = np.mgrid[:SIZE, :SIZE].astype(np.float64)


@pytest.mark.parametrize("direction", [0.0, 30.0, 45.0, 100.0])
def test_clean_straight_edge_is_straight(direction):
    t = math.radians(direction)
    distance = -(XX - 48) * math.sin(t) + (YY - 48) * math.cos(t)
    grey = render(distance > 0, 10.0, seed=int(direction))
    labels = band(distance)
    labels[:4], labels[-4:], labels[:, :4], labels[:, -4:] = 0, 0, 0, 0
    out = measure_attributes(grey, compute_gradient(grey), labels, principal_line(labels))
    assert out["straight"][0]
    assert out["mos"][0] < 5.0
    # The region covers the blurred ramp (total blur sigma about 1.9 px), so
    # the sides, sampled 4 px from the edge, see nearly the full step of 10.
    assert out["contrast"][0] == pytest.approx(10.0, abs=1.0)
    # The brighter side (distance > 0) lies along +n with n = (-sin t, cos t):
    # it is the left side when the left normal (dy, -dx) agrees with n.
    x1, y1, x2, y2 = principal_line(labels)[0]
    left_normal = np.array([y2 - y1, -(x2 - x1)])
    brighter_left = left_normal @ [-math.sin(t), math.cos(t)] > 0
    assert (out["grey_left"][0] > out["grey_right"][0]) == brighter_left
    # The orientation points to the darker side, -n.
    turn = (out["orientation"][0] - math.degrees(math.atan2(-math.cos(t), math.sin(t))) + 180) % 360 - 180
    assert abs(turn) < 3.0


def test_curved_edge_is_not_straight():
    # A disk of radius 40 centred below the image: the band around its rim
    # turns by about 90 degrees across the region.
    radius, cx, cy = 40.0, 48.0, 80.0
    distance = np.hypot(XX - cx, YY - cy) - radius
    grey = render(distance < 0, 15.0)
    labels = band(distance) * (YY < cy - 12)
    out = measure_attributes(grey, compute_gradient(grey), labels.astype(np.int32), principal_line(labels))
    assert not out["straight"][0]
    assert out["mos"][0] > 20.0


def test_region_holding_two_lines_is_not_straight():
    # Two edges meeting at the centre, at 0 and 30 degrees (the region a
    # sector image would merge: both orientations in one 45 degree sector).
    t2 = math.radians(30.0)
    d1 = YY - 48
    d2 = -(XX - 48) * math.sin(t2) + (YY - 48) * math.cos(t2)
    distance = np.where(XX < 48, d1, d2)
    grey = render(distance > 0, 15.0)
    labels = band(distance)
    labels[:, :6], labels[:, -6:] = 0, 0
    out = measure_attributes(grey, compute_gradient(grey), labels, principal_line(labels))
    assert not out["straight"][0]
    assert out["mos"][0] > 10.0


# --------------------------------------------------------------------------- robustness


def assert_all_finite(out: dict) -> None:
    for name in ATTRIBUTE_NAMES:
        if name != "neighbours":
            assert np.all(np.isfinite(np.asarray(out[name], dtype=float))), name


def test_small_regions_and_a_degenerate_line_give_finite_values():
    labels = np.zeros((6, 6), np.int32)
    labels[2, 2] = 1  # one pixel, zero-length line
    labels[4, 1:3] = 2  # two pixels
    grey = np.arange(36, dtype=np.float32).reshape(6, 6)
    gradient = compute_gradient(grey)
    endpoints = np.array([[2.0, 2.0, 2.0, 2.0], [1.0, 4.0, 2.0, 4.0]])
    out = measure_attributes(grey, gradient, labels, endpoints)
    assert_all_finite(out)
    assert out["n_pixels"].tolist() == [1, 2]
    assert out["region_length"][0] == pytest.approx(1.0)
    assert out["mos"][0] == 0.0 and out["straight"][0]


def test_region_on_the_image_border_gives_finite_values():
    # Region in the top row, line along it: its left (upper) side samples lie
    # outside the image, so they are clamped into row 0 (grey 5).
    grey = np.full((4, 6), 9.0, np.float32)
    grey[0] = 5.0
    labels = np.zeros((4, 6), np.int32)
    labels[0] = 1
    labels[:, 5] = 2  # and one down the right border
    labels[0, 5] = 1
    gradient = compute_gradient(grey)
    out = measure_attributes(grey, gradient, labels, np.array([[0.0, 0.0, 5.0, 0.0], [5.0, 1.0, 5.0, 3.0]]))
    assert_all_finite(out)
    assert out["grey_left"][0] == pytest.approx(5.0)
    assert out["grey_right"][0] == pytest.approx(9.0)


def test_region_without_gradient_takes_its_orientation_from_the_sides():
    # Zero gradient everywhere: the orientation is the line's normal toward
    # the darker side. Line (1, 2.5) -> (6, 2.5): the darker side (grey 10)
    # is its left, up, at 270 degrees.
    grey, gradient, labels, endpoints = horizontal_edge()
    zero = np.zeros_like(grey)
    out = measure_attributes(grey, Gradient(zero, zero, zero, zero), labels, endpoints)
    assert out["orientation"][0] == pytest.approx(270.0)
    assert_all_finite(out)


def test_no_lines_gives_empty_columns():
    grey, gradient, labels, _ = horizontal_edge()
    out = measure_attributes(grey, gradient, np.zeros_like(labels), np.zeros((0, 4)))
    assert all(len(out[name]) == 0 for name in ATTRIBUTE_NAMES)
    assert out["moments"].shape == (0, 6)


# --------------------------------------------------------------------------- errors


def test_label_without_endpoints_row_is_refused():
    grey, gradient, labels, endpoints = horizontal_edge()
    labels[0, 0] = 2
    with pytest.raises(ValueError, match=r"labels: ids must lie in 0\.\.1"):
        measure_attributes(grey, gradient, labels, endpoints)


def test_line_without_pixels_is_refused():
    grey, gradient, labels, endpoints = horizontal_edge()
    with pytest.raises(ValueError, match="line ids 2 have no pixels"):
        measure_attributes(grey, gradient, labels, np.vstack([endpoints, endpoints]))


def test_shape_mismatch_and_bad_endpoints_are_refused():
    grey, gradient, labels, endpoints = horizontal_edge()
    with pytest.raises(ValueError, match="labels: shape"):
        measure_attributes(grey, gradient, labels[:-1], endpoints)
    with pytest.raises(ValueError, match=r"endpoints: expected shape \(n, 4\)"):
        measure_attributes(grey, gradient, labels, endpoints[:, :3])
    with pytest.raises(ValueError, match=r"row 0 \(line 1\) is not finite"):
        measure_attributes(grey, gradient, labels, np.array([[1.0, np.nan, 6.0, 2.5]]))


def test_a_row_of_the_columns_is_a_valid_line_attributes_model():
    out = measure_attributes(*horizontal_edge())
    row = {
        name: (value[0].tolist() if isinstance(value[0], np.ndarray) else np.asarray(value[0]).item())
        for name, value in out.items()
    }
    attributes = LineAttributes.model_validate(row)
    assert attributes.n_pixels == 12 and attributes.straight is True
    assert attributes.moments == [12, 42, 30, 182, 105, 78] and attributes.neighbours == []


def test_more_than_65535_regions_are_measured_correctly():
    # 70,000 one- and two-pixel regions in shuffled order (ids beyond 16 bits):
    # each pixel's sums must reach its own region. Region k's moments give back where
    # its pixels are; the four pixels of the last row form region 1.
    h, w = 281, 250
    rng = np.random.default_rng(3)
    ids = rng.permutation(np.arange(2, 70_001))
    labels = np.zeros((h, w), np.int32)
    labels.ravel()[: ids.size] = ids
    labels[-1, :4] = 1
    ys, xs = np.divmod(np.arange(ids.size), w)
    endpoints = np.zeros((70_000, 4))
    endpoints[ids - 1] = np.stack([xs, ys, xs + 1.0, ys], axis=1)
    endpoints[0] = [0, h - 1, 3, h - 1]
    grey = np.zeros((h, w), np.float32)
    gradient = gradient_from(np.full((h, w), 90.0), np.ones((h, w)))
    out = measure_attributes(grey, gradient, labels, endpoints)
    assert out["n_pixels"][0] == 4 and (out["n_pixels"][1:] == 1).all()
    np.testing.assert_array_equal(out["moments"][ids - 1, 1], xs)
    np.testing.assert_array_equal(out["moments"][ids - 1, 2], ys)
    assert out["region_length"][0] == pytest.approx(4.0)
    # The pixel right of the first pixel of the grid is its neighbour.
    assert ids[1] in out["neighbours"][ids[0] - 1]


def test_measure_region_pixels_equals_measure_attributes_and_leaves_out_region_0():
    # Two edges of the straightness scenes, with a third region given as 0
    # (a dropped half): the pixel-list entry gives the label image's columns.
    distance = (XX - SIZE / 2) * math.cos(math.radians(20.0)) + (YY - SIZE / 2) * math.sin(math.radians(20.0))
    grey = render(distance > 0, 12.0)
    gradient = compute_gradient(grey)
    labels = band(distance, 2.0)
    labels[(distance > 2.0) & (distance <= 4.0) & (YY > 10)] = 2  # touches region 1
    labels[np.abs(distance + 25.0) <= 1.0] = 3
    endpoints = np.vstack([principal_line(labels), principal_line(np.where(labels == 2, 1, 0))])
    two = np.where(labels == 3, 0, labels).astype(np.int32)
    expected = measure_attributes(grey, gradient, two, endpoints)
    pixels = ActivePixels.of(labels)
    pixel_labels = np.take(two, pixels.index).astype(np.int32)
    values = tuple(np.ravel(a).take(pixels.index) for a in (grey, gradient.gx, gradient.gy, gradient.magnitude))
    for given in (None, values):
        got = measure_region_pixels(grey, gradient, pixels, pixel_labels, two, endpoints, pixel_values=given)
        assert set(got) == set(expected)
        for name in ATTRIBUTE_NAMES:
            if name == "neighbours":
                assert [a.tolist() for a in got[name]] == [a.tolist() for a in expected[name]] == [[2], [1]]
            else:
                np.testing.assert_array_equal(got[name], expected[name], err_msg=name)
