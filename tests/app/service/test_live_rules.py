"""Rule bases managed live (issue 12, item 2): upload, validation first, versions, restore, the store, kinds.

Everything runs against the real engine and rule language; the store is a temporary folder.
"""

from __future__ import annotations

import json
import urllib.parse
import re
import subprocess
import sys
import threading
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest

from hephaestos.app.service import RuleCatalogue, create_app
from hephaestos.app.service.live_rules import VERSION_HEADER, RuleStore
from hephaestos.engine import RULES_DIR, default_rules_path
from hephaestos.models import EnhancementResult, Line, LineDrawing
from tests.app.service.live_server import free_port, serving

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message=r".*install `httpx2`")
    from fastapi.testclient import TestClient

TOKEN = "live-rules-test-token-0123"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
DEFAULT = default_rules_path("default").read_text(encoding="utf-8")
DRAWING = LineDrawing(width=200, height=200, lines=[Line(id=1, x1=10, y1=10, x2=150, y2=10),
                                                   Line(id=2, x1=10, y1=60, x2=24, y2=60)])


def _text(version: str, minline: float = 20) -> str:
    """The default rule base with its own ``version:`` and MINLINELENGTH (what a result shows of its text)."""
    text = re.sub(r'^version: "[^"]*"', f'version: "{version}"', DEFAULT, count=1, flags=re.M)
    return text.replace("MINLINELENGTH: {default: 20,", f"MINLINELENGTH: {{default: {minline},")


BROKEN = _text("broken").replace("unit: px, doc: \"Lines shorter", "unit: pc, doc: \"Lines shorter").replace(
    "NFA: {default: 7,", "NFA: {default: 'seven +',")


def _line_of(text: str, needle: str) -> int:
    return next(k for k, line in enumerate(text.splitlines(), start=1) if needle in line)


@pytest.fixture()
def app(tmp_path):
    return create_app(rules_dir=RULES_DIR, db_path=tmp_path / "none.sqlite", rules_store=tmp_path / "store",
                      token=TOKEN)


@pytest.fixture()
def client(app) -> TestClient:
    return TestClient(app)


def _put(client, name: str, text: str):
    return client.put(f"/rules/{name}", content=text, headers={**AUTH, "content-type": "text/yaml"})


def _enhance(client, rules: str = "default"):
    return client.post("/enhance", json={"drawing": DRAWING.model_dump(mode="json"), "rules": rules})


def test_an_upload_is_the_next_version_and_every_result_names_it(client, tmp_path):
    first = _enhance(client)
    assert first.headers[VERSION_HEADER] == "default=1" and first.json()["rule_base_activation"] == 1
    res = _put(client, "default", _text("2.0-b", 25))
    assert res.status_code == 200 and res.headers[VERSION_HEADER] == "default=2"
    assert {k: res.json()[k] for k in ("version", "previous", "kind", "rule_base_version", "source", "created")} == {
        "version": 2, "previous": 1, "kind": "lines", "rule_base_version": "2.0-b", "source": "default/v2.yaml",
        "created": True}
    after = _enhance(client)
    result = EnhancementResult.model_validate(after.json())
    assert after.headers[VERSION_HEADER] == "default=2" and result.rule_base_activation == 2
    assert (result.rule_base_version, result.rule_base_source, result.parameters["MINLINELENGTH"]) == (
        "2.0-b", "default/v2.yaml", 25)
    assert client.get("/rules/default").json()["active_version"] == 2
    assert client.get("/rules/default/text").text == _text("2.0-b", 25)
    assert client.get("/rules/default/text?version=1").text == DEFAULT
    stored = sorted(p.relative_to(tmp_path / "store").as_posix() for p in (tmp_path / "store").rglob("*.*"))
    assert stored == [".lock", "default/state.json", "default/v1.yaml", "default/v2.yaml"]


