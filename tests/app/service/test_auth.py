"""Who may change the service (issue 12, item 3): the bearer token, protected reads, no server paths in answers."""

from __future__ import annotations

import shutil
import warnings

import pytest
from click.testing import CliRunner

from hephaestos.app.cli import main
from hephaestos.app.service import create_app
from hephaestos.app.service import images as service_images
from hephaestos.app.service.auth import TOKEN_ENV, read_token_file
from hephaestos.domain_db import DomainDB
from hephaestos.domain_db.files import init_db
from hephaestos.engine import RULES_DIR, default_rules_path
from hephaestos.models import Line, LineDrawing
from tests.paths import ROOT

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message=r".*install `httpx2`")
    from fastapi.testclient import TestClient

TOKEN = "auth-test-token-0123456789"
DEFAULT = default_rules_path("default").read_text(encoding="utf-8")
DRAWING = {"width": 100, "height": 100, "lines": [{"id": 1, "x1": 0, "y1": 10, "x2": 80, "y2": 10}]}
YAML = {"content-type": "text/yaml"}


def _app(tmp_path, **kwargs):
    return create_app(rules_dir=RULES_DIR, db_path=tmp_path / "none.sqlite", rules_store=tmp_path / "store", **kwargs)


def test_a_service_without_a_token_takes_no_writes(tmp_path, monkeypatch):
    monkeypatch.delenv(TOKEN_ENV, raising=False)
    client = TestClient(_app(tmp_path))
    for res in (client.put("/rules/default", content=DEFAULT, headers=YAML),
                client.post("/rules/default/restore"),
                client.post("/cameras/calibrate?name=x&board=9x7&square_mm=20")):
        assert res.status_code == 403 and res.json()["error"] == "S109"
        assert "--token-file" in res.json()["message"] and res.json()["diagnostics"][0]["field"] == "header.authorization"
    assert not (tmp_path / "store").exists()


def test_writes_need_the_token_reads_do_not(tmp_path):
    client = TestClient(_app(tmp_path, token=TOKEN))
    for headers in ({}, {"Authorization": "Bearer wrong-token-of-some-length"}, {"Authorization": f"Basic {TOKEN}"},
                    {"Authorization": TOKEN}):
        res = client.put("/rules/default", content=DEFAULT, headers={**YAML, **headers})
        assert res.status_code == 401 and res.json()["error"] == "S109", headers
        assert res.headers["www-authenticate"].startswith("Bearer")
    ok = client.put("/rules/default", content=DEFAULT, headers={**YAML, "Authorization": f"Bearer {TOKEN}"})
    assert ok.status_code == 200
    assert client.get("/rules").status_code == 200 and client.get("/health").status_code == 200
    assert client.post("/enhance", json={"drawing": DRAWING}).status_code == 200
    assert client.post("/rules/lint", content=DEFAULT, headers=YAML).json()["ok"] is True


def test_protected_reads_need_the_token_but_the_page_and_docs_stay_open(tmp_path):
    client = TestClient(_app(tmp_path, token=TOKEN, protect_reads=True))
    for res in (client.get("/rules"), client.get("/health"), client.post("/enhance", json={"drawing": DRAWING}),
                client.get("/rules/default/versions")):
        assert res.status_code == 401 and res.json()["error"] == "S109" and "--protect-reads" in res.json()["message"]
    bearer = {"Authorization": f"Bearer {TOKEN}"}
    assert client.get("/rules", headers=bearer).status_code == 200
    assert client.post("/enhance", json={"drawing": DRAWING}, headers=bearer).status_code == 200
    for path in ("/ui/", "/ui/static/page.js", "/ui/classes.json", "/docs", "/openapi.json"):
        assert client.get(path).status_code == 200, path
    with pytest.raises(ValueError, match="needs a token"):
        _app(tmp_path, protect_reads=True)


