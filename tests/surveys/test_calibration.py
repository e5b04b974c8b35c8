"""Camera calibration from chessboard images: a good one meets the issue's tolerances, a bad one is refused,
and the record with its report goes through the database and its fixtures unchanged."""

from __future__ import annotations

import sqlite3
from datetime import datetime, timezone

import cv2
import numpy as np
import pytest

from hephaestos.domain_db import Camera, Chessboard, DomainDB, Fixture, bundled_fixture, dumps_fixture, loads_fixture
from hephaestos.domain_db.schema import MIGRATIONS, SCHEMA_VERSION, _statements
from hephaestos.simulation.chessboard import render_chessboard, render_chessboard_views
from hephaestos.surveys._calibration_refine import refine
from hephaestos.surveys.calibration import CalibrationRefused, board_points, calibrate_camera, reproject_view

DTU = next(c for c in bundled_fixture().cameras if c.name == "dtu-calibrated")
BOARD = Chessboard(cols=9, rows=7, square_mm=20)
DATE = datetime(2026, 5, 2, 10, 30, tzinfo=timezone.utc)


@pytest.fixture(scope="module")
def views():
    return render_chessboard_views(DTU, BOARD, 10, seed=21, noise=2.0, blur=0.8, fill=(0.5, 0.9))


@pytest.fixture(scope="module")
def images(views):
    return [(f"view-{k:02d}.png", v.image) for k, v in enumerate(views)]


@pytest.fixture(scope="module")
def result(images):
    return calibrate_camera(images, BOARD, name="gantry", date=DATE)


def test_a_good_calibration_meets_the_parameter_tolerances(result):
    truth, got = DTU.intrinsics, result.camera.intrinsics
    assert abs(got.fx - truth.fx) / truth.fx < 0.005 and abs(got.fy - truth.fy) / truth.fy < 0.005
    assert abs(got.cx - truth.cx) < 1.0 and abs(got.cy - truth.cy) < 1.0
    assert abs(result.camera.distortion.k1 - DTU.distortion.k1) < 0.01
    assert got.skew == 0.0 and result.report.std.skew is None
    report = result.report
    assert report.rms_px < 0.2 and report.images_used == len(report.images) == 10 - len(report.rejected)
    assert report.board == BOARD and report.date == DATE
    assert result.camera.width == 320 and result.camera.height == 240
    assert result.camera.description.startswith(f"Calibrated from {report.images_used} images of a 9x7 chessboard")


def test_each_image_error_is_that_of_the_stored_record(result):
    report = result.report
    for view, corners in zip(report.images, result.views):
        assert view.name == corners.name
        err = np.linalg.norm(reproject_view(result.camera, view, BOARD) - corners.detected, axis=1)
        assert np.sqrt((err ** 2).mean()) == pytest.approx(view.rms_px, rel=1e-9)
        assert err.max() == pytest.approx(view.max_px, rel=1e-9)
        np.testing.assert_allclose(corners.reprojected, reproject_view(result.camera, view, BOARD))
    squares = [v.rms_px ** 2 for v in report.images]
    assert report.rms_px == pytest.approx(np.sqrt(np.mean(squares)), rel=1e-9)


