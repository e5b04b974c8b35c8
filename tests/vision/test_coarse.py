"""The detector's coarse pass (hephaestos.vision.coarse): faint edges found whole, nothing paid on clear scenes."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from hephaestos.geometry.matching import score_segments
from hephaestos.vision._sectors import ridge_mask
from hephaestos.vision.coarse import DEFAULT_COARSE_LOG10_NFA, _on_ridge, edge_snr, merge_regions
from hephaestos.vision.detector import detect_lines
from hephaestos.vision.gradient import compute_gradient
from hephaestos.vision.pipeline import detect_image
from hephaestos.vision.regions import ActivePixels

TRUTH = np.array([[95.5, -0.5, 95.5, 191.5]])


def _faint_edge(contrast: float = 6.0, noise: float = 6.0, blur: float = 2.0, seed: int = 3) -> np.ndarray:
    """A vertical step between x = 95 and 96, blurred, in white noise, 8-bit."""
    rng = np.random.default_rng(seed)
    image = np.full((192, 192), 100.0)
    image[:, 96:] += contrast
    image = cv2.GaussianBlur(image, (0, 0), blur) + rng.normal(0.0, noise, image.shape)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def test_coarse_pass_finds_a_faint_blurred_edge_the_fine_scale_breaks():
    image = _faint_edge()
    fine = detect_image(image, coarse=False).detection
    both = detect_image(image).detection
    assert both.parameters["coarse"] is True  # chosen from the scene: its edges stand near the noise
    assert score_segments(fine.endpoints, TRUTH).recall < 0.7
    assert score_segments(both.endpoints, TRUTH).recall > 0.9


def test_added_lines_follow_the_fine_ones_and_are_measured_on_the_full_image():
    image = _faint_edge()
    fine = detect_image(image, coarse=False).detection
    both = detect_image(image).detection
    n_fine, n = len(fine), len(both)
    assert n > n_fine
    # The fine lines come first, unchanged; the added ones follow, significant beyond the fine bound.
    np.testing.assert_array_equal(both.endpoints[:n_fine], fine.endpoints)
    added = slice(n_fine, n)
    assert np.all(np.asarray(both.attributes["log10_nfa"])[added] < DEFAULT_COARSE_LOG10_NFA)
    # Every line owns its region's pixels in the label image, as many as it counts.
    counts = np.bincount(both.labels.ravel(), minlength=n + 1)[1:]
    np.testing.assert_array_equal(counts, both.attributes["n_pixels"])
    for name in ("contrast", "steepness", "mos", "contrast_snr"):
        assert np.all(np.isfinite(np.asarray(both.attributes[name], float)[added])), name
    assert len(both.attributes["neighbours"]) == n


def test_an_edge_the_fine_scale_found_gets_no_second_line():
    from hephaestos.vision.coarse import coarse_regions

    image = detect_image(_faint_edge(), coarse=False)
    fine = image.detection
    taken = fine.labels > 0
    parameters = dict(fine.parameters)
    on_edge = lambda fit: int((score_segments(TRUTH, fit.endpoints).detected_matched > 0).sum())
    nothing_found = np.zeros_like(taken)
    assert on_edge(coarse_regions(image.image, taken, nothing_found, fine.gradient, parameters)[3]) >= 1
    # Significant fine lines along the edge: the coarse line would be the same edge again.
    edge_found = np.zeros_like(taken)
    edge_found[:, 94:98] = True
    assert on_edge(coarse_regions(image.image, taken, edge_found, fine.gradient, parameters)[3]) == 0


def test_clear_scene_and_unknown_noise_skip_the_coarse_pass():
    clear = _faint_edge(contrast=60.0, noise=2.0, blur=1.2)
    assert detect_image(clear).detection.parameters["coarse"] is False
    grey = np.asarray(_faint_edge(), np.float32)
    # Without the noise level the detector cannot tell a faint scene: no coarse pass unless asked.
    assert detect_lines(grey, attributes=False).parameters["coarse"] is False
    assert detect_lines(grey, attributes=False, coarse=True).parameters["coarse"] is True


def test_edge_snr_of_pure_noise_is_the_rayleigh_percentile():
    rng = np.random.default_rng(0)
    gradient = compute_gradient(rng.normal(0.0, 1.0, (512, 512)).astype(np.float32))
    gx = gradient.gx[4:-4, 4:-4]
    # Magnitude of two independent normal components: its 99th percentile is sigma sqrt(2 ln 100).
    assert edge_snr(gradient, float(gx.std())) == pytest.approx(math.sqrt(2.0 * math.log(100.0)), rel=0.05)


def test_on_ridge_agrees_with_the_ridge_mask():
    rng = np.random.default_rng(1)
    grey = cv2.GaussianBlur(rng.normal(0.0, 10.0, (64, 64)).astype(np.float32), (0, 0), 1.4)
    gradient = compute_gradient(grey)
    index = np.arange(64 * 64)
    mine = _on_ridge(gradient, index, 64)
    theirs = ridge_mask(gradient).ravel() > 0
    # They differ only where the direction lies half-way between two axes.
    assert np.mean(mine == theirs) > 0.995


def test_merge_regions_keeps_raster_order_and_drops_unlabelled_pixels():
    shape = (4, 4)
    first = ActivePixels(index=np.array([0, 5, 9]), x=np.array([0.0, 1.0, 1.0]), y=np.array([0.0, 1.0, 2.0]), shape=shape)
    second = ActivePixels(index=np.array([5, 6]), x=np.array([1.0, 2.0]), y=np.array([1.0, 1.0]), shape=shape)
    values = lambda p: (p.index.astype(np.float32),)
    pixels, labels, merged = merge_regions((first, np.array([1, 0, 2]), values(first)), (second, np.array([3, 3]), values(second)))
    np.testing.assert_array_equal(pixels.index, [0, 5, 6, 9])
    np.testing.assert_array_equal(labels, [1, 3, 3, 2])
    np.testing.assert_array_equal(merged[0], [0, 5, 6, 9])


@pytest.mark.parametrize("shape", [(3, 3), (5, 9), (6, 6), (7, 3), (65, 33)])
def test_coarse_pass_on_small_and_odd_images(shape):
    grey = np.random.default_rng(0).normal(100.0, 10.0, shape).astype(np.float32)
    found = detect_lines(grey, coarse=True)
    counts = np.bincount(found.labels.ravel(), minlength=len(found) + 1)[1:]
    np.testing.assert_array_equal(counts, found.attributes["n_pixels"])
