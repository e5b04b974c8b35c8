"""The detector's coarse pass (hephaestos.vision.coarse): faint edges found whole, nothing paid on clear scenes."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from hephaestos.geometry.matching import score_segments
from hephaestos.vision._sectors import ridge_mask
from hephaestos.vision._pixel_lists import merge_regions
from hephaestos.vision.coarse import DEFAULT_COARSE_EDGE_SNR, DEFAULT_COARSE_LOG10_NFA, _on_ridge, edge_snr
from hephaestos.vision.detector import detect_lines
from hephaestos.vision.gradient import compute_gradient
from hephaestos.vision.pipeline import detect_image
from hephaestos.vision.regions import ActivePixels
from hephaestos.vision.significance import line_significance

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
    # The fine scale alone: held off the coarse pass, the clear scene's walks and bar test would take it on
    # (0.88; their own tests).
    fine = detect_image(image, coarse=False, ends=False, bars=False).detection
    both = detect_image(image).detection
    assert both.parameters["coarse"] is True  # chosen from the scene: its edges stand near the noise
    assert score_segments(fine.endpoints, TRUTH).recall < 0.7
    assert score_segments(both.endpoints, TRUTH).recall > 0.9


@pytest.mark.parametrize("seed", range(6))
def test_coarse_pass_finds_the_faint_edge_whole_in_every_noise_draw(seed):
    # Before the coarse scale grew its regions with its own looser floor and bridge and kept the
    # coarse line's reach, two of these six draws lost a third of the edge (recall 0.60 and 0.67).
    both = detect_image(_faint_edge(seed=seed)).detection
    assert score_segments(both.endpoints, TRUTH).recall > 0.9


def test_coarse_lines_at_full_size_keep_their_geometry_and_measure_their_pixels():
    from hephaestos.vision.coarse import _on_coarse_lines
    from hephaestos.vision.fit import fit_region_pixels

    image = detect_image(_faint_edge(contrast=30.0, noise=1.0), coarse=False)
    coarse = detect_lines(cv2.pyrDown(image.image), attributes=False, coarse=False)
    source = np.array([int(np.argmax(np.hypot(*(coarse.endpoints[:, 2:] - coarse.endpoints[:, :2]).T)))])
    # Three full-size pixels 0.5 px right of the coarse line's doubled, and one 1.5 px left.
    line = coarse.endpoints[source[0]] * 2.0
    along = (line[2:] - line[:2]) / np.hypot(*(line[2:] - line[:2]))
    right = np.array([-along[1], along[0]])
    points = line[:2] + np.outer([20.0, 60.0, 100.0, 140.0], along) + np.outer([0.5, 0.5, 0.5, -1.5], right)
    index = np.rint(points[:, 1]).astype(np.int64) * 192 + np.rint(points[:, 0]).astype(np.int64)
    pixels = ActivePixels(index=index, x=points[:, 0], y=points[:, 1], shape=(192, 192))
    labels = np.ones(4, np.int64)
    fit = fit_region_pixels(pixels, labels, 1, image.detection.gradient)
    out = _on_coarse_lines(fit, coarse, source, pixels, labels, None)
    np.testing.assert_allclose(out.endpoints[0], line)
    x1, y1, x2, y2 = line
    if out.steep[0]:  # x = a y + b through both endpoints
        np.testing.assert_allclose([x1, x2], out.slope[0] * np.array([y1, y2]) + out.intercept[0])
    else:
        np.testing.assert_allclose([y1, y2], out.slope[0] * np.array([x1, x2]) + out.intercept[0])
    assert out.fit_rms[0] == pytest.approx(math.sqrt((3 * 0.25 + 2.25) / 4))
    assert out.n_pixels[0] == 4 and out.sigma_intercept[0] == fit.sigma_intercept[0]


def test_better_line_takes_the_more_significant_of_the_two():
    from hephaestos.vision.coarse import _better_line
    from hephaestos.vision.fit import LineFit

    gradient = detect_image(_faint_edge(contrast=30.0, noise=1.0), coarse=False).detection.gradient
    on_edge = [95.5, -0.5, 95.5, 191.5]  # walking down, the darker (left) half of the image on its right
    off_edge = [131.5, -0.5, 131.5, 191.5]  # flat image there: noise

    def lines(*rows):
        n = len(rows)
        return LineFit(
            endpoints=np.array(rows, float), steep=np.ones(n, bool), slope=np.zeros(n), intercept=np.array([r[0] for r in rows]),
            sigma_slope=np.zeros(n), sigma_intercept=np.zeros(n), fit_rms=np.zeros(n), n_pixels=np.full(n, 9),
        )

    across = np.tile([-2.0, 2.0], (2, 1))
    options = {"n_sectors": 8, "spacing": 2.0}
    # Region 1: its full-size fit lies on the edge, its coarse line off it; region 2 the other way round.
    chosen, log10_nfa = _better_line(gradient, across, options, lines(on_edge, off_edge), lines(off_edge, on_edge))
    np.testing.assert_allclose(chosen.endpoints, [on_edge, on_edge])
    np.testing.assert_allclose(log10_nfa, line_significance(gradient, chosen.endpoints, across, **options)["log10_nfa"])
    assert np.all(log10_nfa < -10)


def test_a_line_is_cut_where_it_leaves_its_edge_for_shading():
    from hephaestos.vision.coarse import _RUN_GAP, _aligned_runs

    rng = np.random.default_rng(4)
    y = np.arange(192.0)[:, None]
    image = np.full((192, 192), 100.0) + 0.5 * y  # shading: its gradient points along y, across the edge's normal
    image[:96, 96:] += 20.0  # the edge: the upper half only
    grey = cv2.GaussianBlur(image + rng.normal(0.0, 2.0, image.shape), (0, 0), 1.4).astype(np.float32)
    gradient = compute_gradient(grey)
    line, lo, hi = _aligned_runs(np.array([[95.5, -0.5, 95.5, 191.5]]), gradient, 8, _RUN_GAP)
    # A run from the top to where the edge ends (96 px down the line), not on into the shading;
    # at most stray samples beyond it (the image's last row), too short for a region.
    assert lo[0] < 3 and 90 < hi[0] < 100
    assert np.all(hi[1:] - lo[1:] < 3)


def test_added_lines_follow_the_fine_ones_and_are_measured_on_the_full_image():
    image = _faint_edge()
    fine = detect_image(image, coarse=False, ends=False).detection
    both = detect_image(image, bars=False, ends=False).detection  # the coarse pass alone (bars, ends: their tests)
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


@pytest.mark.parametrize("sizes", [(300, 80), (300, 0), (0, 80), (40, 300)])
def test_merge_regions_gives_the_order_of_a_stable_sort_of_both_lists(sizes):
    # Two raster-ordered lists with shared indices (the first's unlabelled pixels among them): the merge
    # must give what a stable sort of the labelled first pixels followed by the second gives.
    rng = np.random.default_rng(3)
    shape = (32, 32)
    lists = [np.sort(rng.choice(shape[0] * shape[1], size, replace=False)) for size in sizes]
    shared = min(sizes + (10,))
    lists[1][:shared] = lists[0][:shared]  # the same pixels in both, labelled or not in the first
    lists[1].sort()
    first, second = (ActivePixels(index=i, x=(i % 32).astype(float), y=(i // 32).astype(float), shape=shape)
                     for i in lists)
    first_labels = rng.integers(0, 4, sizes[0]).astype(np.int32)
    second_labels = rng.integers(5, 9, sizes[1])
    values = lambda p: (rng.normal(size=len(p.index)).astype(np.float32), rng.normal(size=len(p.index)).astype(np.float32))
    v1, v2 = values(first), values(second)
    pixels, labels, merged = merge_regions((first, first_labels, v1), (second, second_labels, v2))
    own = first_labels > 0
    order = np.argsort(np.concatenate([first.index[own], second.index]), kind="stable")
    for got, a, b in [(pixels.index, first.index, second.index), (pixels.x, first.x, second.x),
                      (pixels.y, first.y, second.y), (labels, first_labels, second_labels),
                      *zip(merged, v1, v2)]:
        expected = np.concatenate([a[own], b])[order]
        assert got.dtype == expected.dtype
        np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize("shape", [(3, 3), (5, 9), (6, 6), (7, 3), (65, 33)])
def test_coarse_pass_on_small_and_odd_images(shape):
    grey = np.random.default_rng(0).normal(100.0, 10.0, shape).astype(np.float32)
    found = detect_lines(grey, coarse=True)
    counts = np.bincount(found.labels.ravel(), minlength=len(found) + 1)[1:]
    np.testing.assert_array_equal(counts, found.attributes["n_pixels"])


def test_edge_snr_of_a_view_holds_at_four_times_its_resolution():
    # The same layout at 512x512 and at 2048x2048 (edges as sharp, as noisy):
    # a fixed percentile of the large image reads texture between the edges
    # (7.97 against 11.77 for seed 0), and the clear scene got the coarse pass.
    from hephaestos.simulation.scenes import SceneSpec, make_scene

    def snr(size: int) -> float:
        detection = detect_image(make_scene(SceneSpec(seed=0, width=size, height=size)).image, coarse=False).detection
        return edge_snr(detection.gradient, detection.noise.gradient)

    small, large = snr(512), snr(2048)
    assert large == pytest.approx(small, rel=0.08)
    assert large > DEFAULT_COARSE_EDGE_SNR
