"""YAML fixtures: errors name the file, the line and the field."""

from __future__ import annotations

import pytest

from hephaestos.domain_db import FixtureError, load_fixture, loads_fixture
from tests.paths import ROOT

BAD = """\
version: 1
workpieces:
  - code: WP-X
    parts:
      - code: G1
        kind: groundplate
        boxes:
          - {min: [0, 0, -10], max: [400, 300, 0]}
      - code: S1
        kind: stiffner
        boxes:
          - {min: [0, 95, 0], max: [400, 105, 80]}
cameras:
  - name: cam
    width: 512
    heigth: 512
    intrinsics: {fx: -3, fy: 800, cx: 255.5, cy: 255.5}
"""


def _problems(text, name="bad.yaml"):
    with pytest.raises(FixtureError) as info:
        loads_fixture(text, source=name)
    return info.value.problems


def test_every_mistake_is_reported_with_file_line_and_field():
    problems = _problems(BAD)
    found = {(p.line, p.field) for p in problems}
    assert (10, "workpieces[0].parts[1].kind") in found
    assert (16, "cameras[0].heigth") in found  # the misspelt key itself
    assert (14, "cameras[0].height") in found  # the missing one: its mapping
    assert (17, "cameras[0].intrinsics.fx") in found
    assert all(p.file == "bad.yaml" for p in problems)
    assert [p.line for p in problems] == sorted(p.line for p in problems)
    text = str(FixtureError(problems))
    assert text.splitlines()[0].startswith("bad.yaml:10:9: ")


def test_error_message_reads_file_line_column_field():
    problems = _problems(BAD)
    kind = next(p for p in problems if p.field.endswith("parts[1].kind"))
    assert str(kind).startswith("bad.yaml:10:9: workpieces[0].parts[1].kind: Input should be")


def test_yaml_syntax_error_names_its_line(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("version: 1\ncameras:\n  - name: a\n    width: [1, 2\n")
    with pytest.raises(FixtureError, match=r"broken\.yaml:\d+:\d+: YAML"):
        load_fixture(path)


def test_duplicate_key_is_an_error_with_a_line():
    problems = _problems("version: 1\nlighting:\n  - name: a\n    name: b\n")
    assert problems[0].line == 4 and "YAML" in problems[0].message


def test_seam_of_an_unknown_part_is_reported_at_its_workpiece():
    text = """\
version: 1
workpieces:
  - code: W
    parts:
      - {code: G1, kind: groundplate, boxes: [{min: [0, 0, -1], max: [1, 1, 0]}]}
    seams:
      - {code: B1, type: butt, parts: [G1, G9], path: [[0, 0, 0], [1, 0, 0]]}
"""
    (problem,) = _problems(text)
    assert problem.line == 3 and problem.field == "workpieces[0]"
    assert "B1" in problem.message and "G9" in problem.message


def test_point_with_two_coordinates_is_located_at_the_point():
    text = "version: 1\nposes:\n  - name: p\n    position: [1, 2]\n    look_at: [0, 0, 0]\n"
    (problem,) = _problems(text)
    assert (problem.line, problem.field) == (4, "poses[0].position")


def test_a_fixture_must_be_a_mapping():
    (problem,) = _problems("- just\n- a list\n")
    assert "mapping" in problem.message


def test_duplicate_names_within_a_kind_are_refused():
    problems = _problems("version: 1\nlighting:\n  - {name: a}\n  - {name: a}\n")
    assert "occur more than once" in problems[0].message


def test_the_error_lines_quoted_in_the_docs_are_what_the_loader_prints():
    from pathlib import Path

    doc = (ROOT / "docs" / "domain_db.md").read_text()
    quoted = [line for line in doc.splitlines() if line.startswith("bad.yaml:")]
    with pytest.raises(FixtureError) as info:
        loads_fixture(BAD, source="bad.yaml")
    printed = str(info.value).splitlines()
    assert len(quoted) == 3
    for line in quoted:
        prefix = line.removesuffix("...")
        assert any(p.startswith(prefix) for p in printed), line


@pytest.mark.parametrize("text, where, said", [
    ("version: 1\nlighting:\n  - {name: a\x00, kind: diffuse}\n", (3, 13), "character #x0000 is not allowed in YAML"),
    ("version: 1\nlighting:\n  - {name: 2001-13-45, kind: diffuse}\n", (3, 12), "month must be in 1..12"),
    ("version: 1\ncameras:\n  - {name: c, width: " + "9" * 5000 + "}\n", (3, 22), "Exceeds the limit (4300 digits)"),
    ("a: &x [1]\nb: *x\n", (1, 4), "anchors and aliases (&x, *x) are not allowed"),
    ("? " * 14 + "\n", (1, 3), "a list or mapping as a mapping key is not allowed"),
    ("version: 1\nworkpieces: " + "[" * 100 + "]" * 100 + "\n", (2, 77), "nested more than 64 deep"),
    ("version: !!int 1\n", (1, 10), "explicit tags (!!int) are not allowed"),
])
def test_every_kind_of_bad_yaml_is_a_fixture_error_at_its_place(text, where, said):
    # A NUL byte raised ruamel's ReaderError, a bad date or a long integer a plain ValueError.
    (problem,) = _problems(text)
    assert (problem.line, problem.column) == where and said in problem.message and problem.message.startswith("YAML: ")


def test_a_fixture_file_over_the_size_limit_is_not_read(tmp_path, monkeypatch):
    from hephaestos.domain_db import fixtures

    path = tmp_path / "big.yaml"
    path.write_text("version: 1\n" + "# padding\n" * 200)
    monkeypatch.setattr(fixtures, "MAX_FIXTURE_BYTES", 1000)
    with pytest.raises(FixtureError, match=r"big\.yaml:1:1: YAML: the file is 2011 bytes, more than the 1000"):
        load_fixture(path)