def test_the_standard_deviations_are_opencvs_and_our_refinement_gives_the_same(images, result):
    used = [c.detected for c in result.views]
    obj = board_points(BOARD).astype(np.float32)
    _, K, dist, rvecs, tvecs, std, _, _ = cv2.calibrateCameraExtended(
        [obj] * len(used), [c.astype(np.float32).reshape(-1, 1, 2) for c in used], (320, 240), None, None,
        flags=cv2.CALIB_FIX_K3)
    s = result.report.std
    np.testing.assert_allclose([s.fx, s.fy, s.cx, s.cy, s.k1, s.k2, s.p1, s.p2], std.ravel()[:8], rtol=1e-9)
    # The Levenberg-Marquardt refinement with the skew held: the same minimum, the same deviations.
    K2, d2, *_, std2 = refine(board_points(BOARD), used, K, dist.ravel()[:4],
                              [r.ravel() for r in rvecs], [t.ravel() for t in tvecs], skew=False)
    np.testing.assert_allclose(K2, K, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose([std2.fx, std2.fy, std2.cx, std2.cy, std2.k1], std.ravel()[[0, 1, 2, 3, 4]], rtol=1e-6)


def test_skew_is_fitted_when_asked():
    skewed = DTU.model_copy(update={"intrinsics": DTU.intrinsics.model_copy(update={"skew": 3.0})})
    views = render_chessboard_views(skewed, BOARD, 8, seed=5, noise=1.0, fill=(0.5, 0.9))
    named = [(f"s{k}.png", v.image) for k, v in enumerate(views)]
    fitted = calibrate_camera(named, BOARD, name="skewed", skew=True, date=DATE)
    held = calibrate_camera(named, BOARD, name="skewed", date=DATE)
    assert fitted.camera.intrinsics.skew == pytest.approx(3.0, abs=0.3)
    assert 0 < fitted.report.std.skew < 0.3
    assert fitted.report.rms_px < held.report.rms_px
    assert abs(fitted.camera.intrinsics.fx - 380.60892) / 380.60892 < 0.005


def test_too_few_boards_found_is_refused_naming_each_image(images, tmp_path):
    blank = np.full((240, 320), 120, np.uint8)
    named = images[:3] + [("empty-1.png", blank), ("empty-2.png", blank)]
    with pytest.raises(CalibrationRefused) as info:
        calibrate_camera(named, BOARD, name="gantry")
    exc = info.value
    assert exc.code == "too-few-images" and exc.report is None
    text = str(exc)
    assert "too few usable images: 3 of 5 (at least 5 needed)" in text
    assert "empty-1.png: board not found: no 8 x 6 grid of inner corners" in text and "empty-2.png" in text
    assert [r.name for r in exc.rejected] == ["empty-1.png", "empty-2.png"]


def test_a_board_too_oblique_is_left_out_with_its_tilt(images):
    a = np.radians(62.0)
    R = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(a), -np.sin(a)], [0.0, np.sin(a), np.cos(a)]])
    centre = np.array([3.5, 2.5, 0.0]) * BOARD.square_mm
    steep = render_chessboard(DTU, BOARD, R, np.array([0.0, 0.0, 330.0]) - R @ centre, seed=2)
    got = calibrate_camera(images + [("steep.png", steep.image)], BOARD, name="g", max_tilt_deg=50.0)
    (rejected,) = [r for r in got.report.rejected if r.name == "steep.png"]
    assert rejected.reason.startswith("board too oblique: tilted 6")
    assert "(limit 50 deg)" in rejected.reason
    assert "steep.png" not in {v.name for v in got.report.images}
    assert all(v.tilt_deg <= 50.0 for v in got.report.images)
    assert got.report.max_tilt_deg == 50.0


def test_an_rms_above_the_limit_is_refused_with_the_worst_images(images):
    with pytest.raises(CalibrationRefused) as info:
        calibrate_camera(images, BOARD, name="gantry", max_rms_px=0.01)
    assert info.value.code == "rms-too-high" and info.value.report is not None
    assert "is above 0.01 px; worst images: view-" in str(info.value)


def test_boards_facing_the_camera_leave_the_focal_length_undetermined():
    flat = render_chessboard_views(DTU, BOARD, 6, seed=4, tilt_deg=(0.0, 2.0), fill=(0.5, 0.9))
    with pytest.raises(CalibrationRefused) as info:
        calibrate_camera([(f"f{k}", v.image) for k, v in enumerate(flat)], BOARD, name="flat")
    assert info.value.code == "undetermined"
    assert "0 of 6 boards are turned more than 5 deg from facing the camera" in str(info.value)