def test_a_text_that_fails_lint_never_replaces_the_active_version(client):
    assert _put(client, "default", _text("2.0-b")).status_code == 200
    res = _put(client, "default", BROKEN)
    assert res.status_code == 422
    body = res.json()
    assert {(d["code"], d["line"]) for d in body["diagnostics"]} >= {
        ("E112", _line_of(BROKEN, "MINLINELENGTH")), ("E200", _line_of(BROKEN, "NFA: {default: 'seven"))}
    assert all(d["file"] == "default.yaml" for d in body["diagnostics"]) and "version 2 stays active" in body["message"]
    assert _enhance(client).json()["rule_base_version"] == "2.0-b"
    assert [v["version"] for v in client.get("/rules/default/versions").json()] == [1, 2]  # no number spent


def test_the_same_text_is_the_same_version_and_restore_goes_back(client):
    assert _put(client, "default", DEFAULT).json()["unchanged"] is True
    assert _put(client, "default", _text("b")).json()["version"] == 2
    assert _put(client, "default", _text("c")).json()["version"] == 3
    back = client.post("/rules/default/restore", headers=AUTH)
    assert back.status_code == 200 and (back.json()["version"], back.json()["previous"]) == (2, 3)
    assert client.post("/rules/default/restore", headers=AUTH).json()["version"] == 3  # back and forth
    again = _put(client, "default", DEFAULT)  # the text of version 1: activated again, no new number
    assert (again.json()["version"], again.json()["created"]) == (1, False)
    chosen = client.post("/rules/default/restore?version=2", headers=AUTH)
    assert chosen.json()["version"] == 2 and _enhance(client).json()["rule_base_version"] == "b"
    listed = client.get("/rules/default/versions").json()
    assert [(v["version"], v["origin"], v["active"]) for v in listed] == [
        (1, "file", False), (2, "upload", True), (3, "upload", False)]
    unknown = client.post("/rules/default/restore?version=9", headers=AUTH)
    assert unknown.status_code == 404 and unknown.json()["error"] == "S110"
    fresh = client.post("/rules/linesel-1992/restore", headers=AUTH)
    assert fresh.status_code == 409 and fresh.json()["error"] == "S110"


def test_the_versions_survive_a_restart(tmp_path):
    def app():
        return create_app(rules_dir=RULES_DIR, db_path=tmp_path / "none.sqlite", rules_store=tmp_path / "store",
                          token=TOKEN)

    client = TestClient(app())
    _put(client, "default", _text("b", 30))
    new = _put(client, "default-try", _text("try").replace("name: default", "name: default-try", 1))
    assert new.status_code == 201 and new.json()["previous"] is None
    again = TestClient(app())
    assert _enhance(again).json()["rule_base_version"] == "b"
    assert _enhance(again, "default-try").headers[VERSION_HEADER] == "default-try=1"
    assert again.post("/rules/default/restore", headers=AUTH).json()["version"] == 1
    assert _enhance(TestClient(app())).json()["rule_base_version"] == "2.3"


def test_a_service_that_only_reads_creates_no_store(tmp_path):
    client = TestClient(create_app(rules_dir=RULES_DIR, db_path=tmp_path / "none.sqlite"))
    assert _enhance(client).status_code == 200 and client.get("/rules").status_code == 200
    assert not (tmp_path / "rule-bases").exists()


def test_a_request_in_flight_finishes_on_the_version_it_started_with(tmp_path):
    catalogue = RuleCatalogue(RULES_DIR, store=tmp_path / "store")
    lease = catalogue.lease("default")
    catalogue.replace("default", _text("b", 30))
    assert lease.engine.enhance(DRAWING).rule_base_version == "2.3"
    assert catalogue.lease("default").engine.enhance(DRAWING).parameters["MINLINELENGTH"] == 30
    catalogue.restore("default")
    assert catalogue.lease("default").engine is lease.engine  # a version is compiled once per process


def test_worker_processes_share_the_store(tmp_path):
    """Two catalogues on one store stand for two worker processes of one service."""
    one, two = (RuleCatalogue(RULES_DIR, store=tmp_path / "store") for _ in range(2))
    assert one.replace("default", _text("b")).version.version == 2
    assert two.lease("default").version.version == 2  # seen at the next lease
    assert two.replace("default", _text("c")).version.version == 3  # numbers go on from the store's
    assert one.lease("default").engine.enhance(DRAWING).rule_base_version == "c"
    assert [v.version for v in one.versions("default")[0]] == [1, 2, 3]


