"""Tests of stretching, filtering and refusing images (seed 000, 6.4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hephaestos.vision.preprocess import (
    DEFAULT_SIGMA,
    ImageRefused,
    check_surveyable,
    gaussian_filter,
    gaussian_kernel,
    grey_range,
    median_filter,
    preprocess,
    stretch,
)


def _scene(low: float, high: float, shape=(64, 64), seed=0) -> np.ndarray:
    """Uniform random grey values between low and high."""
    return np.random.default_rng(seed).uniform(low, high, shape).astype(np.float32)


def test_stretch_linear_maps_a_narrow_range_onto_the_full_scale():
    grey = _scene(90, 130)
    out = stretch(grey, "linear")
    low, high = grey_range(out)
    assert low == pytest.approx(0.0, abs=0.05) and high == pytest.approx(255.0, abs=0.05)
    # Linear over the whole image: the 2 % outside the used range are not
    # clipped (clipping flattened dark faces), they lie a little beyond 0..255.
    slope, intercept = np.polyfit(grey.ravel(), out.ravel(), 1)
    np.testing.assert_allclose(out, slope * grey + intercept, atol=1e-3)
    assert out.min() < 0 and out.max() > 255
    assert out.min() > -10 and out.max() < 265


@pytest.mark.parametrize("low, high", [(0, 256), (100, 104), (0, 65536), (7, 8)])
def test_grey_range_of_whole_grey_levels_is_numpys_percentile(low, high):
    # Whole grey levels take the histogram path; its floats must be np.percentile's exactly.
    rng = np.random.default_rng(low)
    for trial in range(60):
        grey = rng.integers(low, high, rng.integers(1, 40, 2)).astype(np.float32)
        percentiles = (1.0, 99.0) if trial % 3 == 0 else tuple(sorted(rng.uniform(0, 100, 2)))
        expected = tuple(float(v) for v in np.percentile(grey, percentiles))
        assert grey_range(grey, percentiles) == expected


@pytest.mark.parametrize("grey", [np.array([[0.5, 3.0, 4.0]]), np.array([[-1.0, 2.0, 9.0]]), np.array([[1.0, 70000.0]])])
def test_grey_range_of_other_values_falls_back_to_numpy(grey):
    assert grey_range(grey, (10.0, 90.0)) == tuple(float(v) for v in np.percentile(grey.astype(np.float32), (10.0, 90.0)))


def test_stretch_leaves_a_broad_image_alone():
    grey = _scene(10, 240)
    assert grey_range(grey)[1] - grey_range(grey)[0] > 128
    np.testing.assert_array_equal(stretch(grey, "linear"), grey)
    np.testing.assert_array_equal(stretch(grey, "equalize"), grey)
    # ... unless told to stretch whatever the range.
    assert not np.array_equal(stretch(grey, "linear", min_range=math.inf), grey)


def test_stretch_constant_image_is_unchanged_and_bad_method_refused():
    flat = np.full((8, 8), 50, np.float32)
    np.testing.assert_array_equal(stretch(flat, "equalize", min_range=math.inf), flat)
    with pytest.raises(ValueError, match="unknown method 'log'"):
        stretch(flat, "log")
    with pytest.raises(ValueError, match="shape"):
        stretch(np.zeros((3, 3, 3)))


def test_equalisation_flattens_the_histogram():
    # A strongly skewed image: most pixels dark, a tail of bright ones.
    grey = (100 + 30 * np.random.default_rng(3).beta(1.2, 6.0, (128, 128))).astype(np.float32)
    before = np.histogram(grey, bins=8, range=(grey.min(), grey.max()))[0] / grey.size
    out = stretch(grey, "equalize")
    after = np.histogram(out, bins=8, range=(0, 255))[0] / out.size
    assert before.max() > 0.3
    np.testing.assert_allclose(after, 1 / 8, atol=0.01)
    # Equalisation is monotonic: grey order is kept.
    order = np.argsort(grey.ravel(), kind="stable")
    assert np.all(np.diff(out.ravel()[order]) >= -1e-4)
    assert out.min() == 0.0 and out.max() == pytest.approx(255.0)


def test_gaussian_kernel_is_normalised_with_the_documented_sigma():
    k = gaussian_kernel()
    assert k.shape == (7,) and k.sum() == pytest.approx(1.0)
    x = np.arange(-3, 4)
    np.testing.assert_allclose(k / k[3], np.exp(-0.5 * (x / DEFAULT_SIGMA) ** 2))
    with pytest.raises(ValueError, match="sigma"):
        gaussian_kernel(0.0)


def test_separable_gaussian_equals_the_2d_7x7_kernel():
    grey = _scene(0, 255, (40, 50), seed=4)
    k = gaussian_kernel(1.3)
    kernel2d = np.outer(k, k)
    # Direct 2-D convolution in numpy with the same mirrored border (reflect, no edge repeat).
    padded = np.pad(grey.astype(np.float64), 3, mode="reflect")
    direct = np.zeros(grey.shape)
    for dy in range(7):
        for dx in range(7):
            direct += kernel2d[dy, dx] * padded[dy : dy + 40, dx : dx + 50]
    np.testing.assert_allclose(gaussian_filter(grey, sigma=1.3), direct, atol=1e-3)


def test_gaussian_filter_reduces_noise():
    noise = np.random.default_rng(5).normal(100, 4, (128, 128)).astype(np.float32)
    assert gaussian_filter(noise).std() < 4 / 3


def test_median_removes_a_spike_and_keeps_a_step_edge():
    grey = np.full((9, 9), 50, np.float32)
    grey[:, 5:] = 80  # a step edge, wider than one pixel on each side
    spiked = grey.copy()
    spiked[2, 2] = 255
    out = median_filter(spiked)
    np.testing.assert_array_equal(out, grey)


def test_check_surveyable_accepts_a_normal_image():
    mean, low, high = check_surveyable(_scene(60, 160))
    assert 100 < mean < 120 and high - low > 90


def test_dark_image_is_refused_with_the_numbers_in_the_message():
    dark = _scene(2, 12)
    with pytest.raises(ImageRefused) as info:
        check_surveyable(dark)
    err = info.value
    assert err.reason == "dark"
    assert err.mean == pytest.approx(float(dark.mean()), abs=1e-4)
    message = str(err)
    assert f"mean grey {dark.mean():.1f}" in message
    assert f"used range {err.grey_range:.1f} grey levels" in message
    assert "more light" in message and "exposure" in message and "aperture" in message


def test_flat_and_bright_images_are_refused():
    with pytest.raises(ImageRefused, match=r"too flat.*used range 4\.\d grey levels.*needs >= 8") as info:
        check_surveyable(_scene(100, 105))
    assert info.value.reason == "flat"
    with pytest.raises(ImageRefused, match="too bright.*shorter exposure") as info:
        check_surveyable(_scene(245, 255))
    assert info.value.reason == "bright"
    # The limits are parameters.
    check_surveyable(_scene(2, 12), min_mean=5)


def test_preprocess_auto_stretches_narrow_images_then_filters():
    grey = _scene(90, 130)
    image, report = preprocess(grey)
    assert report.stretch == "auto" and report.stretched == "linear"
    assert report.filter == "gaussian" and report.sigma == DEFAULT_SIGMA
    assert report.grey_range == pytest.approx(grey_range(grey)[1] - grey_range(grey)[0])
    expected = gaussian_filter(stretch(grey, "linear"))
    np.testing.assert_allclose(image, expected, atol=1e-4)
    params = report.as_parameters()
    assert params["stretched"] == "linear" and params["filter"] == "gaussian"


def test_preprocess_choices():
    broad = _scene(10, 240)
    image, report = preprocess(broad, filter="none")
    assert report.stretched is None and report.sigma is None
    np.testing.assert_array_equal(image, broad)
    image, report = preprocess(broad, stretch="equalize", filter="median")
    assert report.stretched == "equalize" and report.filter == "median"
    np.testing.assert_allclose(image, median_filter(stretch(broad, "equalize", min_range=math.inf)), atol=1e-4)
    _, report = preprocess(_scene(90, 130), stretch="none")
    assert report.stretched is None
    with pytest.raises(ValueError, match="unknown filter 'box'"):
        preprocess(broad, filter="box")
    with pytest.raises(ValueError, match="unknown stretch 'gamma'"):
        preprocess(broad, stretch="gamma")


def test_preprocess_refuses_a_dark_image_unless_told_not_to_check():
    with pytest.raises(ImageRefused, match="too dark"):
        preprocess(_scene(2, 12))
    image, report = preprocess(_scene(2, 12), check=False)
    assert report.stretched == "linear" and image.shape == (64, 64)