def test_the_token_comes_from_a_file_or_the_environment(tmp_path, monkeypatch):
    path = tmp_path / "token"
    path.write_text(f"  {TOKEN}\n", encoding="utf-8")
    assert read_token_file(path) == TOKEN
    path.write_text("short\n", encoding="utf-8")
    with pytest.raises(ValueError, match="at least 16 characters"):
        read_token_file(path)
    res = CliRunner().invoke(main, ["serve", "--token-file", str(path), "--rules", str(RULES_DIR)])
    assert res.exit_code == 1 and "at least 16 characters" in res.output
    res = CliRunner().invoke(main, ["serve", "--protect-reads", "--rules", str(RULES_DIR),
                                    "--db", str(tmp_path / "none.sqlite")], env={TOKEN_ENV: ""})
    assert res.exit_code == 1 and "needs a token" in res.output
    monkeypatch.setenv(TOKEN_ENV, TOKEN)
    client = TestClient(_app(tmp_path))
    ok = client.put("/rules/default", content=DEFAULT, headers={**YAML, "Authorization": f"Bearer {TOKEN}"})
    assert ok.status_code == 200


def test_no_answer_names_a_server_path(tmp_path):
    rules = tmp_path / "rules"
    rules.mkdir()
    shutil.copy(default_rules_path("default"), rules)
    (rules / "broken.yaml").write_text("name: broken\nversion: '1'\ndescription: x\nstages: [{name: s, rules: "
                                       "[{id: r, when: lenght > 1, then: [{reject: x}]}]}]\n", encoding="utf-8")
    db = tmp_path / "domain.sqlite"
    with DomainDB(db) as handle:
        init_db(handle)
    client = TestClient(create_app(rules_dir=rules, db_path=db, rules_store=tmp_path / "store", token=TOKEN))
    bare = TestClient(create_app(rules_dir=rules, db_path=tmp_path / "none.sqlite", token=TOKEN))
    full = TestClient(create_app(rules_dir=RULES_DIR, db_path=db, rules_store=tmp_path / "store"))
    bearer = {"Authorization": f"Bearer {TOKEN}"}
    drawing = LineDrawing(width=100, height=100, lines=[Line(id=1, x1=0, y1=10, x2=80, y2=10)]).model_dump(mode="json")
    answers = [
        client.get("/health"), client.get("/rules"), client.get("/rules/broken"),
        client.post("/enhance", json={"drawing": drawing}),
        client.post("/enhance", json={"drawing": drawing, "rules": "broken"}),
        client.put("/rules/default", content=DEFAULT.replace("unit: px", "unit: pc"), headers={**YAML, **bearer}),
        client.put("/rules/default", content=DEFAULT.replace('version: "', 'version: "b', 1), headers={**YAML, **bearer}),
        client.get("/rules/default/versions"),
        client.post("/enhance", json={"drawing": drawing}),
        bare.post("/enhance", json={"drawing": drawing, "parameter_set": "linesel-1992"}),
        bare.post("/hypotheses", json={"drawing": drawing, "workpiece": "WP-STIFF", "camera": "thesis-mx"}),
        client.post("/detect", content=b"not an image"),
        full.post("/hypotheses", json={"drawing": drawing, "workpiece": "WP-NONE", "camera": "thesis-mx"}),
        full.post("/hypotheses", json={"drawing": drawing, "workpiece": "WP-NONE", "camera": "thesis-mx",
                                       "pose": "top-down-1m"}),
        full.post("/enhance", json={"drawing": drawing, "parameter_set": "no-such-set"}),
    ]
    assert [a.status_code for a in answers] == [200, 200, 200, 200, 422, 422, 200, 200, 200, 422, 404, 422, 422, 404,
                                                404]
    for answer in answers:
        for folder in {str(tmp_path), str(ROOT), str(RULES_DIR)}:
            assert folder not in answer.text, (answer.request.url, answer.text[:300])


def test_the_readme_gives_the_limits_and_the_token(tmp_path):
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    service = readme[readme.index("## HTTP service"):]
    service = service[: service.index("\n## ", 4)]
    assert f"{service_images.MAX_BODY_BYTES // 2**20} MiB" in service
    for needle in ("--token-file", TOKEN_ENV, "--protect-reads", "Authorization: Bearer", "--workers", "PUT /rules/{name}",
                   "/rules/{name}/restore", "/docs"):
        assert needle in service, needle