def test_input_errors_name_the_image(images, tmp_path):
    with pytest.raises(ValueError, match=r"small\.png: 160x120 px, but view-00\.png is 320x240"):
        calibrate_camera(images[:5] + [("small.png", np.zeros((120, 160), np.uint8))], BOARD, name="g")
    with pytest.raises(ValueError, match=r"given more than once"):
        calibrate_camera(images[:5] + images[:1], BOARD, name="g")
    with pytest.raises(ValueError, match="camera name 'bad name'"):
        calibrate_camera(images, BOARD, name="bad name")
    from hephaestos.vision.imageio import ImageError

    broken = tmp_path / "broken.png"
    broken.write_bytes(b"not a png")
    with pytest.raises(ImageError, match="broken.png"):
        calibrate_camera([broken], BOARD, name="g")


def test_image_files_are_read_and_named_as_given(views, tmp_path):
    paths = []
    for k, view in enumerate(views[:6]):
        paths.append(tmp_path / f"b{k}.png")
        cv2.imwrite(str(paths[-1]), view.image)
    got = calibrate_camera(paths, BOARD, name="files")
    assert [v.name for v in got.report.images] == [str(p) for p in paths if str(p) in
                                                   {v.name for v in got.report.images}]
    assert {v.name for v in got.report.images} | {r.name for r in got.report.rejected} == {str(p) for p in paths}


def test_the_record_round_trips_through_the_database_and_the_fixture_format(result, tmp_path):
    with DomainDB(tmp_path / "d.sqlite") as db:
        db.put(result.camera)
        back = db.camera("gantry")
        assert back == result.camera
        assert back.calibration.images[0].rotation == result.report.images[0].rotation  # bit for bit
        exported = db.export()
    text = dumps_fixture(exported)
    assert "calibration:" in text and "rms_px:" in text
    again = loads_fixture(text)
    assert again.cameras == [result.camera]
    with DomainDB(tmp_path / "e.sqlite") as db:
        db.import_fixture(again)
        assert db.camera("gantry") == result.camera


def test_records_without_a_report_load_and_dump_as_before(tmp_path):
    bundled = bundled_fixture()
    assert all(c.calibration is None for c in bundled.cameras)
    assert "calibration" not in dumps_fixture(Fixture(cameras=bundled.cameras))
    with pytest.raises(ValueError, match="a calibration report goes with 'intrinsics'"):
        thesis = next(c for c in bundled.cameras if c.name == "thesis-mx")
        Camera(**{**thesis.model_dump(), "calibration": _report_of(thesis)})


def _report_of(camera):
    return {"date": DATE, "board": BOARD, "rms_px": 0.1, "images_used": 1, "max_rms_px": 0.5, "max_tilt_deg": 60,
            "images": [{"name": "a.png", "rms_px": 0.1, "max_px": 0.2, "tilt_deg": 30, "rotation": [0, 0, 0],
                        "translation_mm": [0, 0, 500]}],
            "std": {"fx": 0.1, "fy": 0.1, "cx": 0.1, "cy": 0.1, "k1": 0, "k2": 0, "p1": 0, "p2": 0}}


def test_a_version_3_database_is_migrated_and_its_cameras_have_no_report(tmp_path):
    path = tmp_path / "v3.sqlite"
    conn = sqlite3.connect(path, isolation_level=None)
    for script in MIGRATIONS[:3]:
        for statement in _statements(script):
            conn.execute(statement)
    conn.execute("UPDATE schema_version SET version = 3")
    conn.execute("INSERT INTO cameras (name, width, height, model, fx, fy, cx, cy, skew, k1) "
                 "VALUES ('old', 320, 240, 'pinhole', 400, 400, 159.5, 119.5, 0, -0.2)")
    conn.close()
    with DomainDB(path) as db:
        old = db.camera("old")
        assert old.calibration is None and old.distortion.k1 == -0.2
    conn = sqlite3.connect(path)
    assert conn.execute("SELECT version FROM schema_version").fetchone() == (SCHEMA_VERSION,)
    conn.close()
