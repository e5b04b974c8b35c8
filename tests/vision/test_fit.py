"""Tests of the least squares line fit (seed 000, 6.6.1)."""

from __future__ import annotations

import numpy as np
import pytest

from hephaestos.vision.fit import fit_lines, fit_region_pixels, split_two_band_regions
from hephaestos.vision.gradient import Gradient
from hephaestos.vision.regions import ActivePixels


def _uniform_gradient(shape: tuple[int, int], dark: float) -> Gradient:
    """Every pixel's gradient of magnitude 1 toward the darker side at ``dark`` degrees."""
    rad = np.radians(dark)
    gx = np.full(shape, -np.cos(rad), np.float32)
    gy = np.full(shape, -np.sin(rad), np.float32)
    return Gradient(gx=gx, gy=gy, magnitude=np.ones(shape, np.float32), orientation=np.full(shape, dark, np.float32))


def _band(shape, slope, intercept, half_width, steep=False, label=1, labels=None):
    """Pixels within ``half_width`` (along the dependent axis) of v = slope u + intercept."""
    labels = np.zeros(shape, np.int32) if labels is None else labels
    rows, cols = np.indices(shape)
    u, v = (rows, cols) if steep else (cols, rows)
    labels[np.abs(v - (slope * u + intercept)) <= half_width] = label
    return labels


def test_fit_recovers_a_shallow_line_and_its_endpoints():
    labels = _band((40, 60), 0.25, 10.0, 0.5)
    fit = fit_lines(labels, 1, _uniform_gradient(labels.shape, 90.0 + np.degrees(np.arctan(0.25))))
    assert not fit.steep[0]
    assert fit.slope[0] == pytest.approx(0.25, abs=0.01)
    assert fit.intercept[0] == pytest.approx(10.0, abs=0.3)
    x1, y1, x2, y2 = fit.endpoints[0]
    assert sorted([x1, x2]) == pytest.approx([0.0, 59.0], abs=0.3)
    # Both endpoints on the fitted line.
    for x, y in [(x1, y1), (x2, y2)]:
        assert y == pytest.approx(fit.slope[0] * x + fit.intercept[0], abs=1e-9)
    assert fit.fit_rms[0] < 0.35
    assert fit.n_pixels[0] == (labels == 1).sum()


def test_fit_uses_x_of_y_for_steep_lines():
    labels = _band((60, 40), -0.1, 30.0, 1.0, steep=True)
    fit = fit_lines(labels, 1, _uniform_gradient(labels.shape, 0.0))
    assert fit.steep[0]
    assert fit.slope[0] == pytest.approx(-0.1, abs=0.01)
    assert fit.intercept[0] == pytest.approx(30.0, abs=0.3)
    assert sorted([fit.endpoints[0, 1], fit.endpoints[0, 3]]) == pytest.approx([0.0, 59.0], abs=0.5)


def test_fit_of_a_vertical_column_of_pixels_falls_back_to_the_other_form():
    # A one-pixel-wide column whose gradient claims a near-horizontal line:
    # y = a x + b is degenerate, so x = a y + b is used.
    labels = np.zeros((20, 20), np.int32)
    labels[3:15, 7] = 1
    fit = fit_lines(labels, 1, _uniform_gradient(labels.shape, 80.0))
    assert fit.steep[0] and fit.slope[0] == pytest.approx(0.0) and fit.intercept[0] == pytest.approx(7.0)
    assert np.all(np.isfinite(fit.endpoints))


def _noisy_line(shape, x_range, seed=3):
    """Two-pixel-thick ragged line near y = 0.3 x + 8."""
    rng = np.random.default_rng(seed)
    labels = np.zeros(shape, np.int32)
    x = np.arange(*x_range)
    y = np.clip(np.rint(0.3 * x + 8 + rng.normal(0, 1.2, x.size)), 0, shape[0] - 2).astype(int)
    labels[y, x] = 1
    labels[y + 1, x] = 1
    return labels


def test_fit_uncertainty_matches_numpy_polyfit_covariance():
    labels = _noisy_line((50, 80), (5, 75))
    fit = fit_lines(labels, 1, _uniform_gradient(labels.shape, 90.0))
    rows, cols = np.nonzero(labels)
    (a, b), cov = np.polyfit(cols.astype(float), rows.astype(float), 1, cov=True)
    assert fit.slope[0] == pytest.approx(a, rel=1e-9)
    assert fit.intercept[0] == pytest.approx(b, rel=1e-9)
    assert fit.sigma_slope[0] == pytest.approx(np.sqrt(cov[0, 0]), rel=1e-6)
    assert fit.sigma_intercept[0] == pytest.approx(np.sqrt(cov[1, 1]), rel=1e-6)
    residual = rows - (a * cols + b)
    assert fit.fit_rms[0] == pytest.approx(np.sqrt(np.mean(residual**2) / (1 + a * a)), rel=1e-9)


