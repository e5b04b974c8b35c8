"""`hephaestos calibrate`: a bad start corrected on held-out items; its set read by enhance, db import and the service."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest
from click.testing import CliRunner

from hephaestos.app.cli import main
from hephaestos.domain_db.fixtures import load_fixture
from hephaestos.engine import RULES_DIR
from hephaestos.models import EnhancementResult

BAD_START = """version: 1
rule_parameter_sets:
  - name: bad-start
    rule_base: default
    parameters:
      - {name: W_LENGTH, value: -0.084, description: long lines counted against (the sign flipped)}
"""


def run(*args: str):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory) -> tuple[Path, Path, str]:
    folder = tmp_path_factory.mktemp("calibrate")
    corpus, other = folder / "corpus", folder / "other"
    assert run("synth", "--corpus", str(corpus), "--count", "6", "--size", "192").exit_code == 0
    assert run("synth", "--corpus", str(other), "--count", "1", "--size", "192", "--family", "clutter",
               "--seed", "2000").exit_code == 0
    start = folder / "bad.yaml"
    start.write_text(BAD_START, encoding="utf-8")
    out = folder / "fitted.yaml"
    result = run("calibrate", str(corpus), "--rules", "default", "--out", str(out), "--start", str(start),
                 "--name", "default-fitted", "--report-on", str(other))
    assert result.exit_code == 0, result.output
    return corpus, out, result.output


def _f1(output: str, row: str) -> tuple[float, float]:
    line = next(ln for ln in output.splitlines() if ln.startswith(row))
    before, after = re.findall(r"(\d\.\d{3}) -> (\d\.\d{3})", line)[-1]
    return float(before), float(after)


def test_calibrate_corrects_a_bad_start_on_the_held_out_items(calibrated):
    _, out, output = calibrated
    before, after = _f1(output, "held-out")
    assert after > before + 0.05, output
    assert "W_LENGTH = " in output and "(was -0.084)" in output
    (record,) = load_fixture(out).rule_parameter_sets
    assert record.name == "default-fitted" and record.rule_base == "default"
    assert record.values()["W_LENGTH"] > 0.02
    assert "held-out F1" in record.description
    assert "the fitted set does better on items it did not see" in output


def test_the_verdict_says_when_the_fit_cannot_raise_held_out_f1():
    from hephaestos.app.calibrate_cli import _verdict

    assert "cannot raise held-out F1 by 0.01" in _verdict(0.524, 0.527)
    assert "cannot raise" in _verdict(0.654, 0.632) and "(-0.022)" in _verdict(0.654, 0.632)
    assert "does better" in _verdict(0.50, 0.56)


def test_the_set_drives_enhance_and_is_refused_for_another_rule_base(calibrated, tmp_path):
    corpus, out, _ = calibrated
    image = str(corpus / "scene-0000.png")
    for name, extra in (("plain", []), ("fitted", ["--params", str(out)]),
                        ("fitted-set", ["--params", str(out), "--set", "W_LENGTH=0.084"])):
        assert run("enhance", image, "--out", str(tmp_path / f"{name}.json"), *extra).exit_code == 0
    plain, fitted, with_set = (EnhancementResult.model_validate_json((tmp_path / f"{n}.json").read_text())
                               for n in ("plain", "fitted", "fitted-set"))
    assert [d.probability for d in plain.lines] != [d.probability for d in fitted.lines]
    assert [d.probability for d in fitted.lines] != [d.probability for d in with_set.lines]  # --set goes on top
    refused = CliRunner().invoke(main, ["enhance", image, "--out", str(tmp_path / "x.json"), "--rules",
                                        "linesel-1992", "--params", str(out)])
    assert refused.exit_code == 2
    assert "is for rule base 'default', not 'linesel-1992'" in refused.output and "--params" in refused.output


def test_the_set_imports_into_the_database_and_the_service_uses_it(calibrated, tmp_path):
    corpus, out, _ = calibrated
    db = str(tmp_path / "domain.sqlite")
    assert run("db", "--db", db, "init", "--empty").exit_code == 0
    imported = run("db", "--db", db, "import", str(out))
    assert imported.exit_code == 0 and "1 rule_parameter_sets" in imported.output
    from hephaestos.app.service import create_app
    from hephaestos.formats.drawing import load_drawing

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r".*install `httpx2`")
        from fastapi.testclient import TestClient
    client = TestClient(create_app(rules_dir=RULES_DIR, db_path=Path(db)))
    drawing = load_drawing(corpus / "scene-0000.truth.json").model_dump(mode="json")
    res = client.post("/enhance", json={"drawing": drawing, "rules": "default", "parameter_set": "default-fitted"})
    assert res.status_code == 200, res.text
    fitted = load_fixture(out).rule_parameter_sets[0].values()
    assert res.json()["parameters"]["W_LENGTH"] == pytest.approx(fitted["W_LENGTH"])
    other = client.post("/enhance", json={"drawing": drawing, "rules": "linesel-1992", "parameter_set": "default-fitted"})
    assert other.status_code == 422


def test_calibrate_says_what_it_is_and_refuses_a_bad_corpus(tmp_path):
    helped = run("calibrate", "--help").output
    assert "not the camera" in helped and "camera calibrate" in helped
    (tmp_path / "empty").mkdir()
    refused = CliRunner().invoke(main, ["calibrate", str(tmp_path / "empty"), "--rules", "default",
                                        "--out", str(tmp_path / "p.yaml")])
    assert refused.exit_code == 1 and "no corpus items" in refused.output
    assert not (tmp_path / "p.yaml").exists()
