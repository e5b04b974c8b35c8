"""Tests of the D2D format (seed 000, 6.7): round trips and malformed files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hephaestos.formats.d2d import D2DError, load_d2d, read_d2d, save_d2d, write_d2d
from hephaestos.models import Line, LineAttributes, LineDrawing, Provenance


def _drawing(n: int = 5, seed: int = 0) -> LineDrawing:
    """A drawing with awkward floats, every kind of attribute and a shared corner."""
    rng = np.random.default_rng(seed)
    lines = []
    for k in range(1, n + 1):
        x1, y1, x2, y2 = (rng.uniform(0, 512, 4) / 3).tolist()
        attributes = LineAttributes(
            grey_mean=float(rng.uniform(0, 255)) / 7,
            grey_variance=0.1 + 0.2,
            orientation=359.99999999999994,
            contrast=1e-300,
            n_pixels=int(rng.integers(9, 900)),
            neighbours=[j for j in (k - 1, k + 1) if 1 <= j <= n],
            straight=bool(k % 2),
            moments=(rng.normal(size=6) * 1e6).tolist(),
            sigma_slope=-0.0,
        )
        lines.append(Line(id=k, x1=x1, y1=y1, x2=x2, y2=y2, attributes=attributes))
    # Line 2 starts where line 1 ends: the vertex is shared.
    lines[1] = lines[1].model_copy(update={"x1": lines[0].x2, "y1": lines[0].y2})
    provenance = Provenance(
        detector="lsr", parameters={"n_sectors": 8, "min_gradient": 0.1, "name": "a b"}, source="a.png",
        source_digest="sha256:" + "0" * 64,
    )
    return LineDrawing(width=512, height=384, lines=lines, provenance=provenance)


def test_round_trip_is_exact_text_and_model():
    drawing = _drawing(40)
    text = write_d2d(drawing)
    again = read_d2d(text)
    assert again == drawing
    assert write_d2d(again) == text
    # Floats are bit-exact, not merely close.
    assert again.lines[3].attributes.moments == drawing.lines[3].attributes.moments
    assert math.copysign(1.0, again.lines[0].attributes.sigma_slope) == -1.0


def test_written_layout_follows_the_thesis():
    text = write_d2d(_drawing(3))
    rows = [row for row in text.splitlines() if not row.startswith("#")]
    split = rows.index("Lines:")
    vertices, records = rows[:split], rows[split + 1 :]
    assert len(vertices) == 5  # 3 lines, 6 endpoints, one shared
    assert all(len(v.split()) == 3 for v in vertices)
    assert records[0].startswith("1 2. ") and records[1].startswith("2 3. ")
    assert "neighbours=1,3" in records[1] and "straight=false" in records[1]
    assert "# image: width=512 height=384" in text


def test_header_gives_back_image_size_and_provenance():
    drawing = _drawing(2)
    again = read_d2d(write_d2d(drawing))
    assert (again.width, again.height) == (512, 384)
    assert again.provenance == drawing.provenance


def test_empty_drawing_and_drawing_without_provenance():
    empty = LineDrawing(width=0, height=0)
    text = write_d2d(empty)
    assert read_d2d(text) == empty and write_d2d(read_d2d(text)) == text
    plain = _drawing(2).model_copy(update={"provenance": None})
    assert read_d2d(write_d2d(plain)) == plain


def test_extra_attributes_survive_with_their_types():
    attributes = LineAttributes(
        grey_mean=3.0, rule="joined", label="two words", quoted='say "x"', number_like="12", empty="",
        count=7, ratio=0.5, flag=True, tags=[1, 2], one=[5], none_list=[], floats=[1.0, 2.5],
    )
    drawing = LineDrawing(width=4, height=4, lines=[Line(id=1, x1=0, y1=0, x2=1, y2=1, attributes=attributes)])
    text = write_d2d(drawing)
    again = read_d2d(text)
    assert again == drawing
    extra = again.lines[0].attributes.model_extra
    assert extra["number_like"] == "12" and extra["one"] == [5] and extra["empty"] == ""
    assert write_d2d(again) == text


def test_foreign_file_without_header_with_comments_blank_lines_and_spaces():
    text = """# drawn by hand
    10 0 0
    20   3.5  4

    30 7 8
    Lines:
    # a comment among the lines
    10 20.
    20 30 . contrast=12 n_pixels=40 neighbours=1, unknown=abc
    """
    drawing = read_d2d(text)
    assert (drawing.width, drawing.height, drawing.provenance) == (0, 0, None)
    assert [line.id for line in drawing.lines] == [1, 2]
    second = drawing.lines[1]
    assert (second.x1, second.y1, second.x2, second.y2) == (3.5, 4.0, 7.0, 8.0)
    assert second.attributes.contrast == 12.0 and second.attributes.n_pixels == 40
    assert second.attributes.neighbours == [1]
    assert second.attributes.model_extra == {"unknown": "abc"}


def test_ids_not_1_to_n_are_renumbered_with_their_neighbours():
    lines = [
        Line(id=7, x1=0, y1=0, x2=1, y2=0, attributes=LineAttributes(neighbours=[3, 12])),
        Line(id=3, x1=0, y1=1, x2=1, y2=1, attributes=LineAttributes(neighbours=[7])),
    ]
    again = read_d2d(write_d2d(LineDrawing(width=2, height=2, lines=lines)))
    assert [line.id for line in again.lines] == [1, 2]
    # 7 -> 1, 3 -> 2; 12 names no line of the drawing and is dropped.
    assert again.lines[0].attributes.neighbours == [2]
    assert again.lines[1].attributes.neighbours == [1]


def test_save_and_load_file(tmp_path):
    drawing = _drawing(4)
    path = tmp_path / "d.d2d"
    save_d2d(drawing, path)
    assert load_d2d(path) == drawing
    assert [p.name for p in tmp_path.iterdir()] == ["d.d2d"]  # no temporary left


def test_writer_refuses_what_d2d_cannot_hold():
    # The contract refuses such a line; one built without validation (as the detector builds them) is refused here.
    bad = LineDrawing(width=1, height=1, lines=[Line.model_construct(id=1, x1=math.nan, y1=0, x2=1, y2=1,
                                                                      attributes=LineAttributes())])
    with pytest.raises(ValueError, match="line id 1: endpoints must be finite"):
        write_d2d(bad)
    nested = Line(id=1, x1=0, y1=0, x2=1, y2=1, attributes=LineAttributes(info={"a": 1}))
    with pytest.raises(ValueError, match="line id 1: attribute 'info' holds a dict"):
        write_d2d(LineDrawing(width=1, height=1, lines=[nested]))


def _error(text: str, source: str = "f.d2d") -> str:
    with pytest.raises(D2DError) as info:
        read_d2d(text, source=source)
    return str(info.value)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            "1 0 0\n2 1 1\n1 2.\n",
            "f.d2d:3: expected a vertex 'number x y', got 2 fields: '1 2.' (is the 'Lines:' line missing?)",
        ),
        ("1 0 0\n2 1 1\n", "f.d2d:2: no 'Lines:' line"),
        ("", "f.d2d:1: no 'Lines:' line"),
        ("1 0 zero\nLines:\n", "f.d2d:1: bad y coordinate 'zero' of vertex 1"),
        ("1 inf 0\nLines:\n", "f.d2d:1: bad x coordinate 'inf'"),
        ("a 0 0\nLines:\n", "f.d2d:1: bad vertex number 'a'"),
        ("1 0 0\n1 2 2\nLines:\n", "f.d2d:2: duplicate vertex number 1 (first declared on line 1)"),
        ("1 0 0\nLines:\n1 2.\n", "f.d2d:3: line refers to vertex 2, which is not declared"),
        ("1 0 0\n2 1 1\nLines:\n1 2\n", "f.d2d:4: missing '.' after the second vertex number: expected '1 2.'"),
        ("1 0 0\n2 1 1\nLines:\n1 2 contrast=3\n", "f.d2d:4: missing '.'"),
        ("1 0 0\nLines:\n2 1.5 2.5\n", "f.d2d:3: vertex 2 declared after 'Lines:'"),
        ("1 0 0\n2 1 1\nLines:\n1 2. contrast\n", "f.d2d:4: bad attribute pair 'contrast': expected name=value"),
        ("1 0 0\n2 1 1\nLines:\n1 2. =3\n", "f.d2d:4: bad attribute pair '=3'"),
        ("1 0 0\n2 1 1\nLines:\n1 2. contrast=high\n", "f.d2d:4: bad value of attribute 'contrast': 'high' is not"),
        ("1 0 0\n2 1 1\nLines:\n1 2. n_pixels=9.5\n", "f.d2d:4: bad value of attribute 'n_pixels': '9.5' is not an"),
        ("1 0 0\n2 1 1\nLines:\n1 2. straight=yes\n", "'yes' is not true or false"),
        ("1 0 0\n2 1 1\nLines:\n1 2. neighbours=1,x\n", "'neighbours': 'x' is not an integer"),
        ("1 0 0\n2 1 1\nLines:\n1 2. mos=1 mos=2\n", "f.d2d:4: attribute 'mos' given twice"),
        ("1 0 0\n2 1 1\nLines:\n1 2. note=\"open\n", "f.d2d:4: bad attribute pair"),
        ("1 0 0\nLines:\nLines:\n", "f.d2d:3: second 'Lines:' line (the first is on line 2)"),
        ("# image: width=ten height=3\nLines:\n", "f.d2d:1: bad image header 'width=ten height=3'"),
        ("# provenance: {\"parameters\": {}}\nLines:\n", "f.d2d:1: bad provenance header: detector: Field required"),
        ("# image: width=1 height=1\n# image: width=1 height=1\nLines:\n", "f.d2d:2: second '# image:' header"),
    ],
)
def test_malformed_files_name_source_line_and_problem(text, expected):
    assert expected in _error(text)


def test_all_problems_are_reported_sorted_by_line():
    message = _error("1 0 0\n1 0 0\nx 1 1\nLines:\n1 9.\n1 1\n")
    assert message.splitlines() == [
        "f.d2d:2: duplicate vertex number 1 (first declared on line 1)",
        "f.d2d:3: bad vertex number 'x': expected a non-negative integer",
        "f.d2d:5: line refers to vertex 9, which is not declared",
        "f.d2d:6: missing '.' after the second vertex number: expected '1 1.'",
    ]


def test_load_d2d_names_the_file(tmp_path):
    path = tmp_path / "bad.d2d"
    path.write_text("1 0 0\n")
    with pytest.raises(D2DError, match=r"bad\.d2d:1: no 'Lines:' line"):
        load_d2d(path)
    binary = tmp_path / "bin.d2d"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(D2DError, match=r"bin\.d2d:1: not a UTF-8 text file"):
        load_d2d(binary)


def test_an_extra_list_with_text_is_refused_where_it_is_not_lost_on_writing():
    # 'foo=a,b' read as the list ['a', 'b'], which D2D cannot write back: refused on reading instead.
    with pytest.raises(D2DError, match=r"<string>:4: bad value of attribute 'foo': 'a,b' is a list with text in it"):
        read_d2d("1 0 0\n2 60 0\nLines:\n1 2. foo=a,b\n")
    quoted = read_d2d('1 0 0\n2 60 0\nLines:\n1 2. foo="a,b" n=1,2 flags=true,false\n')
    assert quoted.lines[0].attributes.model_extra == {"foo": "a,b", "n": [1, 2], "flags": [True, False]}
    assert read_d2d(write_d2d(quoted)) == quoted
