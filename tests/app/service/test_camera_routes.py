"""``POST /cameras/calibrate``: chessboard uploads in, the calibrated record stored and returned (issue 13)."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest

from hephaestos.app.service import create_app
from hephaestos.domain_db import Camera, Chessboard, DomainDB, bundled_fixture
from hephaestos.domain_db.files import init_db
from hephaestos.engine import RULES_DIR
from hephaestos.simulation.chessboard import render_chessboard_views

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message=r".*install `httpx2`")
    from fastapi.testclient import TestClient

DTU = next(c for c in bundled_fixture().cameras if c.name == "dtu-calibrated")
BOARD = Chessboard(cols=9, rows=7, square_mm=20)
QUERY = {"name": "gantry", "board": "9x7", "square_mm": 20}


@pytest.fixture(scope="module")
def pngs() -> list[bytes]:
    views = render_chessboard_views(DTU, BOARD, 7, seed=8, noise=2.0, fill=(0.5, 0.9))
    return [cv2.imencode(".png", v.image)[1].tobytes() for v in views]


@pytest.fixture()
def db_path(tmp_path):
    path = tmp_path / "domain.sqlite"
    with DomainDB(path) as db:
        init_db(db)
    return path


# Calibrating writes the domain database: the route needs the service's token.
TOKEN = "camera-test-token-0123"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture()
def client(db_path) -> TestClient:
    return TestClient(create_app(rules_dir=RULES_DIR, db_path=db_path, token=TOKEN), headers=AUTH)


def _files(pngs, names=None):
    names = names or [f"board-{k}.png" for k in range(len(pngs))]
    return [("file", (n, data, "image/png")) for n, data in zip(names, pngs)]


def test_a_calibration_is_stored_and_returned(client, db_path, pngs):
    res = client.post("/cameras/calibrate", params={**QUERY, "skew": "true"}, files=_files(pngs))
    assert res.status_code == 200, res.text
    camera = Camera.model_validate(res.json())
    assert abs(camera.intrinsics.fx - DTU.intrinsics.fx) / DTU.intrinsics.fx < 0.005
    report = camera.calibration
    assert report.rms_px < 0.2 and report.std.skew is not None
    assert {v.name for v in report.images} | {r.name for r in report.rejected} == {f"board-{k}.png" for k in range(7)}
    with DomainDB(db_path) as db:
        assert db.camera("gantry") == camera


def test_too_few_boards_is_refused_with_a_diagnostic_per_image_and_nothing_stored(client, db_path, pngs):
    blank = cv2.imencode(".png", np.full((240, 320), 120, np.uint8))[1].tobytes()
    res = client.post("/cameras/calibrate", params=QUERY,
                      files=_files(pngs[:3] + [blank], ["a.png", "b.png", "c.png", "blank.png"]))
    assert res.status_code == 422
    body = res.json()
    assert body["error"] == "S400" and "too few usable images: 3 of 4" in body["message"]
    located = [(d["field"], d["file"]) for d in body["diagnostics"][1:]]
    assert located == [("body.file.3", "blank.png")]
    assert "board not found" in body["diagnostics"][1]["message"]
    with DomainDB(db_path) as db:
        assert "gantry" not in {n for n, _ in db.names("cameras")}


def test_an_existing_camera_needs_replace(client, pngs):
    res = client.post("/cameras/calibrate", params={**QUERY, "name": "dtu-calibrated"}, files=_files(pngs))
    assert res.status_code == 409 and res.json()["error"] == "S106"
    assert res.json()["diagnostics"][0]["field"] == "query.name"
    res = client.post("/cameras/calibrate", params={**QUERY, "name": "dtu-calibrated", "replace": "true"},
                      files=_files(pngs))
    assert res.status_code == 200, res.text


@pytest.mark.parametrize("params, files, status, code, field", [
    ({**QUERY, "board": "9by7"}, None, 422, "S100", "query.board"),
    ({**QUERY, "square_mm": -1}, None, 422, "S100", "query.square_mm"),
    ({**QUERY, "name": "bad name"}, None, 422, "S100", "body.file"),
    (QUERY, [("file", ("x.png", b"not a png", "image/png"))], 422, "S200", "body.file.0"),
    (QUERY, [("image", ("x.png", b"data", "image/png"))], 422, "S100", "body.image"),
])
def test_bad_requests_name_the_field(client, pngs, params, files, status, code, field):
    res = client.post("/cameras/calibrate", params=params, files=files or _files(pngs))
    assert res.status_code == status, res.text
    body = res.json()
    assert body["error"] == code and body["diagnostics"][0]["field"] == field


def test_a_raw_body_is_refused_and_a_service_without_database_says_so(client, pngs, tmp_path):
    res = client.post("/cameras/calibrate", params=QUERY, content=pngs[0], headers={"content-type": "image/png"})
    assert res.status_code == 422 and "multipart form" in res.json()["message"]
    bare = TestClient(create_app(rules_dir=RULES_DIR, db_path=tmp_path / "none.sqlite", token=TOKEN), headers=AUTH)
    res = bare.post("/cameras/calibrate", params=QUERY, files=_files(pngs))
    assert res.status_code == 422 and res.json()["error"] == "S103"


def test_the_openapi_schema_documents_the_route(client):
    schema = client.get("/openapi.json").json()
    route = schema["paths"]["/cameras/calibrate"]["post"]
    assert route["responses"]["200"]["content"]["application/json"]["schema"]["$ref"].endswith("/Camera")
    assert route["requestBody"]["content"]["multipart/form-data"]["schema"]["properties"]["file"]["type"] == "array"
    assert {p["name"] for p in route["parameters"]} >= {"name", "board", "square_mm", "skew", "max_rms_px", "replace"}
    assert "CalibrationReport" in schema["components"]["schemas"]