def test_fit_uncertainty_shrinks_with_more_pixels():
    grad = _uniform_gradient((50, 80), 90.0)
    short = fit_lines(_noisy_line((50, 80), (5, 25)), 1, grad)
    long = fit_lines(_noisy_line((50, 80), (5, 75)), 1, grad)
    assert long.sigma_slope[0] < 0.5 * short.sigma_slope[0]


def test_endpoints_run_with_the_darker_side_on_the_right():
    # A horizontal band, darker below (orientation 90 degrees, +y): with y
    # down, a walker toward +x has +y on the right.
    labels = _band((20, 30), 0.0, 10.0, 1.0)
    fit = fit_lines(labels, 1, _uniform_gradient(labels.shape, 90.0))
    assert fit.endpoints[0, 0] < fit.endpoints[0, 2]
    fit_up = fit_lines(labels, 1, _uniform_gradient(labels.shape, 270.0))
    assert fit_up.endpoints[0, 0] > fit_up.endpoints[0, 2]
    # A vertical band darker to the left (180 degrees): walk toward +y (down).
    column = _band((30, 20), 0.0, 10.0, 1.0, steep=True)
    fit_left = fit_lines(column, 1, _uniform_gradient(column.shape, 180.0))
    assert fit_left.endpoints[0, 1] < fit_left.endpoints[0, 3]


def test_fit_of_many_regions_at_once_equals_fitting_each_alone():
    shape = (80, 80)
    labels = _band(shape, 0.1, 10.0, 1.0, label=1)
    # The bands cross: region 2 takes the shared pixels.
    labels = _band(shape, -0.2, 60.0, 1.0, steep=True, label=2, labels=labels)
    labels[70:75, 5:30] = 3
    grad = _uniform_gradient(shape, 90.0)
    together = fit_lines(labels, 3, grad)
    for k in (1, 2, 3):
        alone = fit_lines(np.where(labels == k, 1, 0).astype(np.int32), 1, grad)
        assert together.endpoints[k - 1] == pytest.approx(alone.endpoints[0])
        assert together.sigma_slope[k - 1] == pytest.approx(alone.sigma_slope[0])
        assert together.fit_rms[k - 1] == pytest.approx(alone.fit_rms[0])


def test_fit_of_tiny_regions_has_no_uncertainty():
    labels = np.zeros((5, 5), np.int32)
    labels[1, 1:3] = 1
    fit = fit_lines(labels, 1, _uniform_gradient(labels.shape, 90.0))
    assert np.isnan(fit.sigma_slope[0]) and np.isnan(fit.sigma_intercept[0])
    assert fit.fit_rms[0] == pytest.approx(0.0)


def test_weighted_fit_matches_numpy_weighted_polyfit():
    labels = _noisy_line((50, 80), (5, 75), seed=5)
    rows, cols = np.nonzero(labels)
    weights = 1.0 + (cols % 7).astype(float)  # any positive weights, in raster order
    pixels = ActivePixels.of(labels)
    gradient = _uniform_gradient(labels.shape, 90.0)
    one_region = np.ones(len(pixels.index), np.intp)
    fit = fit_region_pixels(pixels, one_region, 1, gradient, weights=weights)
    # numpy's w multiplies the residuals: w = sqrt(1 / sigma^2).
    (a, b), cov = np.polyfit(cols.astype(float), rows.astype(float), 1, w=np.sqrt(weights), cov=True)
    assert fit.slope[0] == pytest.approx(a, rel=1e-9)
    assert fit.intercept[0] == pytest.approx(b, rel=1e-9)
    assert fit.sigma_slope[0] == pytest.approx(np.sqrt(cov[0, 0]), rel=1e-6)
    assert fit.sigma_intercept[0] == pytest.approx(np.sqrt(cov[1, 1]), rel=1e-6)
    # Heavier weight on one pixel pulls the line toward it.
    heavy = weights.copy()
    heavy[np.argmax(rows - (a * cols + b))] = 1e4
    pulled = fit_region_pixels(pixels, one_region, 1, gradient, weights=heavy)
    assert pulled.intercept[0] != pytest.approx(b, abs=1e-3)


def test_extension_lengthens_lines_but_not_past_the_image():
    labels = _band((20, 30), 0.0, 10.0, 0.5)  # row 10, x = 0..29
    labels[:, 25:] = 0  # x = 0..24: the left end touches the image border
    gradient = _uniform_gradient(labels.shape, 90.0)
    plain = fit_lines(labels, 1, gradient)
    pixels = ActivePixels.of(labels)
    longer = fit_region_pixels(pixels, np.ones(len(pixels.index), np.intp), 1, gradient, extend=2.0)
    assert plain.endpoints[0] == pytest.approx([0.0, 10.0, 24.0, 10.0])
    # Right end: 2 px further; left end: stopped at the image's outer edge.
    assert longer.endpoints[0] == pytest.approx([-0.5, 10.0, 26.0, 10.0])