def test_uploads_during_load_never_fail_a_request_and_each_names_its_version(app):
    texts = [(_text(f"r{k}", 20 + k / 10), True) if k % 2 == 0 else (BROKEN, False) for k in range(12)]
    outcomes, results = [], []
    stop = threading.Event()
    with serving(app) as base:
        def load() -> None:
            with httpx.Client(base_url=base, timeout=60) as http:
                while not stop.is_set():
                    res = http.post("/enhance", json={"drawing": DRAWING.model_dump(mode="json")})
                    results.append((res.status_code, res.headers.get(VERSION_HEADER), res.json()))

        with ThreadPoolExecutor(max_workers=4) as pool:
            loads = [pool.submit(load) for _ in range(3)]
            with httpx.Client(base_url=base, timeout=60) as http:
                for text, valid in texts:
                    res = http.put("/rules/default", content=text, headers={**AUTH, "content-type": "text/yaml"})
                    outcomes.append((valid, res.status_code, res.json().get("version")))
            stop.set()
            for future in loads:
                future.result()
        versions = {v["version"]: v for v in httpx.get(f"{base}/rules/default/versions").json()}
    assert [status for valid, status, _ in outcomes] == [200 if valid else 422 for valid, _, _ in outcomes]
    assert results and all(status == 200 for status, _, _ in results)
    for _, header, body in results:
        number = body["rule_base_activation"]
        assert header == f"default={number}" and body["rule_base_version"] == versions[number]["rule_base_version"]
        assert body["rule_base_version"] != "broken"


def test_a_rule_base_of_another_kind_is_refused_where_it_is_used(client):
    wrong = _enhance(client, "potholes")
    assert wrong.status_code == 422 and wrong.json()["error"] == "S107"
    assert wrong.json()["diagnostics"][0]["field"] == "body.rules" and "needs a lines rule base" in wrong.json()["message"]
    image = client.post("/enhance/image?rules=seams", content=b"not read")
    assert image.status_code == 422 and image.json()["diagnostics"][0]["field"] == "query.rules"
    hypotheses = client.post("/hypotheses", json={"drawing": DRAWING.model_dump(mode="json"), "workpiece": "WP-STIFF",
                                                  "camera": "thesis-mx", "rules": "default"})
    assert hypotheses.status_code == 422 and hypotheses.json()["error"] == "S107"
    assert hypotheses.json()["diagnostics"][0]["field"] == "body.rules"
    seams = default_rules_path("seams").read_text(encoding="utf-8").replace("name: seams", "name: default", 1)
    swapped = _put(client, "default", seams)
    assert swapped.status_code == 422 and swapped.json()["error"] == "S107"
    assert {r["name"]: r["kind"] for r in client.get("/rules").json()} == {
        "default": "lines", "linesel-1992": "lines", "potholes": "potholes", "seams": "seams"}


def test_bad_names_and_texts_naming_another_rule_base(client):
    other = _put(client, "mine", DEFAULT)
    assert other.status_code == 422 and other.json()["error"] == "S108"
    assert _put(client, "bad name!", DEFAULT).json()["error"] == "S100"
    assert _put(client, "..hidden", DEFAULT).json()["error"] == "S100"
    assert _put(client, "lint", DEFAULT).json()["error"] == "S100"
    as_json = client.put("/rules/default", content=json.dumps({"text": _text("json")}),
                         headers={**AUTH, "content-type": "application/json"})
    assert as_json.status_code == 200 and as_json.json()["rule_base_version"] == "json"


@pytest.mark.parametrize("name", ["\x00default", "default\n", "../store/default", "a/b", "default\x00"])
def test_a_name_the_store_cannot_hold_is_an_unknown_rule_base_never_a_path(client, tmp_path, name):
    # Found by tests/fuzz/run_long.py: a NUL byte in "rules" reached os.stat and gave a 500.
    answer = _enhance(client, name)
    assert answer.status_code == 404 and answer.json()["error"] == "S101"
    quoted = urllib.parse.quote(name, safe="")
    assert client.get("/rules/" + quoted).status_code == 404
    assert _put(client, quoted, DEFAULT).status_code in (404, 422)  # a "/" does not even reach the route
    assert not (tmp_path / "default").exists()


