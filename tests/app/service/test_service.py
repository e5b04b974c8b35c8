"""The HTTP service end to end: every route against the real engine, detector and rule language.

The same drawing (and image) must give the same result through the Python API, the service and
the command line; errors are ErrorResponse values that say where.
"""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2
import httpx
import numpy as np
import pytest
from click.testing import CliRunner

from hephaestos.domain_db import DomainDB
from hephaestos.domain_db.files import init_db
from hephaestos.engine import Engine, RULES_DIR, default_rules_path
from hephaestos.app.cli import main
from hephaestos.engine.language import lint
from hephaestos.app.service import RuleCatalogue, create_app, get_catalogue
from hephaestos.app.service.limits import Limits
from hephaestos.formats.drawing import load_drawing
from hephaestos.models import EnhancementResult, Line, LineDrawing

with warnings.catch_warnings():
    # starlette's TestClient prefers httpx2 and says so at import; httpx (the test extra) works the same.
    warnings.filterwarnings("ignore", message=r".*install `httpx2`")
    from fastapi.testclient import TestClient

THESIS = default_rules_path("linesel-1992")
ROUGH = LineDrawing(
    width=240,
    height=180,
    lines=[
        Line(id=1, x1=10, y1=10, x2=110, y2=10),  # certain
        Line(id=2, x1=20, y1=20, x2=50, y2=20),  # medium, 10 px from line 1: 0.75
        Line(id=3, x1=200, y1=150, x2=206, y2=150),  # short and alone: rejected
        Line(id=4, x1=10, y1=100, x2=70, y2=100),  # two certain pieces of one line: joined
        Line(id=5, x1=75, y1=100, x2=140, y2=100),
    ],
)