def test_split_cuts_a_region_of_two_parallel_rows_and_keeps_a_single_row():
    # Region 1: rows 10 and 14 (two edges 4 px apart, RMS 2 px from the line
    # between them); region 2: a single row (RMS 0): only region 1 is cut.
    labels = np.zeros((30, 40), np.int32)
    labels[10, 2:30] = labels[14, 5:33] = 1
    labels[22, 0:40] = 2
    gradient = _uniform_gradient(labels.shape, 270.0)
    pixels = ActivePixels.of(labels)
    lab = np.take(labels, pixels.index).astype(np.intp)
    fit = fit_region_pixels(pixels, lab, 2, gradient)
    assert fit.fit_rms[0] == pytest.approx(2.0, abs=0.05) and fit.fit_rms[1] < 1e-9
    new, n, half = split_two_band_regions(pixels, lab, 2, fit, min_rms=0.8, min_pixels=9)
    keep = new > 0
    assert keep.all() and n == 3
    assert half.tolist() == [True, False, True]
    rows = pixels.y[keep]
    # The old number keeps one row, the new half (numbered after the others) the other one.
    assert {frozenset(rows[new == k].tolist()) for k in (1, 3)} == {frozenset({10.0}), frozenset({14.0})}
    assert set(rows[new == 2].tolist()) == {22.0}
    refit = fit_region_pixels(pixels, new, n, gradient)
    assert sorted(refit.intercept[[0, 2]].tolist()) == pytest.approx([10.0, 14.0], abs=1e-9)


def test_split_drops_halves_below_the_minimum_and_spares_small_regions():
    labels = np.zeros((30, 40), np.int32)
    labels[10, 0:30] = 1
    labels[14, 12:18] = 1  # a 6-pixel spur beside its middle: its half is too small to keep
    labels[20, 0:8] = labels[24, 0:8] = 2  # 16 pixels < 2 x 9: never cut
    gradient = _uniform_gradient(labels.shape, 270.0)
    pixels = ActivePixels.of(labels)
    lab = np.take(labels, pixels.index).astype(np.intp)
    fit = fit_region_pixels(pixels, lab, 2, gradient)
    assert fit.fit_rms.min() > 0.8
    new, n, half = split_two_band_regions(pixels, lab, 2, fit, min_rms=0.8, min_pixels=9)
    assert n == 2 and half.tolist() == [True, False]
    assert new.shape == lab.shape  # the dropped pixels keep their place, with region 0
    assert set(pixels.y[new == 1].tolist()) == {10.0}  # the spur is gone
    assert (new == 0).sum() == 6 and (new == 2).sum() == 16


def test_fit_leaves_out_region_0_pixels_and_takes_gathered_gradient():
    shape = (40, 60)
    labels = _band(shape, 0.25, 10.0, 0.5, label=1)
    labels = _band(shape, -0.1, 30.0, 1.0, steep=True, label=2, labels=labels)
    rng = np.random.default_rng(2)
    gradient = Gradient(
        gx=rng.normal(0, 1, shape).astype(np.float32),
        gy=rng.normal(3, 1, shape).astype(np.float32),
        magnitude=np.ones(shape, np.float32),
        orientation=np.zeros(shape, np.float32),
    )
    pixels = ActivePixels.of(labels)
    lab = np.take(labels, pixels.index).astype(np.int32)
    weights = rng.uniform(0.5, 2.0, lab.size)
    # Region 2 given as region 0: the fit of region 1 alone.
    only_one = np.where(lab == 1, 1, 0).astype(np.int32)
    with_zeros = fit_region_pixels(pixels, only_one, 1, gradient, weights=weights, extend=1.0)
    keep = lab == 1
    alone = fit_region_pixels(ActivePixels.of(labels == 1), lab[keep], 1, gradient, weights=weights[keep], extend=1.0)
    gathered = tuple(image.ravel().take(pixels.index) for image in (gradient.gx, gradient.gy))
    given = fit_region_pixels(pixels, only_one, 1, gradient, weights=weights, extend=1.0, pixel_gradient=gathered)
    for name in ("endpoints", "slope", "intercept", "sigma_slope", "sigma_intercept", "fit_rms", "n_pixels", "steep"):
        np.testing.assert_array_equal(getattr(with_zeros, name), getattr(alone, name))
        np.testing.assert_array_equal(getattr(given, name), getattr(alone, name))
