"""Camera geometry against values computed by hand (seed 000, 2.2; seed 001, 3-1; seed 002, 2.11)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from hephaestos.domain_db import Camera, PinholeCamera, Pose, bundled_fixture, look_at_rotation

FT = 304.8


def _bundled(camera: str, pose: str) -> PinholeCamera:
    f = bundled_fixture()
    cams = {c.name: c for c in f.cameras}
    poses = {p.name: p for p in f.poses}
    return PinholeCamera.from_records(cams[camera], poses[pose])


def _simple(fx=1000.0, fy=1000.0, cx=255.5, cy=255.5, skew=0.0, size=(512, 512), **distortion) -> Camera:
    return Camera(name="c", width=size[0], height=size[1],
                  intrinsics={"fx": fx, "fy": fy, "cx": cx, "cy": cy, "skew": skew}, distortion=distortion)


def test_top_down_point_lands_on_the_hand_computed_pixel():
    pose = Pose(name="p", position=(100.0, 50.0, 1000.0), look_at=(100.0, 50.0, 0.0), up=(0.0, 1.0, 0.0))
    cam = PinholeCamera.from_records(_simple(fx=800.0, fy=900.0, cx=255.5, cy=200.5), pose)
    # 30 mm right (+x) and 20 mm "up" (+y) of the axis, 1000 mm below the camera:
    # u = 255.5 + 800 * 30 / 1000, v = 200.5 - 900 * 20 / 1000.
    uv = cam.project([[130.0, 70.0, 0.0], [100.0, 50.0, 0.0], [130.0, 70.0, 500.0]])
    np.testing.assert_allclose(uv, [[279.5, 182.5], [255.5, 200.5], [255.5 + 48.0, 200.5 - 36.0]], atol=1e-9)


def test_thesis_model_matches_its_own_formula_2_5():
    cam = _bundled("thesis-mx", "top-down-1m")
    thesis = {c.name: c for c in bundled_fixture().cameras}["thesis-mx"].thesis
    f, v = thesis.focal_length_mm, thesis.object_distance_mm
    # Eq. (2.5)/(2.6): x_i = kx f / (v - f) x_p + I0 for a point at the object distance v.
    xp, yp = 50.0, 30.0
    xi = thesis.kx_px_per_mm * f / (v - f) * xp + thesis.optical_axis_px[0]
    yi = thesis.ky_px_per_mm * f / (v - f) * yp + thesis.optical_axis_px[1]
    # The camera is at z = 1000 = v over (300, 200); world +y is image up.
    uv = cam.project([[300.0 + xp, 200.0 - yp, 0.0]])[0]
    np.testing.assert_allclose(uv, [xi, yi], atol=1e-9)
    assert xi == pytest.approx(255.5 + 58.1818181818 * 16 / 984 * 50)


def test_seed_001_tilted_camera_hand_computed():
    cam = _bundled("bearcat-pothole", "bearcat-4ft-12ft")
    h = 4 * FT
    # Eq. (3-1): the optical axis is tilted atan(12/4) = 71.57 degrees from the vertical.
    assert math.degrees(math.acos(-cam.R[2, 2])) == pytest.approx(math.degrees(math.atan(3.0)))
    # 12 ft ahead: the principal point. 6 ft ahead: tan(theta - atan(1.5)) = 1.5 / 5.5 below it.
    # 2 ft to the right at 6 ft: depth along the axis is 5.5 h / sqrt(10).
    pts = np.array([[0.0, 12 * FT, 0.0], [0.0, 6 * FT, 0.0], [2 * FT, 6 * FT, 0.0]])
    want = np.array([[127.5, 127.5], [127.5, 127.5 + 256 * 1.5 / 5.5],
                     [127.5 + 256 * (2 * FT) * math.sqrt(10) / (5.5 * h), 127.5 + 256 * 1.5 / 5.5]])
    np.testing.assert_allclose(cam.project(pts), want, atol=1e-9)
    np.testing.assert_allclose(cam.back_project_to_plane(want, z=0.0), pts, atol=1e-9)


def test_back_projection_to_a_raised_plane_and_beyond_the_horizon():
    cam = _bundled("bearcat-pothole", "bearcat-4ft-12ft")
    top = np.array([[150.0, 2000.0, 10.0], [-80.0, 2500.0, 10.0]])
    np.testing.assert_allclose(cam.back_project_to_plane(cam.project(top), z=10.0), top, atol=1e-9)
    sky = cam.back_project_to_plane([[127.5, 0.0]], z=0.0)  # above the horizon: the ray never meets the ground
    assert np.isnan(sky).all()
    behind = cam.project([[0.0, -1000.0, 0.0]])
    assert np.isnan(behind).all()


def test_look_at_axes_are_right_handed_and_image_up_is_up():
    R = look_at_rotation([0, 0, 10], [0, 50, 0])
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[0], [1.0, 0.0, 0.0], atol=1e-12)  # looking along +y, +x is to the right
    assert R[1, 2] < 0  # image down points toward world -z
    # Straight down without an 'up': +y is image up.
    np.testing.assert_allclose(look_at_rotation([0, 0, 10], [0, 0, 0]), [[1, 0, 0], [0, -1, 0], [0, 0, -1]],
                               atol=1e-12)


def test_rotation_pose_equals_look_at_pose():
    look = Pose(name="a", position=(10.0, -20.0, 900.0), look_at=(40.0, 300.0, 0.0))
    R = look_at_rotation(look.position, look.look_at)
    rot = Pose(name="b", position=look.position, rotation=[tuple(r) for r in R.tolist()])
    cam_a = PinholeCamera.from_records(_simple(), look)
    cam_b = PinholeCamera.from_records(_simple(), rot)
    pts = np.array([[0.0, 200.0, 0.0], [55.0, 310.0, 20.0]])
    np.testing.assert_allclose(cam_a.project(pts), cam_b.project(pts), atol=1e-9)


def test_skew_shifts_u_by_skew_times_normalised_y():
    pose = Pose(name="p", position=(0.0, 0.0, 1000.0), look_at=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0))
    cam = PinholeCamera.from_records(_simple(skew=5.0), pose)
    # Normalised (0.1, -0.05): u = 1000 * 0.1 + 5 * (-0.05) + 255.5.
    np.testing.assert_allclose(cam.project([[100.0, 50.0, 0.0]]), [[355.25, 205.5]], atol=1e-9)


def test_distortion_matches_an_independent_implementation():
    # OpenCV's projectPoints uses the same k1 k2 p1 p2 model (without skew).
    cam_rec = _simple(fx=380.60892, fy=378.42038, cx=153.27998, cy=119.84683, size=(320, 240),
                      k1=-0.25888, k2=0.36657, p1=0.0011, p2=0.00005)
    pose = Pose(name="p", position=(0.0, 0.0, 0.0), rotation=((1, 0, 0), (0, 1, 0), (0, 0, 1)))
    cam = PinholeCamera.from_records(cam_rec, pose)
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(-300, 300, 50), rng.uniform(-250, 250, 50), rng.uniform(600, 900, 50)])
    ref, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.K, np.array([-0.25888, 0.36657, 0.0011, 0.00005]))
    np.testing.assert_allclose(cam.project(pts), ref.reshape(-1, 2), atol=1e-9)


def test_undistortion_inverts_distortion_to_a_micro_pixel():
    cam = _bundled("dtu-calibrated", "top-down-1m")
    u, v = np.meshgrid(np.linspace(-0.5, 319.5, 41), np.linspace(-0.5, 239.5, 31))
    pixels = np.column_stack([u.ravel(), v.ravel()])
    ideal = cam.undistort_points(pixels)
    assert np.abs(cam.distort_points(ideal) - pixels).max() < 1e-6
    assert np.abs(cam.undistort_points(cam.distort_points(pixels)) - pixels).max() < 1e-6
    # The lens of seed 002 moves the corners by pixels, not by rounding noise.
    assert np.abs(ideal - pixels).max() > 5.0


def test_back_projection_undoes_distortion():
    cam = _bundled("dtu-calibrated", "top-down-1m")
    pts = np.array([[300.0, 200.0, 0.0], [400.0, 280.0, 0.0], [180.0, 90.0, 0.0]])
    np.testing.assert_allclose(cam.back_project_to_plane(cam.project(pts), z=0.0), pts, atol=1e-6)


def test_project_segments_clips_to_the_image_and_to_the_front():
    pose = Pose(name="p", position=(0.0, 0.0, 1000.0), look_at=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0))
    cam = PinholeCamera.from_records(_simple(), pose)
    segs = np.array([
        [[-1000.0, 0.0, 0.0], [1000.0, 0.0, 0.0]],  # crosses the whole view: clipped at both sides
        [[0.0, 0.0, 0.0], [100.0, 0.0, 0.0]],  # inside
        [[5000.0, 0.0, 0.0], [6000.0, 0.0, 0.0]],  # outside
        [[0.0, 0.0, 500.0], [0.0, 0.0, 2000.0]],  # passes the camera: only the part in front is kept
    ])
    out = cam.project_segments(segs)
    assert out.index.tolist() == [0, 1, 3]
    np.testing.assert_allclose(out.pixels[0], [[-0.5, 255.5], [511.5, 255.5]], atol=1e-9)
    np.testing.assert_allclose(out.t[0], [0.5 - 256 / 2000, 0.5 + 256 / 2000], atol=1e-12)
    np.testing.assert_allclose(out.pixels[1], [[255.5, 255.5], [355.5, 255.5]], atol=1e-9)
    np.testing.assert_allclose(out.t[2], [0.0, 499.0 / 1500.0], atol=1e-12)


def test_camera_from_rotation_and_translation():
    cam = _bundled("bearcat-pothole", "bearcat-4ft-12ft")
    again = PinholeCamera.from_matrices(cam.width, cam.height, cam.K, cam.R, cam.t, cam.distortion)
    np.testing.assert_allclose(again.C, cam.C, atol=1e-9)
    pts = np.array([[10.0, 2000.0, 0.0]])
    np.testing.assert_allclose(again.project(pts), cam.project(pts), atol=1e-9)
    np.testing.assert_allclose(cam.P @ np.array([10.0, 2000.0, 0.0, 1.0]) / (cam.P @ [10.0, 2000.0, 0.0, 1.0])[2],
                               [*cam.project(pts)[0], 1.0], atol=1e-9)


def test_pixels_the_lens_cannot_produce_undistort_to_nan():
    # k1 = -0.5 alone: r (1 - 0.5 r^2) is largest, 0.544, at r = 0.816; no ideal point lands beyond.
    pose = Pose(name="p", position=(0.0, 0.0, 1000.0), look_at=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0))
    cam = PinholeCamera.from_records(_simple(k1=-0.5), pose)
    out = cam.undistort_points([[255.5 + 500.0, 255.5], [255.5 + 600.0, 255.5]])
    assert np.isfinite(out[0]).all() and np.isnan(out[1]).all()
    assert abs(cam.distort_points(out[:1])[0, 0] - 755.5) < 1e-6
