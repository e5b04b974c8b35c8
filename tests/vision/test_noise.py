"""The noise level: Immerkaer's estimate on scenes with edges, the gradient's noise gain, the detector's units."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hephaestos.vision.gradient import compute_gradient
from hephaestos.vision.noise import (
    NoiseLevel,
    _absolute_responses,
    estimate_noise,
    gradient_noise_gain,
    measure_noise,
    sample_spacing,
)
from hephaestos.vision.pipeline import detect_image
from hephaestos.vision.preprocess import gaussian_filter, median_filter, preprocess


@pytest.mark.parametrize("sigma", [2.0, 3.0, 4.0, 6.0, 8.0])
def test_estimate_is_within_10_percent_on_noise_plus_edges(synthetic_scene, sigma):
    # Ship-part scenes: hundreds of edges of contrast 6-25, rust texture, spots, a ramp, blur 1.2, 8-bit.
    for seed in (0, 1):
        scene = synthetic_scene(seed=seed, noise=sigma)
        assert estimate_noise(scene.image) == pytest.approx(sigma, rel=0.10)


def test_estimate_holds_under_heavy_clutter(synthetic_scene):
    scene = synthetic_scene(seed=2, noise=4.0, rust=8.0, spots=60)
    assert estimate_noise(scene.image) == pytest.approx(4.0, rel=0.10)


def test_whole_number_images_are_not_read_in_steps_of_whole_responses():
    # The responses of an 8-bit image are whole numbers; a plain median of them
    # would move in steps of 1/6 grey level here (12 % of sigma 1.5).
    rng = np.random.default_rng(3)
    smooth = 100.0 + np.add.outer(np.linspace(0, 40, 400), np.linspace(0, 20, 400))
    for sigma in (1.4, 1.5, 1.6, 1.7):
        noisy = smooth + rng.normal(0.0, sigma, smooth.shape)
        rounded = np.rint(noisy).astype(np.uint8)
        # Rounding adds its own noise, of variance 1/12.
        assert estimate_noise(rounded) == pytest.approx(math.hypot(sigma, 1 / math.sqrt(12)), rel=0.03)
        assert estimate_noise(noisy) == pytest.approx(sigma, rel=0.03)


def test_estimate_refuses_what_is_not_an_image():
    with pytest.raises(ValueError, match="at least 3x3"):
        estimate_noise(np.zeros((2, 10)))
    with pytest.raises(ValueError, match="at least 3x3"):
        estimate_noise(np.zeros(10))


@pytest.mark.parametrize("filter, sigma", [("none", None), ("gaussian", 1.4), ("gaussian", 2.0), ("median", None)])
def test_gradient_noise_gain_is_the_std_of_the_detectors_gradient_on_white_noise(filter, sigma):
    noise = np.random.default_rng(11).normal(0.0, 3.0, (600, 600)).astype(np.float32)
    smoothed = {"none": lambda a: a, "gaussian": lambda a: gaussian_filter(a, sigma=sigma or 1.0),
                "median": median_filter}[filter](noise)
    gradient = compute_gradient(smoothed)
    inner = (slice(4, -4), slice(4, -4))
    measured = math.sqrt(0.5 * (np.var(gradient.gx[inner]) + np.var(gradient.gy[inner])))
    assert 3.0 * gradient_noise_gain(filter, sigma) == pytest.approx(measured, rel=0.02)


def test_gradient_noise_gain_refuses_unknown_filters():
    with pytest.raises(ValueError, match="unknown filter"):
        gradient_noise_gain("box")
    with pytest.raises(ValueError, match="sigma > 0"):
        gradient_noise_gain("gaussian", None)


def test_sample_spacing_grows_with_the_smoothing():
    assert sample_spacing("gaussian", 1.4) == 2.0
    assert sample_spacing("none") == 1.0
    assert sample_spacing("gaussian", 1.0) < 2.0 < sample_spacing("gaussian", 2.0)


def test_measure_noise_is_in_the_units_of_the_stretched_image(synthetic_scene):
    # Default scenes use a narrow grey range: preprocessing stretches them linearly.
    scene = synthetic_scene(seed=0)
    raw = scene.image.astype(np.float32)
    _, report = preprocess(raw)
    assert report.stretched == "linear"
    gain = 255.0 / (report.grey_high - report.grey_low)
    level = measure_noise(raw, report)
    assert level.sigma == pytest.approx(gain * estimate_noise(raw), rel=1e-12)
    assert level.sigma / gain == pytest.approx(4.0, rel=0.10)
    assert level.gradient == pytest.approx(level.sigma * gradient_noise_gain("gaussian", 1.4), rel=1e-12)
    _, plain = preprocess(raw, stretch="none", filter="none")
    assert measure_noise(raw, plain).gradient == pytest.approx(level.sigma / gain * gradient_noise_gain("none"))
    _, equalised = preprocess(raw, stretch="equalize")
    assert 0 < measure_noise(raw, equalised).sigma < 255


def test_a_noise_free_image_gets_the_rounding_noise_of_8_bits():
    image = np.zeros((64, 64), np.float32)
    image[:, 32:] = 200.0
    _, report = preprocess(image, stretch="none")
    assert measure_noise(image, report).sigma == pytest.approx(1 / math.sqrt(12))


@pytest.mark.parametrize("sigma, gradient", [(0.0, 1.0), (1.0, -1.0), (math.nan, 1.0), (1.0, math.inf)])
def test_noise_level_is_positive_and_finite(sigma, gradient):
    with pytest.raises(ValueError, match="must be a finite number > 0"):
        NoiseLevel(sigma=sigma, gradient=gradient)


def test_detect_image_measures_the_noise_and_the_relative_attributes(synthetic_scene):
    detected = detect_image(synthetic_scene(seed=1).image)
    detection = detected.detection
    assert detection.noise == measure_noise(detected.raw, detected.report)
    a = detection.attributes
    assert np.array_equal(a["contrast_snr"], a["contrast"] / detection.noise.sigma)
    assert np.array_equal(a["steepness_snr"], a["steepness"] / detection.noise.gradient)
    drawing = detected.to_drawing()
    assert (drawing.noise_sigma, drawing.gradient_noise) == (detection.noise.sigma, detection.noise.gradient)
    # Noise lines reach the detector's gradient floor, about 1.5 gradient-noise sigmas; real edges far more.
    assert np.percentile(a["steepness_snr"], 5) > 1.0
    assert np.max(a["steepness_snr"]) > 10


def test_detect_image_takes_a_given_noise_level_and_spacing(synthetic_scene):
    given = NoiseLevel(sigma=10.0, gradient=1.0)
    detection = detect_image(synthetic_scene(seed=1).image, noise=given, nfa_spacing=3.0).detection
    assert detection.noise == given and detection.parameters["nfa_spacing"] == 3.0
    assert np.array_equal(detection.attributes["contrast_snr"], detection.attributes["contrast"] / 10.0)



def test_a_constant_or_linearly_shaded_image_has_no_noise():
    ramp = np.add.outer(np.arange(50.0), 2.0 * np.arange(60.0))
    assert estimate_noise(ramp.astype(np.uint8)) == 0.0
    assert estimate_noise(ramp + 0.25) == 0.0


def test_detect_lines_refuses_a_noise_level_of_another_type():
    from hephaestos.vision.detector import detect_lines

    with pytest.raises(ValueError, match="noise must be a NoiseLevel or None, got float"):
        detect_lines(np.zeros((16, 16), np.float32), noise=4.0)


@pytest.mark.parametrize("kind", ["8-bit", "fractional", "large"])
@pytest.mark.parametrize("shape", [(3, 3), (4, 7), (65, 64), (512, 512)])
def test_responses_are_the_immerkaer_kernel_at_every_second_interior_pixel(kind, shape):
    rng = np.random.default_rng(shape[0] + shape[1])
    image = rng.integers(0, 256, shape).astype(np.float32)
    if kind == "fractional":
        image += rng.random(shape, np.float32)
    elif kind == "large":
        image *= np.float32(70000.0)  # responses up to 2**24 and beyond: not whole numbers below it
    # The sums of four in float32, as the kernel adds them, the rest in float64.
    corners = (image[:-2, :-2] + image[:-2, 2:] + image[2:, :-2] + image[2:, 2:]).astype(np.float64)
    sides = (image[:-2, 1:-1] + image[2:, 1:-1] + image[1:-1, :-2] + image[1:-1, 2:]).astype(np.float64)
    want = np.abs(corners - 2.0 * sides + 4.0 * image[1:-1, 1:-1].astype(np.float64))[::2, ::2].ravel()
    out = np.empty(want.size, np.float32)
    whole = _absolute_responses(image, 2, out)
    assert np.array_equal(out, want.astype(np.float32))
    assert whole == bool(np.all((want == np.floor(want)) & (want < 2**24)))
