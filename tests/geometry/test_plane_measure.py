"""Back-projection onto a known plane with first-order uncertainty (seed 000, 3.6; issue 11), against hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest

from hephaestos.geometry.plane_measure import (
    fit_centroid,
    fit_plane_line,
    line_endpoint_covariance,
    plane_points_and_jacobians,
)

# A camera 1000 mm above the origin looking straight down, f = 1000 px, principal point at pixel (0, 0):
# camera x = world x, camera y (image down) = world -y, optical axis = world -z. Pixel (u, v) -> (u, -v, 0) mm.
R_DOWN = np.diag([1.0, -1.0, -1.0])
K = np.diag([1000.0, 1000.0, 1.0])
M_DOWN = R_DOWN.T @ np.linalg.inv(K)
C_DOWN = np.array([0.0, 0.0, 1000.0])


def test_a_top_down_camera_maps_pixels_to_millimetres_on_the_ground_and_on_a_raised_face():
    X, J = plane_points_and_jacobians(M_DOWN, C_DOWN, [[100.0, 50.0], [-20.0, 0.0]], [0, 0, 0], [0, 0, 1])
    np.testing.assert_allclose(X, [[100.0, -50.0, 0.0], [-20.0, 0.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(J[0], [[1, 0], [0, -1], [0, 0]], atol=1e-12)
    # a stiffener's top 200 mm up: 800 mm from the camera, so 0.8 mm per px
    X, J = plane_points_and_jacobians(M_DOWN, C_DOWN, [[100.0, 50.0]], [5.0, 7.0, 200.0], [0, 0, -3.0])
    np.testing.assert_allclose(X, [[80.0, -40.0, 200.0]], atol=1e-12)
    np.testing.assert_allclose(J[0], [[0.8, 0], [0, -0.8], [0, 0]], atol=1e-12)


def test_rays_that_miss_the_plane_give_nan():
    # the plane z = 2000 lies behind the camera looking down; a vertical plane through the centre is parallel to
    # the ray through the principal point
    X, _ = plane_points_and_jacobians(M_DOWN, C_DOWN, [[10.0, 10.0]], [0, 0, 2000], [0, 0, 1])
    assert np.isnan(X).all()
    X, J = plane_points_and_jacobians(M_DOWN, C_DOWN, [[0.0, 0.0]], [0, 0, 0], [1, 0, 0])
    assert np.isnan(X).all() and np.isnan(J).all()


def test_the_jacobian_is_the_derivative_for_an_oblique_camera_and_a_tilted_plane():
    tilt, roll = 0.5, 0.3  # looking down and toward +y, the image turned
    R = np.array([[np.cos(roll), np.sin(roll), 0], [-np.sin(roll), np.cos(roll), 0], [0, 0, 1]]) @ np.array(
        [[1.0, 0, 0], [0, -np.cos(tilt), -np.sin(tilt)], [0, np.sin(tilt), -np.cos(tilt)]])
    K2 = np.array([[900.0, 2.0, 260.0], [0.0, 950.0, 240.0], [0.0, 0.0, 1.0]])
    M = R.T @ np.linalg.inv(K2)
    C = np.array([100.0, -300.0, 800.0])
    normal = np.array([0.2, -0.1, 1.0])
    point = np.array([0.0, 0.0, 20.0])
    px = np.array([[250.0, 240.0], [100.0, 400.0]])
    X, J = plane_points_and_jacobians(M, C, px, point, normal)
    ok = np.isfinite(X).all(axis=1)
    assert ok.all()
    np.testing.assert_allclose((X[ok] - point) @ normal, 0.0, atol=1e-9)  # on the plane
    h = 1e-4
    for k in range(2):
        step = np.zeros(2)
        step[k] = h
        plus, _ = plane_points_and_jacobians(M, C, px + step, point, normal)
        minus, _ = plane_points_and_jacobians(M, C, px - step, point, normal)
        np.testing.assert_allclose(J[ok, :, k], ((plus - minus) / (2 * h))[ok], rtol=1e-6, atol=1e-9)


def test_endpoint_covariance_of_a_fitted_line_by_hand():
    # y = a x + b from x = 0 to 100, centroid x = 50: var(y(t)) = sigma_c^2 + (t - 50)^2 sigma_a^2
    cov, normal = line_endpoint_covariance([0, 10, 100, 10], 0.001, 0.03, 50.0, False)
    np.testing.assert_allclose(cov, [[0.0009 + 0.0025, 0.0009 - 0.0025], [0.0009 - 0.0025, 0.0009 + 0.0025]])
    np.testing.assert_allclose(normal, [0, 1], atol=1e-15)
    # a 45-degree line: a displacement of y is one across the line times sqrt(2)
    cov45, normal45 = line_endpoint_covariance([0, 0, 100, 100], 0.0, 0.03, 50.0, False)
    np.testing.assert_allclose(cov45, np.full((2, 2), 0.0009 / 2))
    np.testing.assert_allclose(normal45, [-np.sqrt(0.5), np.sqrt(0.5)])
    # steep form x = a y + b: the independent variable is y
    cov_s, _ = line_endpoint_covariance([5, 0, 5, 100], 0.001, 0.03, 50.0, True)
    np.testing.assert_allclose(cov_s, cov)


def test_the_centroid_is_recovered_from_the_intercept_uncertainty():
    # sigma_b^2 = sigma_c^2 + mu^2 sigma_a^2 (the intercept at x = 0)
    sb = float(np.sqrt(0.03 ** 2 + (250.0 * 0.001) ** 2))
    assert fit_centroid(0.001, sb, 0.03, 240.0) == pytest.approx(250.0)
    assert fit_centroid(0.001, sb, 0.03, -240.0) == pytest.approx(-250.0)
    assert fit_centroid(0.001, 0.02, 0.03, 0.0) is None  # inconsistent: sigma_b below sigma_c
    assert fit_centroid(0.0, 0.05, 0.03, 0.0) is None


def _measure(segments, covs, reference, sides=None):
    segs = np.asarray(segments, float).reshape(-1, 4)
    X, J = plane_points_and_jacobians(M_DOWN, C_DOWN, segs.reshape(-1, 2), [0, 0, 0], [0, 0, 1])
    normals = np.array([[s[1] - s[3], s[2] - s[0]] / np.hypot(s[2] - s[0], s[3] - s[1]) for s in segs])
    return fit_plane_line(X.reshape(-1, 2, 3), J.reshape(-1, 2, 3, 2), normals, covs, reference, [0, 0, 1], sides)


def test_a_line_off_the_model_seam_by_hand():
    # image line (-100, 10) -> (100, 12) px is the ground line (-100, -10) -> (100, -12) mm; the model seam runs
    # along y = -10 from x = -100 to 100. In the plane: along = +x, across = z x along = +y, so w = y + 10:
    # 0 at t = 0, -2 at t = 200, the line w = -0.01 t.
    sigma = 0.1  # px, each endpoint, independent
    fit = _measure([[-100, 10, 100, 12]], [np.eye(2) * sigma ** 2], [[-100, -10, 0], [100, -10, 0]])
    np.testing.assert_allclose(fit.endpoints, [[-100, -10, 0], [100, -12, 0]], atol=1e-9)
    assert fit.offset == pytest.approx(-1.0)  # at the middle, t = 100
    assert fit.angle_deg == pytest.approx(np.degrees(np.arctan(-0.01)))
    # across = +y, and the image normal (-2, 200)/|.| maps to (-2, -200)/|.| mm per px: g = -200/|(2, 200)|
    g = 200 / np.hypot(2, 200)
    assert fit.sigma_offset == pytest.approx(g * sigma / np.sqrt(2))  # the mean of two independent ends
    np.testing.assert_allclose(fit.sigma_endpoints, [g * sigma] * 2)
    # theta = (w2 - w1) / 200: sigma sqrt(2) g sigma / 200 rad
    assert fit.sigma_angle_deg == pytest.approx(np.degrees(np.sqrt(2) * g * sigma / 200 / (1 + 1e-4)))


def test_two_edges_of_a_bead_are_averaged_not_weighted():
    # the edges 3 mm either side of the model seam y = 0, one fitted ten times tighter than the other
    ref = [[-100, 0, 0], [100, 0, 0]]
    tight, loose = np.eye(2) * 0.01 ** 2, np.eye(2) * 0.1 ** 2
    both = _measure([[-100, -3, 100, -3], [-100, 3, 100, 3]], [tight, loose], ref, sides=[1, -1])
    assert both.offset == pytest.approx(0.0, abs=1e-9)
    assert both.sigma_offset == pytest.approx(0.5 * np.hypot(0.01, 0.1) / np.sqrt(2))
    weighted = _measure([[-100, -3, 100, -3], [-100, 3, 100, 3]], [tight, loose], ref)
    assert weighted.offset == pytest.approx(3.0 * (1 - 0.01 ** 2 / (0.01 ** 2 + 0.1 ** 2)) - 3.0 * 0.01 ** 2 / (0.01 ** 2 + 0.1 ** 2))


def test_the_first_order_sigma_matches_sampling_through_an_oblique_view():
    rng = np.random.default_rng(4)
    R = np.array([[1.0, 0, 0], [0, -np.cos(0.6), -np.sin(0.6)], [0, np.sin(0.6), -np.cos(0.6)]])
    M = R.T @ np.linalg.inv(np.array([[1000.0, 0, 256], [0, 1000, 256], [0, 0, 1]]))
    C = np.array([0.0, -600.0, 900.0])
    seg = np.array([60.0, 200.0, 450.0, 230.0])
    cov, normal = line_endpoint_covariance(seg, 0.002, 0.05, 250.0, False)
    X, J = plane_points_and_jacobians(M, C, seg.reshape(2, 2), [0, 0, 0], [0, 0, 1])
    ref = X + [[0, 3, 0], [0, 4, 0]]
    fit = fit_plane_line(X[None], J[None], normal[None], cov[None], ref, [0, 0, 1])
    draws = rng.multivariate_normal([0, 0], cov, size=4000)
    offsets = []
    for d in draws:
        moved = seg.reshape(2, 2) + d[:, None] * normal
        Xd, Jd = plane_points_and_jacobians(M, C, moved, [0, 0, 0], [0, 0, 1])
        offsets.append(fit_plane_line(Xd[None], Jd[None], normal[None], cov[None], ref, [0, 0, 1]).offset)
    assert np.std(offsets) == pytest.approx(fit.sigma_offset, rel=0.06)
