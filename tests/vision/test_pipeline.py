"""End-to-end tests of detect_image and ``hephaestos detect`` on a generated step edge."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from hephaestos.app.cli import main
from hephaestos.formats.d2d import load_d2d, write_d2d
from hephaestos.models import LineDrawing
from hephaestos.vision.imageio import image_digest
from hephaestos.vision.pipeline import detect_image
from hephaestos.vision.preprocess import ImageRefused


def _step_edge(seed: int = 0, *, size: int = 64, contrast: float = 20.0, mean: float = 110.0) -> np.ndarray:
    """A vertical step edge at x = 31.5 (dark left), blurred, with noise sigma 2."""
    x = np.arange(size) - (size / 2 - 0.5)
    profile = mean + contrast * (0.5 + 0.5 * np.tanh(x / 1.2))
    image = np.tile(profile, (size, 1)) + np.random.default_rng(seed).normal(0, 2, (size, size))
    return np.clip(np.round(image), 0, 255).astype(np.uint8)


@pytest.fixture
def frames(tmp_path):
    paths = []
    for k in range(2):
        path = tmp_path / f"frame{k}.png"
        cv2.imwrite(str(path), _step_edge(k))
        paths.append(path)
    return paths


def _longest(ends: np.ndarray) -> np.ndarray:
    return ends[np.argmax(np.hypot(ends[:, 2] - ends[:, 0], ends[:, 3] - ends[:, 1]))]


def test_survey_image_finds_the_step_edge_and_records_what_it_did(frames):
    survey = detect_image(frames)
    assert survey.frames == 2 and survey.source == f"{frames[0]}, {frames[1]}"
    x1, y1, x2, y2 = _longest(survey.detection.endpoints)
    assert abs(x1 - 31.5) < 1 and abs(x2 - 31.5) < 1 and abs(y2 - y1) > 50
    assert survey.report.stretched == "linear" and survey.report.filter == "gaussian"
    assert survey.source_digest == image_digest(survey.raw)
    drawing = survey.to_drawing()
    parameters = drawing.provenance.parameters
    assert parameters["frames"] == 2 and parameters["preprocess"]["stretched"] == "linear"
    assert parameters["min_region_pixels"] == 9
    assert drawing.provenance.source_digest == survey.source_digest
    detection, report = survey  # unpacks as the (Detection, report) pair
    assert detection is survey.detection and report is survey.report


def test_survey_image_passes_detector_and_preprocess_options():
    survey = detect_image(_step_edge(), filter="median", stretch="none", n_sectors=8, min_region_pixels=20)
    assert survey.report.filter == "median" and survey.report.stretched is None
    assert survey.detection.parameters["n_sectors"] == 8 and survey.source is None


def test_survey_image_refusal_names_the_file(tmp_path):
    path = tmp_path / "dark.png"
    cv2.imwrite(str(path), _step_edge(mean=2.0, contrast=6.0))
    with pytest.raises(ImageRefused, match=r"dark\.png: image too dark to survey: mean grey") as info:
        detect_image(path)
    assert info.value.reason == "dark"


def test_detect_command_writes_d2d_and_overlay(tmp_path, frames):
    out, overlay = tmp_path / "lines.d2d", tmp_path / "lines.png"
    result = CliRunner().invoke(
        main, ["detect", str(frames[0]), str(frames[1]), "--out", str(out), "--overlay", str(overlay)]
    )
    assert result.exit_code == 0, result.output
    assert "from 2 frame(s)" in result.output
    drawing = load_d2d(out)
    assert (drawing.width, drawing.height) == (64, 64) and drawing.provenance.parameters["frames"] == 2
    assert write_d2d(drawing) == out.read_text()  # the detector's drawing round-trips exactly
    assert drawing == detect_image(frames).to_drawing()
    ends = np.array([[ln.x1, ln.y1, ln.x2, ln.y2] for ln in drawing.lines])
    assert abs(_longest(ends)[0] - 31.5) < 1
    picture = cv2.imread(str(overlay), cv2.IMREAD_COLOR)
    assert picture.shape == (64, 64, 3)
    assert (picture[:, 30:34] != picture[:, 30:34, :1]).any()  # coloured pixels along the edge


def test_detect_command_writes_json_with_options(tmp_path, frames):
    out = tmp_path / "lines.json"
    args = ["detect", str(frames[0]), "--out", str(out), "--stretch", "equalize", "--filter", "median",
            "--sectors", "8", "--min-pixels", "12", "--min-gradient", "1.5"]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    drawing = LineDrawing.model_validate_json(out.read_text())
    parameters = drawing.provenance.parameters
    assert parameters["n_sectors"] == 8 and parameters["min_region_pixels"] == 12
    assert parameters["min_gradient"] == 1.5
    assert parameters["preprocess"]["stretched"] == "equalize" and parameters["preprocess"]["filter"] == "median"
    assert json.loads(out.read_text())["lines"][0]["id"] == 1


def test_detect_command_usage_errors_name_the_extension(tmp_path, frames):
    result = CliRunner().invoke(main, ["detect", str(frames[0]), "--out", str(tmp_path / "x.txt")])
    assert result.exit_code == 2 and "'.txt' is not a line drawing format" in result.output
    result = CliRunner().invoke(
        main, ["detect", str(frames[0]), "--out", str(tmp_path / "x.d2d"), "--overlay", str(tmp_path / "o.jpg")]
    )
    assert result.exit_code == 2 and "o.jpg: the overlay is written as PNG" in result.output
    assert not (tmp_path / "x.d2d").exists()


def test_detect_command_refuses_a_dark_image_with_exit_1(tmp_path):
    path = tmp_path / "dark.png"
    cv2.imwrite(str(path), _step_edge(mean=2.0, contrast=6.0))
    out = tmp_path / "x.d2d"
    result = CliRunner().invoke(main, ["detect", str(path), "--out", str(out)])
    assert result.exit_code == 1
    assert "dark.png: image too dark to survey: mean grey" in result.output and "more light" in result.output
    assert not out.exists()
    result = CliRunner().invoke(main, ["detect", str(path), "--out", str(out), "--no-check"])
    assert result.exit_code == 0, result.output


def test_detect_command_bad_files_exit_1_naming_them(tmp_path, frames):
    result = CliRunner().invoke(main, ["detect", str(tmp_path / "none.png"), "--out", str(tmp_path / "x.d2d")])
    assert result.exit_code == 1 and "none.png: no such image file" in result.output
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), _step_edge(size=32))
    result = CliRunner().invoke(main, ["detect", str(frames[0]), str(small), "--out", str(tmp_path / "x.d2d")])
    assert result.exit_code == 1 and "small.png: frame size 32x32 differs" in result.output
    result = CliRunner().invoke(
        main, ["detect", str(frames[0]), "--out", str(tmp_path / "x.d2d"), "--sectors", "1"]
    )
    # a bad option value is a usage error naming the option (tests/app/test_cli_outputs.py)
    assert result.exit_code == 2 and "Invalid value for --sectors" in result.output and "n_sectors" in result.output
