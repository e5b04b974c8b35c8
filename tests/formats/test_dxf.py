"""Tests of the 2-D DXF writer and reader."""

from __future__ import annotations

import ezdxf
import numpy as np
import pytest
from ezdxf import recover

from hephaestos.formats.dxf import APPID, DXFError, load_dxf, save_drawing_dxf, save_dxf
from hephaestos.models import Line, LineDrawing


@pytest.fixture
def lines() -> np.ndarray:
    return np.array([[0.0, 0.0, 10.0, 0.0], [0.1, 5.25, 7.7, 99.0], [3.0, 4.0, 3.0, 90.5], [1, 2, 3, 4.0]])


def test_round_trip_with_probabilities(tmp_path, lines):
    path = tmp_path / "d.dxf"
    ids = np.array([4, 9, 1, 2])
    p = np.array([1.0, 0.75, 0.5, 0.0])
    save_dxf(path, lines, ids, p, image_height=100, image_width=120)
    back = load_dxf(path)
    np.testing.assert_allclose(back.endpoints, lines, atol=1e-9)
    np.testing.assert_array_equal(back.ids, ids)
    np.testing.assert_array_equal(back.probabilities, p)
    assert back.layers == ["P100", "P075", "P050", "P000"]
    assert (back.image_height, back.image_width) == (100, 120)


def test_y_is_flipped_so_cad_has_y_up(tmp_path, lines):
    path = tmp_path / "d.dxf"
    save_dxf(path, lines, np.arange(1, 5), image_height=100)
    entity = ezdxf.readfile(path).modelspace().query("LINE")[1]
    assert entity.dxf.start.y == pytest.approx(99 - 5.25) and entity.dxf.end.y == pytest.approx(0.0)
    assert entity.dxf.start.x == pytest.approx(0.1)


def test_without_probabilities_one_layer_and_ids_in_xdata(tmp_path, lines):
    path = tmp_path / "d.dxf"
    save_dxf(path, lines, np.arange(1, 5), image_height=100)
    back = load_dxf(path)
    assert back.probabilities is None and set(back.layers) == {"LINES"}
    doc = ezdxf.readfile(path)
    assert [layer.dxf.name for layer in doc.layers if layer.dxf.name not in ("0", "Defpoints")] == ["LINES"]
    tags = list(doc.modelspace().query("LINE")[2].get_xdata(APPID))
    assert tags == [(1071, 3)]


def test_file_opens_clean_with_ezdxf_recover_and_readfile(tmp_path, lines):
    path = tmp_path / "d.dxf"
    save_dxf(path, lines, np.arange(1, 5), [0.9, 0.3, 0.6, np.nan], image_height=100)
    doc, auditor = recover.readfile(path)
    assert not auditor.has_errors and not auditor.has_fixes
    assert len(doc.modelspace().query("LINE")) == 4
    assert not ezdxf.readfile(path).audit().has_errors
    back = load_dxf(path)
    assert np.isnan(back.probabilities[3]) and back.layers[3] == "P000"
    assert [p.name for p in tmp_path.iterdir()] == ["d.dxf"]


def test_save_drawing_dxf_uses_the_drawing(tmp_path):
    drawing = LineDrawing(
        width=64, height=48, lines=[Line(id=3, x1=1, y1=2, x2=30, y2=40), Line(id=8, x1=5, y1=5, x2=6, y2=47)]
    )
    path = tmp_path / "d.dxf"
    save_drawing_dxf(path, drawing, np.array([0.5, 1.0]))
    back = load_dxf(path)
    assert back.ids.tolist() == [3, 8] and back.image_height == 48 and back.image_width == 64
    np.testing.assert_allclose(back.endpoints, [[1, 2, 30, 40], [5, 5, 6, 47]])


def test_empty_drawing(tmp_path):
    path = tmp_path / "e.dxf"
    save_dxf(path, np.zeros((0, 4)), np.zeros(0, np.int64), image_height=10)
    back = load_dxf(path)
    assert back.endpoints.shape == (0, 4) and back.ids.shape == (0,)


def test_bad_input_and_bad_files_name_the_file(tmp_path, lines):
    path = tmp_path / "d.dxf"
    with pytest.raises(DXFError, match=r"d\.dxf: ids must be 4 integers"):
        save_dxf(path, lines, np.arange(3), image_height=100)
    with pytest.raises(DXFError, match="probabilities must be 4 numbers"):
        save_dxf(path, lines, np.arange(4), [1.0], image_height=100)
    with pytest.raises(DXFError, match="image_height must be a positive integer"):
        save_dxf(path, lines, np.arange(4), image_height=0)
    with pytest.raises(DXFError, match=r"\(n, 4\)"):
        save_dxf(path, lines[:, :3], np.arange(4), image_height=10)
    assert not path.exists()
    with pytest.raises(DXFError, match=r"missing\.dxf: no such DXF file"):
        load_dxf(tmp_path / "missing.dxf")
    junk = tmp_path / "junk.dxf"
    junk.write_text("this is not dxf\n")
    with pytest.raises(DXFError, match=r"junk\.dxf: not a valid DXF file"):
        load_dxf(junk)


def test_foreign_lines_without_id_are_an_error(tmp_path):
    doc = ezdxf.new()
    doc.modelspace().add_line((0, 0), (1, 1))
    path = tmp_path / "foreign.dxf"
    doc.saveas(path)
    with pytest.raises(DXFError, match=r"foreign\.dxf: no HEPHAESTOS_IMAGE_HEIGHT"):
        load_dxf(path)
    with pytest.raises(DXFError, match=r"foreign\.dxf: LINE #\w+ on layer 0 has no HEPHAESTOS id"):
        load_dxf(path, image_height=10)