@pytest.fixture(scope="module")
def db_path(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("db") / "domain.sqlite"
    with DomainDB(path) as db:
        init_db(db)
    return path


@pytest.fixture(scope="module")
def client(db_path) -> TestClient:
    return TestClient(create_app(rules_dir=RULES_DIR, db_path=db_path))


@pytest.fixture(scope="module")
def box_png(tmp_path_factory) -> Path:
    grey = np.full((160, 200), 60, np.uint8)
    grey[40:120, 50:150] = 180
    grey = np.clip(grey + np.random.default_rng(1).normal(0, 3, grey.shape), 0, 255).astype(np.uint8)
    path = tmp_path_factory.mktemp("img") / "box.png"
    cv2.imwrite(str(path), grey)
    return path


def _cli(*args: str):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def _comparable(result: EnhancementResult) -> dict:
    """A result without what differs between runs by nature: stage timings, the image's file name, and where the
    rule base came from (a path for the API and the CLI; its file name and version number for the service)."""
    data = result.model_dump(exclude={"rule_base_source", "rule_base_activation"})
    for stage in data["stages"]:
        stage.pop("seconds")
    if data["drawing"]["provenance"]:
        data["drawing"]["provenance"].pop("source")
    return data


def _enhance(client, drawing: LineDrawing, **fields):
    return client.post("/enhance", json={"drawing": drawing.model_dump(mode="json"), **fields})


# ------------------------------------------------------------------ health and rules
def test_health_lists_the_rule_bases_and_the_database(client, db_path):
    body = client.get("/health").json()
    assert body["status"] == "ok" and body["version"]
    assert body["rule_bases"] == ["default", "linesel-1992", "potholes", "seams"]
    assert body["database"] == db_path.name  # the file's name: no answer gives a server path


def test_rules_give_parameters_with_defaults_units_and_docs(client):
    bases = {b["name"]: b for b in client.get("/rules").json()}
    thesis = bases["linesel-1992"]
    assert thesis["version"] == "1.0" and "section 7.2" in thesis["description"]
    assert thesis["source"] == THESIS.name and thesis["diagnostics"] == []
    assert thesis["stages"] == ["certain", "probabilities", "filtering", "joining", "connecting"]
    params = {p["name"]: p for p in thesis["parameters"]}
    assert params["MAXLINELENGTH"] == {
        "name": "MAXLINELENGTH", "default": 50, "value": 50, "unit": "px",
        "doc": "Lines longer than this are certainly real (PI = 1.0).",
    }
    assert params["PIFILTER"]["unit"] is None and params["PIFILTER"]["value"] == 0.5
    assert [b["name"] for b in bases.values()] == ["default", "linesel-1992", "potholes", "seams"]


def test_an_expression_default_is_given_as_written_with_its_value_without_a_scene(tmp_path):
    text = THESIS.read_text(encoding="utf-8").replace(
        "MAXLINELENGTH: {default: 50,", "MAXLINELENGTH: {default: 'max(50, 0.5 * scene.longest_expected_line_px)',"
    ).replace("MINLINELENGTH: {default: 20,", "MINLINELENGTH: {default: 0.1 * scene.longest_expected_line_px,")
    (tmp_path / "scaled.yaml").write_text(text, encoding="utf-8")
    served = TestClient(create_app(rules_dir=tmp_path, db_path=tmp_path / "none.sqlite"))
    params = {p["name"]: p for p in served.get("/rules/linesel-1992").json()["parameters"]}
    assert params["MAXLINELENGTH"]["default"] == "max(50, 0.5 * scene.longest_expected_line_px)"
    assert params["MAXLINELENGTH"]["value"] == 50  # max ignores the unknown scene field
    assert params["MINLINELENGTH"]["default"] == "0.1 * scene.longest_expected_line_px"
    assert params["MINLINELENGTH"]["value"] is None  # needs the scene


def test_one_rule_base_and_an_unknown_one(client):
    assert client.get("/rules/linesel-1992").json()["name"] == "linesel-1992"
    res = client.get("/rules/linesel-1929")
    assert res.status_code == 404
    body = res.json()
    assert body["error"] == "S101" and "did you mean 'linesel-1992'?" in body["message"]
    assert body["diagnostics"][0]["field"] == "path.name"


BROKEN = """\
name: broken
version: "1"
description: a rule on an attribute that does not exist
stages:
  - name: only
    rules:
      - id: bad-name
        when: lenght > 10
        then: [{set_probability: 1.0}]
"""


def test_lint_yaml_text_gives_the_diagnostics_of_hephaestos_lint(client, tmp_path):
    res = client.post("/rules/lint?file=broken.yaml", content=BROKEN, headers={"content-type": "text/yaml"})
    assert res.status_code == 200
    body = res.json()
    assert body["ok"] is False
    (diag,) = body["diagnostics"]
    where = (diag["code"], diag["file"], diag["line"], diag["col"], diag["rule_id"])
    assert where == ("E300", "broken.yaml", 8, 15, "bad-name")
    assert "did you mean 'length'?" in diag["message"] and diag["source_line"] == "        when: lenght > 10"
    path = tmp_path / "broken.yaml"
    path.write_text(BROKEN, encoding="utf-8")
    (cli_diag,) = lint([path])
    assert (cli_diag.code, cli_diag.line, cli_diag.col, cli_diag.message) == (
        diag["code"], diag["line"], diag["col"], diag["message"])


def test_lint_as_json_and_a_clean_rule_base(client):
    res = client.post("/rules/lint", json={"text": THESIS.read_text(encoding="utf-8"), "file": "linesel.yaml"})
    assert res.json() == {"file": "linesel.yaml", "ok": True, "diagnostics": []}
    res = client.post("/rules/lint", json={"text": "name: [", "file": "y.yaml"})
    assert res.json()["diagnostics"][0]["code"] == "E100"
    bad = client.post("/rules/lint", json={"txt": "name: x"})
    assert bad.status_code == 422 and bad.json()["diagnostics"][0]["field"] == "body.text"


# ------------------------------------------------------------------ detect
def test_detect_equals_the_detect_command_multipart_and_raw(client, box_png, tmp_path):
    out = tmp_path / "cli.json"
    # (Options chosen where the detector is repeatable: with --filter median it is not, see the report.)
    assert _cli("detect", box_png, "--out", out, "--sigma", "2", "--min-pixels", "20").exit_code == 0
    cli = load_drawing(out).model_dump()
    assert cli["provenance"]["parameters"]["preprocess"]["sigma"] == 2.0
    query = "/detect?sigma=2&min_pixels=20"
    upload = client.post(query, files={"file": ("box.png", box_png.read_bytes(), "image/png")})
    raw = client.post(query + "&filename=box.png", content=box_png.read_bytes(),
                      headers={"content-type": "application/octet-stream"})
    for res in (upload, raw):
        assert res.status_code == 200, res.text
        served = LineDrawing.model_validate(res.json())
        assert served.provenance.source == "box.png"
        assert served.lines and served.model_dump(exclude={"provenance": {"source"}}) == {
            **cli, "provenance": {k: v for k, v in cli["provenance"].items() if k != "source"}}


def test_detect_refuses_a_flat_image_with_the_numbers(client):
    ok, png = cv2.imencode(".png", np.full((40, 50), 128, np.uint8))
    res = client.post("/detect", files={"file": ("flat.png", png.tobytes(), "image/png")})
    assert res.status_code == 422
    body = res.json()
    assert body["error"] == "S201" and body["message"].startswith("flat.png: ")
    assert body["refusal"] == {"reason": "flat", "mean": 128.0, "grey_range": 0.0}
    forced = client.post("/detect?no_check=true", files={"file": ("flat.png", png.tobytes(), "image/png")})
    assert forced.status_code == 200 and forced.json()["lines"] == []


def test_detect_errors_name_the_upload_and_the_option(client, box_png):
    res = client.post("/detect", files={"file": ("junk.png", b"not an image", "image/png")})
    assert res.status_code == 422 and res.json()["error"] == "S200"
    assert res.json()["message"].startswith("junk.png: ") and "hephaestos-upload" not in res.text
    empty = client.post("/detect", content=b"")
    assert empty.status_code == 422 and empty.json()["error"] == "S200"
    bad = client.post("/detect?sectors=1", content=box_png.read_bytes())
    assert bad.status_code == 422 and bad.json()["error"] == "S202"
    assert bad.json()["diagnostics"][0]["field"] == "query.sectors" and "sectors" in bad.json()["message"]
    typo = client.post("/detect?filtr=median", content=box_png.read_bytes())
    assert typo.status_code == 422 and typo.json()["diagnostics"][0]["field"] == "query.filtr"
    no_file = client.post("/detect", files={"image": ("a.png", box_png.read_bytes())})
    assert no_file.status_code == 422 and no_file.json()["diagnostics"][0]["field"] == "body.image"
    only_text = client.post("/detect", files={"file": (None, "box.png")})  # a text field, not a file
    assert only_text.status_code == 422 and only_text.json()["diagnostics"][0]["field"] == "body.file"


def test_a_body_too_large_is_refused_before_it_is_read(db_path, box_png):
    client = TestClient(create_app(rules_dir=RULES_DIR, db_path=db_path, limits=Limits(max_body_bytes=100)))
    res = client.post("/detect", content=box_png.read_bytes())
    assert res.status_code == 413 and res.json()["error"] == "S104"
    big = _enhance(client, ROUGH)
    assert big.status_code == 413 and "larger than the 100 bytes accepted" in big.json()["message"]


# ------------------------------------------------------------------ enhance
def test_same_drawing_same_result_through_api_service_and_cli(client, tmp_path):
    api = Engine.load(THESIS).enhance(ROUGH)
    res = _enhance(client, ROUGH, rules="linesel-1992")
    assert res.status_code == 200, res.text
    served = EnhancementResult.model_validate(res.json())
    source, out = tmp_path / "rough.json", tmp_path / "result.json"
    source.write_text(ROUGH.model_dump_json(), encoding="utf-8")
    assert _cli("enhance", source, "--out", out, "--rules", THESIS).exit_code == 0
    cli = EnhancementResult.model_validate_json(out.read_text(encoding="utf-8"))
    assert _comparable(served) == _comparable(api) == _comparable(cli)
    by_id = {d.id: d for d in served.lines}
    assert [(i, by_id[i].probability, by_id[i].status) for i in range(1, 6)] == [
        (1, 1.0, "kept"), (2, 0.75, "kept"), (3, 0.0, "rejected"), (4, 1.0, "merged"), (5, 1.0, "merged")]
    assert [f.rule for f in by_id[3].fired] == ["short-far", "drop-unlikely"]


def test_overrides_change_the_run_and_bad_ones_say_where(client):
    d = LineDrawing(width=200, height=200, lines=[Line(id=1, x1=0, y1=0, x2=40, y2=0)])
    ok = _enhance(client, d, rules="linesel-1992", parameters={"MAXLINELENGTH": 30})
    assert ok.json()["lines"][0]["probability"] == 1.0 and ok.json()["parameters"]["MAXLINELENGTH"] == 30
    assert _enhance(client, d, rules="linesel-1992", parameters={"MAXLINELENGTH": "25px + 5"}).json()["lines"][0][
        "probability"] == 1.0
    bad = _enhance(client, d, rules="linesel-1992", parameters={"PIFILTER": 0.4, "MAXLENGTH": 30, "DISTANCE1": "5deg"})
    assert bad.status_code == 422
    diags = {x["field"]: x for x in bad.json()["diagnostics"]}
    assert set(diags) == {"body.parameters.MAXLENGTH", "body.parameters.DISTANCE1"}
    assert diags["body.parameters.MAXLENGTH"]["code"] == "E600"
    assert "did you mean 'MAXLINELENGTH'?" in diags["body.parameters.MAXLENGTH"]["message"]
    assert (diags["body.parameters.DISTANCE1"]["file"], diags["body.parameters.DISTANCE1"]["line"]) == ("parameters", 3)
    boolean = _enhance(client, d, rules="linesel-1992", parameters={"PIFILTER": True})
    assert boolean.status_code == 422
    assert boolean.json()["diagnostics"][0]["field"].startswith("body.parameters.PIFILTER")


def test_unknown_rule_base_and_invalid_drawings(client):
    unknown = _enhance(client, ROUGH, rules="defualt")
    assert unknown.status_code == 404 and unknown.json()["diagnostics"][0]["field"] == "body.rules"
    assert "did you mean 'default'?" in unknown.json()["message"]
    drawing = ROUGH.model_dump(mode="json")
    del drawing["lines"][0]["x1"]
    missing = client.post("/enhance", json={"drawing": drawing})
    assert missing.status_code == 422 and missing.json()["diagnostics"][0]["field"] == "body.drawing.lines.0.x1"
    drawing["lines"][0]["x1"] = 10
    drawing["lines"][1]["id"] = 1
    twice = client.post("/enhance", json={"drawing": drawing})
    assert twice.status_code == 422 and "line id 1 occurs more than once" in twice.json()["message"]
    nan_json = '{"drawing": {"width": 9, "height": 9, "lines": [{"id": 1, "x1": NaN, "y1": 0, "x2": 5, "y2": 0}]}}'
    nan = client.post("/enhance", content=nan_json, headers={"content-type": "application/json"})
    assert nan.status_code == 422 and nan.json()["diagnostics"][0]["field"] == "body.drawing.lines.0.x1"
    broken_json = client.post("/enhance", content="{", headers={"content-type": "application/json"})
    assert broken_json.status_code == 422 and broken_json.json()["error"] == "S100"
    wrong_method = client.get("/enhance")
    assert wrong_method.status_code == 405 and wrong_method.json()["error"] == "S100"


def test_scene_context_and_a_parameter_set_of_the_database(client):
    scene = {"width": 240, "height": 180, "longest_expected_line_px": 300}
    res = _enhance(client, ROUGH, rules="linesel-1992", scene=scene,
                   parameters={"MINLINELENGTH": "0.1 * scene.longest_expected_line_px"})
    assert res.json()["parameters"]["MINLINELENGTH"] == 30
    scaled = _enhance(client, ROUGH, rules="linesel-1992", parameter_set="linesel-scene", scene=scene)
    assert scaled.status_code == 200, scaled.text
    assert scaled.json()["parameters"]["MAXLINELENGTH"] == 150
    mine = _enhance(client, ROUGH, rules="linesel-1992", parameter_set="linesel-scene", scene=scene,
                    parameters={"MAXLINELENGTH": 60})
    assert mine.json()["parameters"]["MAXLINELENGTH"] == 60  # the request's own override wins
    unknown = _enhance(client, ROUGH, rules="linesel-1992", parameter_set="no-such-set")
    assert unknown.status_code == 404 and unknown.json()["diagnostics"][0]["field"] == "body.parameter_set"
    other = _enhance(client, ROUGH, rules="default", parameter_set="linesel-1992")
    assert other.status_code == 422 and "is for rule base 'linesel-1992'" in other.json()["message"]
    needs_scene = _enhance(client, ROUGH, rules="linesel-1992", parameter_set="linesel-scene")
    assert needs_scene.status_code == 422 and needs_scene.json()["error"] == "E700"


def test_no_database_is_an_error_that_says_so(tmp_path):
    bare = TestClient(create_app(rules_dir=[THESIS], db_path=tmp_path / "none.sqlite"))
    res = _enhance(bare, ROUGH, rules="linesel-1992", parameter_set="linesel-1992")
    assert res.status_code == 422 and res.json()["error"] == "S103" and "hephaestos db init" in res.json()["message"]
    assert not (tmp_path / "none.sqlite").exists()  # the service never creates a database


def test_enhance_image_equals_the_enhance_command_on_the_image(client, box_png, tmp_path):
    out = tmp_path / "result.json"
    assert _cli("enhance", box_png, "--out", out, "--rules", THESIS).exit_code == 0
    cli = EnhancementResult.model_validate_json(out.read_text(encoding="utf-8"))
    res = client.post("/enhance/image?rules=linesel-1992", files={"file": ("box.png", box_png.read_bytes())})
    assert res.status_code == 200, res.text
    served = EnhancementResult.model_validate(res.json())
    assert served.drawing.lines and _comparable(served) == _comparable(cli)
    short = client.post("/enhance/image?rules=linesel-1992&set=MAXLINELENGTH=30&set=PIFILTER=0.6",
                        content=box_png.read_bytes())
    assert short.json()["parameters"]["MAXLINELENGTH"] == 30 and short.json()["parameters"]["PIFILTER"] == 0.6
    bad = client.post("/enhance/image?rules=linesel-1992&set=PIFILTER=0.6&set=MAXLENGTH=30",
                      content=box_png.read_bytes())
    assert bad.status_code == 422
    (diag,) = bad.json()["diagnostics"]
    assert (diag["code"], diag["file"], diag["line"], diag["field"]) == ("E600", "request", 2, "query.set.1")
    assert "--set" not in bad.text  # the command line's word, not the request's
    malformed = client.post("/enhance/image?set=MAXLINELENGTH", content=box_png.read_bytes())
    assert malformed.status_code == 422 and malformed.json()["diagnostics"][0]["field"] == "query.set.0"


def test_enhance_image_takes_a_scene_field(client, box_png):
    upload = {"file": ("box.png", box_png.read_bytes())}
    scene = {"width": 200, "height": 160, "longest_expected_line_px": 300}
    query = {"rules": "linesel-1992", "set": "MAXLINELENGTH=0.5 * scene.longest_expected_line_px"}
    res = client.post("/enhance/image", params=query, data={"scene": json.dumps(scene)}, files=upload)
    assert res.status_code == 200 and res.json()["parameters"]["MAXLINELENGTH"] == 150
    bad = client.post("/enhance/image", data={"scene": json.dumps({"width": -1})}, files=upload)
    assert bad.status_code == 422 and bad.json()["diagnostics"][0]["field"] == "body.scene.width"


# ------------------------------------------------------------------ catalogue, schema, serve
def test_catalogue_compiles_each_rule_base_once_and_can_be_swapped(db_path):
    catalogue = RuleCatalogue([THESIS])
    assert catalogue.engine("linesel-1992") is catalogue.engine("linesel-1992")
    app = create_app(rules_dir=RULES_DIR, db_path=db_path)
    app.dependency_overrides[get_catalogue] = lambda: catalogue
    swapped = TestClient(app)
    assert [b["name"] for b in swapped.get("/rules").json()] == ["linesel-1992"]
    assert _enhance(swapped, ROUGH, rules="default").status_code == 404


def test_a_broken_rule_base_is_listed_with_its_errors_and_cannot_run(tmp_path):
    (tmp_path / "broken.yaml").write_text(BROKEN, encoding="utf-8")
    shutil.copy(THESIS, tmp_path / "linesel.yaml")
    served = TestClient(create_app(rules_dir=tmp_path, db_path=tmp_path / "none.sqlite"))
    assert served.get("/health").json()["rule_bases"] == ["linesel-1992"]
    broken = served.get("/rules/broken").json()
    assert [(d["code"], d["line"], d["rule_id"]) for d in broken["diagnostics"]] == [("E300", 8, "bad-name")]
    res = _enhance(served, ROUGH, rules="broken")
    assert res.status_code == 422 and res.json()["diagnostics"][0]["file"] == "broken.yaml"


def test_two_files_with_one_name_are_refused(tmp_path):
    for name in ("a.yaml", "b.yaml"):
        shutil.copy(THESIS, tmp_path / name)
    with pytest.raises(ValueError, match=r"b\.yaml: rule base name 'linesel-1992' is taken by .*a\.yaml"):
        create_app(rules_dir=tmp_path)
    res = _cli("serve", "--rules", tmp_path)
    assert res.exit_code == 1 and "is taken by" in res.output


def test_openapi_schema_names_the_routes_and_the_contract_models(client):
    schema = client.get("/openapi.json").json()
    assert {"/health", "/rules", "/rules/{name}", "/rules/lint", "/detect", "/enhance", "/enhance/image"} <= set(
        schema["paths"])
    models = set(schema["components"]["schemas"])
    assert {"LineDrawing", "Line", "LineAttributes", "SceneContext", "EnhancementResult", "LineDecision",
            "EnhanceRequest", "ErrorResponse", "Diagnostic", "ImageRefusal", "RuleBaseInfo", "ParameterInfo",
            "LintResult", "Health"} <= models
    enhance = schema["paths"]["/enhance"]["post"]
    assert enhance["requestBody"]["content"]["application/json"]["schema"]["$ref"].endswith("/EnhanceRequest")
    assert enhance["responses"]["200"]["content"]["application/json"]["schema"]["$ref"].endswith("/EnhancementResult")
    assert enhance["responses"]["422"]["content"]["application/json"]["schema"]["$ref"].endswith("/ErrorResponse")
    detect = schema["paths"]["/detect"]["post"]
    assert {"multipart/form-data", "application/octet-stream"} <= set(detect["requestBody"]["content"])
    lint_body = schema["paths"]["/rules/lint"]["post"]["requestBody"]["content"]
    assert lint_body["application/json"]["schema"]["title"] == "LintRequest" and "text/yaml" in lint_body
    assert {p["name"] for p in detect["parameters"]} >= {"stretch", "filter", "sigma", "no_check", "sectors",
                                                         "min_pixels", "min_gradient", "rotation"}
    assert detect["responses"]["200"]["content"]["application/json"]["schema"]["$ref"].endswith("/LineDrawing")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_serve_answers_many_drawings_from_several_threads(db_path):
    port = _free_port()
    server = subprocess.Popen(
        [str(Path(sys.executable).parent / "hephaestos"), "serve", "--port", str(port), "--rules", str(THESIS),
         "--db", str(db_path)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )
    try:
        base = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 15
        while True:
            try:
                assert httpx.get(f"{base}/health").json()["rule_bases"] == ["linesel-1992"]
                break
            except httpx.TransportError:
                assert server.poll() is None and time.monotonic() < deadline, server.stderr.read().decode()
                time.sleep(0.1)
        drawings = [LineDrawing(width=200, height=200, lines=[*ROUGH.lines[:3], Line(id=9, x1=0, y1=190, x2=k, y2=190)])
                    for k in range(15, 63, 4)]
        engine = Engine.load(THESIS)
        expected = [_comparable(engine.enhance(d)) for d in drawings]

        def post(d: LineDrawing) -> dict:
            # This asks for the same answers from several threads, not for speed: a loaded machine may take
            # longer than httpx's default 5 s for the first drawings, while the server's engines start.
            res = httpx.post(f"{base}/enhance", json={"drawing": d.model_dump(mode="json"), "rules": "linesel-1992"},
                             timeout=60)
            return _comparable(EnhancementResult.model_validate(res.json()))

        with ThreadPoolExecutor(max_workers=4) as pool:
            assert list(pool.map(post, drawings)) == expected
    finally:
        server.terminate()
        server.wait(timeout=10)
