"""3-D lines from the planes of their observations (seed 002, 2.9-2.10; issue 11)."""

from __future__ import annotations

import numpy as np
import pytest

from hephaestos.geometry.lines3d import camera_centres, observation_planes, projection_residuals, reconstruct_line

_K = np.array([[900.0, 0.0, 255.5], [0.0, 900.0, 255.5], [0.0, 0.0, 1.0]])


def _cameras(n=15, step=(12.0, 0.0, 0.0), height=1000.0, seed=0, tilt_deg=0.0):
    """Cameras looking down from ``height`` along a straight path; optionally each slightly rotated."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        R = np.diag([1.0, -1.0, -1.0])
        if tilt_deg:
            a = np.radians(rng.normal(0, tilt_deg, 3))
            rx = np.array([[1, 0, 0], [0, np.cos(a[0]), -np.sin(a[0])], [0, np.sin(a[0]), np.cos(a[0])]])
            ry = np.array([[np.cos(a[1]), 0, np.sin(a[1])], [0, 1, 0], [-np.sin(a[1]), 0, np.cos(a[1])]])
            R = rx @ ry @ R
        C = np.array([-90.0, 0.0, height]) + i * np.asarray(step)
        out.append(_K @ np.hstack([R, (-R @ C)[:, None]]))
    return np.stack(out)


def _observe(P, ends, noise=0.0, seed=1):
    h = np.einsum("kij,mj->kmi", P, np.hstack([ends, np.ones((2, 1))]))
    px = h[..., :2] / h[..., 2:]
    return px.reshape(len(P), 4) + np.random.default_rng(seed).normal(0, noise, (len(P), 4))


def test_reconstruction_is_exact_on_noiseless_planes():
    P = _cameras(tilt_deg=2.0)
    ends = np.array([[-40.0, -60.0, 35.0], [30.0, 80.0, 10.0]])
    line = reconstruct_line(P, _observe(P, ends))
    assert line.measurable and line.inliers.all()
    assert np.allclose(line.endpoints, ends, atol=1e-6)
    assert line.residual_px < 1e-6 and line.plane_residual < 1e-6
    assert np.allclose(camera_centres(P)[:, 2], 1000.0)
    planes = observation_planes(P, _observe(P, ends))
    assert np.allclose(planes[:, :3] @ ends.T + planes[:, 3:], 0.0, atol=1e-9)


def test_outlier_planes_are_removed_and_reported():
    P = _cameras()
    ends = np.array([[0.0, -80.0, 0.0], [10.0, 80.0, 0.0]])
    seg = _observe(P, ends, noise=0.1)
    bad = [3, 8, 11]
    seg[bad] += np.array([6.0, 0.0, 9.0, 0.0])  # a wrong line taken in three frames
    robust = reconstruct_line(P, seg)
    plain = reconstruct_line(P, seg, robust=False)
    assert robust.measurable and set(np.flatnonzero(~robust.inliers)) == set(bad)
    err = np.abs(robust.endpoints - ends).max()
    assert err < 1.0 < np.abs(plain.point[2]) and robust.residual_px < 0.3 < plain.residual_px
    assert projection_residuals(P, seg, robust.point, robust.direction)[bad].min() > 5.0


@pytest.mark.parametrize("angle_deg", [0.0, 5.0, 9.0])
def test_a_line_near_the_motion_is_not_measurable(angle_deg):
    P = _cameras()
    a = np.radians(angle_deg)
    ends = np.array([[-60 * np.cos(a), -60 * np.sin(a), 0.0], [60 * np.cos(a), 60 * np.sin(a), 0.0]]) + [0, 40, 0]
    line = reconstruct_line(P, _observe(P, ends, noise=0.1))
    assert not line.measurable and line.motion_angle_deg < 10.0
    assert np.isnan(line.endpoints).all() and line.sigma == np.inf
    # What is known is the plane the line lies in.
    assert np.abs(ends @ line.mean_plane[:3] + line.mean_plane[3]).max() < 2.0


def test_a_line_across_the_motion_is_measured_with_its_uncertainty():
    P = _cameras()
    ends = np.array([[0.0, -80.0, 20.0], [20.0, 80.0, 20.0]])
    line = reconstruct_line(P, _observe(P, ends, noise=0.2, seed=3))
    short = reconstruct_line(P[:3], _observe(P[:3], ends, noise=0.2, seed=3))
    assert line.measurable and line.motion_angle_deg > 60 and line.plane_angle_deg > 8
    assert np.abs(line.endpoints - ends).max() < 3 * line.sigma + 1.0
    # A shorter baseline gives planes closer to one and a larger uncertainty.
    assert short.plane_angle_deg < line.plane_angle_deg and (not short.measurable or short.sigma > line.sigma)


def test_endpoints_are_trimmed_to_the_observed_extent():
    P = _cameras()
    ends = np.array([[0.0, -80.0, 0.0], [0.0, 80.0, 0.0]])
    seg = _observe(P, ends)
    seg[4, 3] -= 300.0  # one observation runs far past the end
    trimmed = reconstruct_line(P, seg, robust=False)
    untrimmed = reconstruct_line(P, seg, robust=False, trim=0)
    assert np.allclose(trimmed.endpoints, ends, atol=1e-6)
    assert untrimmed.length > 300


def _arc_cameras(n=20, half_deg=30.0, target=(300.0, 200.0, 0.0), azimuth_deg=200.0, distance=1000.0):
    """Cameras on an arc about ``target``, each looking at it (as `Trajectory.arc` plans them)."""
    target = np.asarray(target)
    th, ph = np.radians(np.linspace(-half_deg, half_deg, n)), np.radians(azimuth_deg)
    up = np.array([-np.sin(ph), np.cos(ph), 0.0])
    out = []
    for v in np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], 1):
        C = target + distance * v
        z = (target - C) / distance
        x = np.cross(z, up)
        x /= np.linalg.norm(x)
        R = np.stack([x, np.cross(z, x), z])
        out.append(_K @ np.hstack([R, (-R @ C)[:, None]]))
    return np.stack(out)


def test_sigma_covers_a_tilt_from_views_that_saw_a_neighbouring_parallel_edge():
    # A plate's top edge; in the first 8 views of the arc the detector saw it blended with the
    # bottom edge 10 mm below (a line about 7 mm down), within a pixel of the top edge's image,
    # so every plane stays an inlier and the planes' residual is at the pixel noise. The line
    # comes out tilted by about 9 mm at its ends; the jackknife over runs of views sees the tilt.
    P = _arc_cameras()
    top = np.array([[0.0, 0.0, 0.0], [600.0, 0.0, 0.0]])
    seg = np.concatenate([_observe(P[:8], top + [0.0, 0.0, -7.0], noise=0.15, seed=2),
                          _observe(P[8:], top, noise=0.15, seed=3)])
    line = reconstruct_line(P, seg)
    assert line.measurable and line.inliers.all() and line.residual_px < 0.6
    q = line.endpoints - top[0]
    err = np.sqrt(np.mean(q[:, 1] ** 2 + q[:, 2] ** 2))
    assert err > 5.0  # the tilt is real; what is tested is that sigma owns up to it
    assert err < 3.0 * line.sigma
    # The same views without the blend: the jackknife adds little to a consistent line.
    clean = reconstruct_line(P, _observe(P, top, noise=0.15, seed=3))
    assert clean.sigma < line.sigma / 2


def test_three_planes_left_after_an_outlier_do_not_measure_a_line():
    # Of four views one is dropped: the three left cannot outvote it. With a fifth view they can.
    ends = np.array([[0.0, -80.0, 0.0], [10.0, 80.0, 0.0]])
    for n, expected in [(4, False), (5, True)]:
        P = _cameras(n=n, step=(80.0, 0.0, 0.0))
        seg = _observe(P, ends, noise=0.1)
        seg[0] += np.array([6.0, 0.0, 9.0, 0.0])
        line = reconstruct_line(P, seg)
        assert (~line.inliers).sum() == 1 and line.measurable is expected


def test_views_left_out_are_not_used_and_too_few_left_measure_nothing():
    # A line across a sweep whose last four observations drift toward a neighbouring edge (0.3-1.2 px, growing):
    # on a sweep that reads as depth, and no plane is an outlier.
    P = _cameras(n=12, step=(0.0, 20.0, 0.0))
    ends = np.array([[-80.0, 0.0, 0.0], [80.0, 0.0, 0.0]])
    seg = _observe(P, ends, noise=0.05, seed=4)
    drift = np.r_[np.zeros(8), 0.3, 0.6, 0.9, 1.2]
    seg[:, [1, 3]] += drift[:, None]
    pulled = np.r_[np.zeros(8, bool), np.ones(4, bool)]
    all_views = reconstruct_line(P, seg)
    clear = reconstruct_line(P, seg, left_out=pulled)
    assert all_views.inliers.all() and abs(all_views.point[2]) > 5.0
    assert clear.measurable and not clear.inliers[pulled].any() and clear.inliers[~pulled].all()
    assert abs(clear.point[2]) < 2.0
    # With one view left there is no line to measure.
    one = reconstruct_line(P, seg, left_out=np.arange(12) > 0)
    assert not one.measurable and not one.inliers.any() and np.isinf(one.sigma)