def test_a_store_that_cannot_be_written_activates_nothing(tmp_path):
    (tmp_path / "file").write_text("not a folder", encoding="utf-8")
    client = TestClient(create_app(rules_dir=RULES_DIR, db_path=tmp_path / "none.sqlite",
                                   rules_store=tmp_path / "file" / "store", token=TOKEN))
    res = _put(client, "default", _text("b"))
    assert res.status_code == 503 and res.json()["error"] == "S111" and str(tmp_path) not in res.text
    assert _enhance(client).json()["rule_base_version"] == "2.3"


def test_the_store_keeps_texts_whole_with_a_state_naming_them(tmp_path):
    catalogue = RuleCatalogue(RULES_DIR, store=tmp_path / "store")
    catalogue.replace("default", _text("b"))
    history = RuleStore(tmp_path / "store").history("default")
    assert (history.active, history.previous, sorted(history.versions)) == (2, [1], [1, 2])
    assert history.versions[2].text == _text("b") and history.versions[1].text == DEFAULT
    assert not list((tmp_path / "store").rglob("*.tmp"))


def _children(pid: int) -> list[int]:
    """The worker processes of the server ``pid`` (its spawned children; not multiprocessing's resource tracker)."""
    found = [int(c) for task in Path(f"/proc/{pid}/task").iterdir() for c in (task / "children").read_text().split()]
    return [c for c in found if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()]


def _cpu(pid: int) -> int:
    """Clock ticks of CPU process ``pid`` used so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])


def test_serve_with_two_workers_runs_an_upload_in_both(tmp_path):
    token_file = tmp_path / "token"
    token_file.write_text(TOKEN, encoding="utf-8")
    port = free_port()
    server = subprocess.Popen(
        [str(Path(sys.executable).parent / "hephaestos"), "serve", "--port", str(port), "--workers", "2",
         "--rules", str(RULES_DIR), "--db", str(tmp_path / "none.sqlite"), "--rules-store", str(tmp_path / "store"),
         "--token-file", str(token_file)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                httpx.get(f"{base}/health", timeout=5).raise_for_status()
                break
            except httpx.TransportError:
                assert server.poll() is None and time.monotonic() < deadline, server.stderr.read().decode()
                time.sleep(0.2)
        put = httpx.put(f"{base}/rules/default", content=_text("both"), headers={**AUTH, "content-type": "text/yaml"},
                        timeout=60)
        assert put.status_code == 200 and put.json()["version"] == 2
        workers = _children(server.pid)
        assert len(workers) == 2
        before = {pid: _cpu(pid) for pid in workers}
        body = {"drawing": DRAWING.model_dump(mode="json")}

        def post(_) -> httpx.Response:  # a connection each: the two processes take turns at the socket
            return httpx.post(f"{base}/enhance", json=body, headers={"connection": "close"}, timeout=60)

        with ThreadPoolExecutor(max_workers=4) as pool:
            answers = list(pool.map(post, range(24)))
        assert all(r.headers[VERSION_HEADER] == "default=2" and r.json()["rule_base_version"] == "both"
                   for r in answers)
        assert all(_cpu(pid) > before[pid] for pid in workers)  # both processes answered some
    finally:
        server.terminate()
        server.wait(timeout=30)


def test_the_openapi_schema_documents_the_live_routes(client):
    paths = client.get("/openapi.json").json()["paths"]
    put = paths["/rules/{name}"]["put"]
    assert {"200", "201", "401", "403", "422", "503"} <= set(put["responses"]) and "text/yaml" in put["requestBody"][
        "content"]
    assert put["security"] == [{"token": []}] and "security" not in paths["/rules"]["get"]  # /docs: "Authorize"
    assert {"401", "409"} <= set(paths["/rules/{name}/restore"]["post"]["responses"])
    assert paths["/rules/{name}/versions"]["get"]["responses"]["200"]["content"]["application/json"]["schema"][
        "items"]["$ref"].endswith("/RuleVersionInfo")
    assert "/rules/{name}/text" in paths and "/" not in paths and "/docs" not in paths
