"""The service's routes under arbitrary bodies: every answer is a 2xx or a 4xx ErrorResponse, never a 500."""

from __future__ import annotations

import json
import tempfile
import warnings
from pathlib import Path

import cv2
import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from hephaestos.app.service import create_app
from hephaestos.app.service.limits import Limits
from hephaestos.engine import RULES_DIR
from hephaestos.models import Line, LineAttributes, LineDrawing
from tests.fuzz.conftest import COUNTS, budget
from tests.fuzz.strategies import YAML_TOKENS, near
from tests.fuzz.test_fuzz_drawings import JSON_TOKENS
from tests.fuzz.test_fuzz_images import IMAGE_TOKENS
from tests.fuzz.test_fuzz_rules import SEEDS as RULE_SEEDS

with warnings.catch_warnings():
    # starlette's TestClient prefers httpx2 and says so at import; httpx (the test extra) works the same.
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

_FOLDER = Path(tempfile.mkdtemp(prefix="hephaestos-fuzz-routes-"))
# No domain database: the routes that need one answer S103, the others run.
CLIENT = TestClient(create_app(rules_dir=RULES_DIR, db_path=_FOLDER / "none.sqlite", rules_store=_FOLDER / "store",
                               limits=Limits(max_lines=2000, time_limit_s=30, max_pixels=1_000_000)))

_DRAWING = LineDrawing(width=100, height=80, lines=[
    Line(id=1, x1=0, y1=0, x2=60, y2=0, attributes=LineAttributes(contrast=6.5, sigma_intercept=1e-05)),
    Line(id=2, x1=5, y1=5, x2=5, y2=70)]).model_dump(mode="json", exclude_none=True)
ENHANCE_SEEDS = [json.dumps({"drawing": _DRAWING}), json.dumps({"drawing": _DRAWING, "rules": "linesel-1992",
                                                                 "parameters": {"MAXLINELENGTH": "5mm"}})]
_GREY = np.full((40, 50), 60, np.uint8)
_GREY[10:30, 10:40] = 180
IMAGE_SEEDS = [cv2.imencode(".png", _GREY)[1].tobytes(), cv2.imencode(".pgm", _GREY)[1].tobytes()]


def _answered(res) -> None:
    assert res.status_code < 500, res.text
    if res.status_code >= 400:
        body = res.json()
        assert body["error"] and body["message"]


@budget(200, deadline_ms=20000)
@given(near(RULE_SEEDS, YAML_TOKENS))
def test_lint_answers_every_text(text):
    COUNTS["route /rules/lint"] += 1
    _answered(CLIENT.post("/rules/lint", content=text.encode("utf-8", "surrogatepass"),
                          headers={"content-type": "text/yaml"}))


@budget(300, deadline_ms=20000)
@given(near(ENHANCE_SEEDS, JSON_TOKENS, max_edits=5))
def test_enhance_answers_every_body(text):
    COUNTS["route /enhance"] += 1
    _answered(CLIENT.post("/enhance", content=text.encode("utf-8", "surrogatepass"),
                          headers={"content-type": "application/json"}))


@budget(150, deadline_ms=20000)
@given(near(IMAGE_SEEDS, IMAGE_TOKENS, max_edits=4), st.sampled_from(["/detect", "/enhance/image"]))
def test_image_routes_answer_every_upload(data, route):
    COUNTS[f"route {route}"] += 1
    _answered(CLIENT.post(route, content=data))
