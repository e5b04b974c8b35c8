"""The DXF files we write, opened by a real CAD reader: LibreOffice's DXF import, headless, to PNG.

LibreOffice scales a DXF to its extents; with ezdxf's default extents (+-1e20),
or extents without width or height (one straight seam), it drew an empty page
or refused the file. These tests look for the lines' colours where the lines are.
"""

from __future__ import annotations

import shutil
import subprocess

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from hephaestos.app.cli import main
from hephaestos.formats.dxf import save_dxf, save_seams_dxf
from hephaestos.formats.dxf_seams import DxfSeam
from hephaestos.models import Hypothesis
from tests.paths import ROOT

SOFFICE = shutil.which("soffice")
pytestmark = pytest.mark.skipif(SOFFICE is None, reason="LibreOffice (soffice) is not installed: "
                                "apt-get install -y --no-install-recommends libreoffice-draw")


def _render(tmp_path, *dxf_files) -> list[np.ndarray]:
    """The PNG LibreOffice makes of each DXF file (BGR), in a private profile so parallel runs do not collide."""
    out = tmp_path / "png"
    out.mkdir(exist_ok=True)
    profile = (tmp_path / "lo-profile").as_uri()
    cmd = [SOFFICE, f"-env:UserInstallation={profile}", "--headless", "--convert-to", "png", "--outdir", str(out),
           *map(str, dxf_files)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    images = []
    for f in dxf_files:
        image = cv2.imread(str(out / (f.stem + ".png")))
        assert image is not None, f"LibreOffice did not convert {f.name}: {done.stdout} {done.stderr}"
        images.append(image)
    return images


def _pixels(image: np.ndarray, bgr: tuple[int, int, int]) -> np.ndarray:
    """(row, col) of the pixels nearer the colour ``bgr`` than to white or to any other primary (anti-aliasing)."""
    ink = image.astype(int)
    dominant = (ink - ink.min(axis=2, keepdims=True)) > 60  # the channels that stand out of the grey
    want = np.array(bgr) > 0
    return np.argwhere((dominant == want).all(axis=2) & (ink.min(axis=2) < 250 - 60))


def _hypothesis(id, kind, segment, seam):
    return Hypothesis(id=id, kind=kind, refers_to="seam", workpiece="WP-X", seam=seam, seam_type=kind,
                      parts=["S1", "G1"], confidence=0.8, status="confirmed", world_segment_mm=segment)


def test_libreoffice_draws_each_seam_layer_where_its_seam_is(tmp_path):
    hyps = [_hypothesis(1, "fillet", [0.0, 300.0, 0.0, 600.0, 300.0, 0.0], "F1"),
            _hypothesis(2, "butt", [100.0, 0.0, 0.0, 100.0, 400.0, 0.0], "B1")]
    measured = DxfSeam(id=7, kind="", seam=None, parts=[], workpiece="WP-X", confidence=np.nan,
                       start=(300.0, 50.0, 0.0), end=(500.0, 50.0, 0.0), sigma_mm=0.4, line_class="measured")
    path = tmp_path / "seams.dxf"
    save_seams_dxf(path, hyps, [measured])
    [image] = _render(tmp_path, path)
    fillet, butt = _pixels(image, (0, 255, 0)), _pixels(image, (255, 0, 0))  # ACI 3 green, ACI 5 blue
    assert len(fillet) > 100 and len(butt) > 100
    # The fillet seam runs along x (a row of the picture), the butt seam along y (a column).
    assert np.ptp(fillet[:, 0]) <= 3 < np.ptp(fillet[:, 1]) // 10
    assert np.ptp(butt[:, 1]) <= 3 < np.ptp(butt[:, 0]) // 10
    # y up in CAD: the fillet at y = 300 of 0..400 is drawn in the upper half of the butt seam's extent.
    assert butt[:, 0].min() < fillet[0, 0] < butt[:, 0].mean()
    grey = (np.abs(image.astype(int) - 128).max(axis=2) < 40)  # ACI 8, the measured line
    assert grey.sum() > 50


def test_libreoffice_opens_the_dxf_the_commands_write(tmp_path):
    db = tmp_path / "d.sqlite"
    runner = CliRunner()
    assert runner.invoke(main, ["db", "--db", str(db), "init"]).exit_code == 0
    seams = tmp_path / "seams.dxf"
    args = ["hypotheses", str(ROOT / "samples" / "workpiece-stiff.png"), "--workpiece", "WP-STIFF", "--camera",
            "thesis-mx", "--pose", "top-down-1m", "--db", str(db), "--out", str(tmp_path / "h.json"),
            "--dxf", str(seams)]
    result = runner.invoke(main, args)
    assert result.exit_code == 0, result.output
    drawing = tmp_path / "lines.dxf"  # a 2-D line drawing in pixels, its probability layers
    save_dxf(drawing, np.array([[10.0, 20.0, 300.0, 20.0], [10.0, 40.0, 10.0, 200.0]]), np.array([1, 2]),
             np.array([0.9, 0.1]), image_height=240, image_width=320)
    seams_png, drawing_png = _render(tmp_path, seams, drawing)
    assert len(_pixels(seams_png, (0, 255, 0))) > 50  # the one fillet seam F1
    assert len(_pixels(drawing_png, (0, 255, 0))) > 50 and len(_pixels(drawing_png, (0, 0, 255))) > 50  # P100, P000
