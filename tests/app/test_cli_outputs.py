"""What a person expects of the command line: inputs never overwritten, outputs all written or none,
rule bases of the wrong kind refused (issue 12, item 5)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from hephaestos.app.cli import main


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture()
def scene(tmp_path: Path) -> Path:
    grey = np.full((120, 160), 60, np.uint8)
    grey[30:90, 40:120] = 180
    path = tmp_path / "x.png"
    cv2.imwrite(str(path), (grey + np.random.default_rng(0).normal(0, 3, grey.shape)).clip(0, 255).astype(np.uint8))
    return path


@pytest.fixture()
def drawing(tmp_path: Path) -> Path:
    path = tmp_path / "lines.d2d"
    path.write_text("1 0 0\n2 60 0\n3 0 40\n4 60 40\nLines:\n1 2.\n3 4.\n", encoding="utf-8")
    return path


def test_an_output_that_is_an_input_is_refused_and_the_input_kept(tmp_path, scene, drawing):
    before = scene.read_bytes()
    r = run("detect", scene, "--out", tmp_path / "x.json", "--overlay", scene)
    assert r.exit_code == 2 and "Invalid value for --overlay" in r.output and "is an input of the command" in r.output
    assert scene.read_bytes() == before and not (tmp_path / "x.json").exists()
    text = drawing.read_text()
    r = run("enhance", drawing, "--out", drawing)  # the result as D2D over its own input
    assert r.exit_code == 2 and "Invalid value for --out" in r.output and drawing.read_text() == text
    link = tmp_path / "link.d2d"
    link.symlink_to(drawing)
    assert run("enhance", drawing, "--out", link).exit_code == 2  # the same file by another name


def test_every_output_is_checked_before_any_is_written(tmp_path, scene):
    out = tmp_path / "x.json"
    r = run("detect", scene, "--out", out, "--overlay", tmp_path / "nowhere" / "x.png")
    assert r.exit_code == 2 and "the folder" in r.output and "does not exist" in r.output
    assert not out.exists()  # the drawing used to be written before the overlay failed
    r = run("detect", scene, "--out", out, "--overlay", tmp_path)
    assert r.exit_code == 2 and not out.exists()


def test_outputs_are_written_together(tmp_path, scene):
    r = run("detect", scene, "--out", tmp_path / "x.json", "--overlay", tmp_path / "x-lines.png")
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x-lines.png", "x.json", "x.png"]  # no temporary left


@pytest.mark.parametrize("option, value", [("--sigma", "0"), ("--sectors", "1"), ("--min-pixels", "0"),
                                           ("--min-gradient", "-1")])
def test_a_bad_detector_value_names_its_option_and_writes_nothing(tmp_path, scene, option, value):
    out = tmp_path / "x.json"
    r = run("detect", scene, "--out", out, option, value)
    assert r.exit_code == 2 and f"Invalid value for {option}:" in r.output and f"got {value}" in r.output
    assert not out.exists()


def test_a_rule_base_of_the_wrong_kind_is_refused(tmp_path, drawing):
    out = tmp_path / "o.json"
    r = run("enhance", drawing, "--out", out, "--rules", "potholes")
    assert r.exit_code == 2 and "Invalid value for --rules" in r.output
    assert "rule base 'potholes' is a potholes rule base; enhance needs a lines rule base" in r.output
    assert not out.exists()


def test_a_declared_kind_wins_over_the_targets(tmp_path, drawing):
    rules = tmp_path / "declared.yaml"
    rules.write_text('name: declared\nversion: "1"\nkind: seams\nstages:\n  - name: s\n    rules:\n'
                     "      - id: r\n        when: length < 5\n        then: [reject]\n", encoding="utf-8")
    r = run("enhance", drawing, "--out", tmp_path / "o.json", "--rules", rules)
    assert r.exit_code == 2 and "rule base 'declared' is a seams rule base" in r.output
    rules.write_text(rules.read_text().replace("kind: seams", "kind: lines"))
    assert run("enhance", drawing, "--out", tmp_path / "o.json", "--rules", rules).exit_code == 0
    rules.write_text(rules.read_text().replace("kind: lines", "kind: blobs"))
    r = run("lint", rules)
    assert r.exit_code == 1 and "'kind' of the rule base: expected one of 'lines', 'seams' or 'potholes'" in r.output
