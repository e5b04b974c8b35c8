"""The rule tester (hephaestos test): the bundled tests pass and cover every rule; failures, errors and coverage output."""

from __future__ import annotations

import json
import textwrap
import xml.etree.ElementTree as ET

import jsonschema
import pytest
from click.testing import CliRunner
from ruamel.yaml import YAML

from hephaestos.app.cli import main
from hephaestos.engine.rulebases import RULES_DIR, bundled_rule_bases
from hephaestos.engine.tester import coverage, read_test_file, run_paths
from hephaestos.engine.tester.spec import ruletest_schema_text
from tests.paths import ROOT

TESTS_DIR = RULES_DIR / "tests"


@pytest.fixture(scope="module")
def bundled():
    return run_paths([TESTS_DIR])


def test_every_bundled_rule_base_has_tests_and_they_pass(bundled):
    assert bundled.errors == []
    assert [f.format() for c in bundled.cases for f in c.failures] == []
    assert {f.rules.stem for f in bundled.files} == set(bundled_rule_bases())


def test_bundled_tests_cover_every_rule_of_every_bundled_rule_base(bundled):
    reports = coverage(bundled, branches_too=False)
    assert {r.name for r in reports} == set(bundled_rule_bases())
    uncovered = {r.name: [rc.rule.id for rc in r.rules if not rc.fired_in] for r in reports}
    assert uncovered == {name: [] for name in uncovered}


def test_the_test_files_are_not_taken_for_rule_bases():
    assert "linesel-1992.test" not in bundled_rule_bases() and "tests" not in bundled_rule_bases()


def test_schema_in_docs_is_current_and_the_bundled_tests_follow_it():
    assert (ROOT / "docs" / "ruletest.schema.json").read_text(encoding="utf-8") == ruletest_schema_text()
    schema = json.loads(ruletest_schema_text())
    for path in sorted(TESTS_DIR.glob("*.test.yaml")):
        jsonschema.validate(YAML(typ="safe").load(path.read_text(encoding="utf-8")), schema)


def _write(tmp_path, text, name="mine.test.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


FAILING = """\
    rules: linesel-1992
    cases:
      - name: passes
        lines: [{at: [0, 0, 100, 0]}]
        expect:
          lines: [{id: 1, probability: 1.0}]
      - name: a medium line is wrongly expected certain
        lines: [{at: [0, 0, 100, 0]}, {at: [10, 20, 40, 20]}]
        expect:
          lines:
            - {id: 1, status: kept}
            - {id: 2, probability: 1.0, fired: [long-line]}
          joins: [[1, 2]]
"""


def test_failure_names_file_and_line_and_explains_the_line(tmp_path):
    path = _write(tmp_path, FAILING)
    out = CliRunner().invoke(main, ["test", str(path)])
    assert out.exit_code == 1, out.output
    assert out.output.splitlines()[0] == ".F"
    assert f"{path}:12: line 2: probability 0.5, expected 1 +- 1e-06; rule long-line did not fire" in out.output
    # the explanation: which rules fired on the line, with their values
    assert "line 2 (input): probability 0.5, kept; fired: probabilities/medium-far set_probability 0.5" in out.output
    assert f"{path}:13: lines [1, 2] were not joined into one line" in out.output
    assert out.output.rstrip().endswith("1 failed, 1 passed in " + out.output.rstrip().rsplit(" in ", 1)[1])


def test_passing_run_exits_zero_and_writes_junit(tmp_path):
    path = _write(tmp_path, FAILING.split("      - name: a medium")[0])
    junit = tmp_path / "out" / "junit.xml"
    out = CliRunner().invoke(main, ["test", str(path), "--junit", str(junit)])
    assert out.exit_code == 0, out.output
    assert "0 failed, 1 passed" in out.output
    root = ET.parse(junit).getroot()
    assert root.get("tests") == "1" and root.get("failures") == "0"
    assert root.find("testsuite/testcase").get("name") == "passes"


def test_junit_records_failures(tmp_path):
    path = _write(tmp_path, FAILING)
    junit = tmp_path / "junit.xml"
    CliRunner().invoke(main, ["test", str(path), "--junit", str(junit)])
    cases = ET.parse(junit).getroot().findall("testsuite/testcase")
    assert [c.find("failure") is not None for c in cases] == [False, True]
    assert "long-line did not fire" in cases[1].find("failure").text


def test_load_errors_are_located_with_did_you_mean(tmp_path):
    path = _write(tmp_path, """\
        rules: linesel-1992
        cases:
          - name: typos
            lines: [{at: [0, 0, 100, 0], contrats: 5}]
            expect:
              fired: [long-lines]
    """)
    test_file, diags = read_test_file(path, rule_ids=lambda p: ["long-line", "short-far"])
    assert [(d.line, d.code) for d in diags] == [(4, "E111"), (6, "T300")]
    assert "did you mean 'contrast'?" in diags[0].message and "did you mean 'long-line'?" in diags[1].message
    out = CliRunner().invoke(main, ["test", str(path)])
    assert out.exit_code == 1 and f"{path}:4:" in out.output and "T300" in out.output


def test_structure_errors_point_at_the_key(tmp_path):
    path = _write(tmp_path, """\
        rules: linesel-1992
        cases:
          - name: no expect
            lines: []
            expectations: {}
    """)
    _, diags = read_test_file(path)
    assert {(d.line, d.code) for d in diags} == {(3, "E110"), (5, "E111")}


def test_coverage_reports_uncovered_rules_and_branches(tmp_path):
    path = _write(tmp_path, FAILING.split("      - name: a medium")[0])
    out = CliRunner().invoke(main, ["test", str(path), "--coverage"])
    assert out.exit_code == 0, out.output
    assert "linesel-1992 (" in out.output and ": 1/8 rules, " in out.output
    assert "long-line                covered" in out.output
    assert "medium-far               NOT COVERED" in out.output
    assert "'and' operand not shown to matter: angle < 5" in out.output


def test_a_branch_is_covered_by_a_case_that_depends_on_it(tmp_path):
    # short-far's "other.probability == 1" matters only for a short line near a line that is not certain.
    path = _write(tmp_path, """\
        rules: linesel-1992
        cases:
          - name: near a medium line
            lines: [{at: [0, 0, 40, 0]}, {at: [10, 3, 20, 3]}]
            expect: {fired: [short-far]}
    """)
    [report] = coverage(run_paths([path]))
    rule = next(r for r in report.rules if r.rule.id == "short-far")
    assert {b.text: cases for b, cases in rule.branches}["other.probability == 1"] == ["near a medium line"]


def test_a_drawing_file_is_an_input(tmp_path):
    from hephaestos.formats.drawing import write_drawing
    from hephaestos.models import Line, LineDrawing

    write_drawing(LineDrawing(width=200, height=200, lines=[Line(id=7, x1=0, y1=0, x2=100, y2=0)]), tmp_path / "d.json")
    path = _write(tmp_path, """\
        rules: linesel-1992
        cases:
          - name: from a file
            drawing: d.json
            expect: {kept: [7], lines: [{id: 7, probability: 1.0}]}
    """)
    report = run_paths([path])
    assert report.ok and report.passed == 1
