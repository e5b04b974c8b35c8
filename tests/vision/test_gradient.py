"""Tests of the compiled gradient pass and the median of the magnitude (seed 000, 6.5)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hephaestos.vision.gradient import Gradient, compute_gradient, gradient_at, magnitude_median, magnitude_rank


def _textured(shape: tuple[int, int], seed: int = 0) -> np.ndarray:
    """A blurred noisy image with non-integer grey values (so the sums round)."""
    rng = np.random.default_rng(seed)
    image = rng.normal(100.0, 20.0, shape).astype(np.float32)
    return cv2.GaussianBlur(image, (7, 7), 1.4) * np.float32(1.37)


@pytest.mark.parametrize("shape", [(3, 3), (3, 17), (40, 33), (128, 96)])
def test_gradient_has_the_bits_of_opencv_sobel_and_numpy_magnitude(shape):
    grey = _textured(shape)
    g = compute_gradient(grey)
    sobel = dict(ksize=3, scale=1.0 / 8.0, borderType=cv2.BORDER_REFLECT_101)
    np.testing.assert_array_equal(g.gx, cv2.Sobel(grey, cv2.CV_32F, 1, 0, **sobel))
    np.testing.assert_array_equal(g.gy, cv2.Sobel(grey, cv2.CV_32F, 0, 1, **sobel))
    np.testing.assert_array_equal(g.magnitude, np.sqrt(g.gx * g.gx + g.gy * g.gy))


def test_orientation_points_to_the_darker_side_within_a_hundredth_of_a_degree():
    g = compute_gradient(_textured((64, 64), seed=1))
    exact = np.degrees(np.arctan2(-g.gy.astype(np.float64), -g.gx.astype(np.float64))) % 360.0
    diff = np.abs((g.orientation - exact + 180.0) % 360.0 - 180.0)
    moving = g.magnitude > 0  # the corners of a reflected border have no gradient (orientation 0)
    assert moving.sum() > 0.99 * moving.size and diff[moving].max() < 0.01
    assert (g.orientation[~moving] == 0.0).all()
    assert g.orientation.min() >= 0.0 and g.orientation.max() < 360.0


def test_orientation_just_below_360_wraps_to_0_not_360():
    # A gradient pointing (darker side) a hair below +x: angle just under 360.
    grey = np.tile(np.array([0.0, 1.0, 2.0], np.float32) * 1e3, (3, 1))[::-1, ::-1].copy()
    grey[0] += 1e-4
    g = compute_gradient(grey)
    assert (g.orientation < 360.0).all() and (g.orientation >= 0.0).all()


@pytest.mark.parametrize("shape", [(4, 4), (5, 7), (9, 4), (13, 13), (17, 30), (512, 512)])
@pytest.mark.parametrize("kind", ["continuous", "ties"])
def test_magnitude_median_equals_numpy_median_of_the_subsample(shape, kind):
    rng = np.random.default_rng(shape[0] * 100 + shape[1])
    if kind == "ties":
        magnitude = rng.choice(np.array([0.0, 1.0, 2.5, 3.0], np.float32), size=shape)
    else:
        magnitude = (rng.random(shape, np.float32) * 10.0) ** 2
    g = Gradient(magnitude, magnitude, magnitude, magnitude)
    assert magnitude_median(g) == float(np.median(magnitude[::4, ::4]))


@pytest.mark.parametrize("shape", [(4, 4), (9, 4), (17, 30), (512, 512)])
@pytest.mark.parametrize("kind", ["continuous", "ties", "zeros"])
def test_magnitude_rank_equals_numpy_partition_of_the_subsample(shape, kind):
    rng = np.random.default_rng(shape[0] * 100 + shape[1])
    if kind == "ties":
        magnitude = rng.choice(np.array([0.0, 1.0, 2.5, 3.0], np.float32), size=shape)
    elif kind == "zeros":
        magnitude = np.zeros(shape, np.float32)
    else:
        magnitude = (rng.random(shape, np.float32) * 10.0) ** 2
    g = Gradient(magnitude, magnitude, magnitude, magnitude)
    sample = magnitude[::4, ::4].ravel()
    for fraction in (0.0, 0.3, 0.5, 0.99, 1.0):
        rank = int(fraction * (sample.size - 1))
        assert magnitude_rank(g, fraction) == float(np.partition(sample, rank)[rank])


def test_magnitude_median_of_an_image_with_nan_is_nan():
    magnitude = np.ones((8, 8), np.float32)
    magnitude[4, 4] = np.nan
    assert np.isnan(magnitude_median(Gradient(magnitude, magnitude, magnitude, magnitude)))


@pytest.mark.parametrize("shape", [(3, 3), (5, 17), (64, 48)])
def test_gradient_at_pixels_has_the_bits_of_the_whole_image_pass(shape):
    grey = _textured(shape, seed=3)
    g = compute_gradient(grey)
    rows, cols = np.nonzero(np.random.default_rng(4).random(shape) < 0.4)
    rows, cols = np.r_[rows, 0, shape[0] - 1, 0], np.r_[cols, 0, shape[1] - 1, shape[1] - 1]  # and the corners
    values = gradient_at(grey, cols.astype(float), rows.astype(float))
    for got, image in zip(values, (grey, g.gx, g.gy, g.magnitude)):
        np.testing.assert_array_equal(got, image[rows, cols])
