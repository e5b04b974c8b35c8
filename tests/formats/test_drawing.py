"""Tests of drawing files chosen by extension (.json, .d2d)."""

from __future__ import annotations

import pytest

from hephaestos.formats.drawing import DrawingFormatError, load_drawing, write_drawing
from hephaestos.models import Line, LineAttributes, LineDrawing, Provenance


@pytest.fixture
def drawing() -> LineDrawing:
    lines = [
        Line(id=1, x1=0.5, y1=1.25, x2=30.0, y2=1.0 / 3.0, attributes=LineAttributes(contrast=7.5, neighbours=[2])),
        Line(id=2, x1=3.0, y1=4.0, x2=5.0, y2=60.0, attributes=LineAttributes(n_pixels=40, straight=False)),
    ]
    return LineDrawing(width=64, height=64, lines=lines, provenance=Provenance(detector="test", parameters={"a": 1}))


@pytest.mark.parametrize("name", ["d.json", "d.d2d", "D.JSON"])
def test_write_then_load_gives_the_drawing_back(tmp_path, drawing, name):
    path = tmp_path / name
    write_drawing(drawing, path)
    assert load_drawing(path) == drawing


def test_unknown_extension_is_named(tmp_path, drawing):
    with pytest.raises(DrawingFormatError, match=r"d\.dxf: '\.dxf' is not a line drawing format; use \.json or \.d2d"):
        write_drawing(drawing, tmp_path / "d.dxf")
    with pytest.raises(DrawingFormatError, match="no extension is not a line drawing format"):
        load_drawing(tmp_path / "drawing")


def test_json_that_is_no_drawing_names_file_and_field(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{"width": 3, "height": -1}')
    with pytest.raises(DrawingFormatError, match=r"bad\.json: not a line drawing: height: Input should be"):
        load_drawing(path)
