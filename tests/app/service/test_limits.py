"""What one request may cost the service (issue 12, item 1): bodies, drawings, images, time; /health answers."""

from __future__ import annotations

import asyncio
import struct
import time
import warnings
import zlib

import httpx
import pytest

from hephaestos.app.service import create_app
from hephaestos.app.service.limits import Limits
from hephaestos.engine import RULES_DIR

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # starlette's TestClient prefers httpx2 and says so at import
    from fastapi.testclient import TestClient


def _app(tmp_path, **limits):
    return create_app(rules_dir=RULES_DIR, db_path=tmp_path / "none.sqlite", rules_store=tmp_path / "store",
                      limits=Limits(**limits))


def _chunks(data: bytes, size: int = 200):
    for k in range(0, len(data), size):
        yield data[k:k + size]


@pytest.mark.parametrize("route", ["/enhance", "/rules/lint", "/detect", "/hypotheses"])
def test_a_chunked_body_over_the_limit_is_refused_on_every_route(tmp_path, route):
    client = TestClient(_app(tmp_path, max_body_bytes=1000))
    res = client.post(route, content=_chunks(b"x" * 5000), headers={"content-type": "application/json"})
    assert "content-length" not in res.request.headers  # sent in chunks, declaring no length
    assert res.status_code == 413 and res.json()["error"] == "S104"
    assert "(sent " in res.json()["message"] and "is larger than the 1000 bytes accepted" in res.json()["message"]
    small = client.post("/rules/lint", content=_chunks(b'name: x\nversion: "1"\nstages: []\n', 8))
    assert small.status_code == 200 and small.json()["diagnostics"][0]["code"] == "E112"


def _lines_json(count: int) -> bytes:
    line = b'{"id":%d,"x1":0,"y1":0,"x2":9,"y2":1}'
    return (b'{"drawing":{"width":10,"height":10,"lines":[' + b",".join(line % (k + 1) for k in range(count))
            + b"]}}")


def test_a_drawing_of_a_million_lines_is_refused_before_it_is_parsed(tmp_path):
    client = TestClient(_app(tmp_path))
    body = _lines_json(1_000_000)  # 40 MB, under the body limit; it grew the server to 24 GB
    start = time.perf_counter()
    res = client.post("/enhance", content=body, headers={"content-type": "application/json"})
    assert res.status_code == 413 and res.json()["error"] == "S113"
    assert res.json()["diagnostics"][0]["field"] == "body.drawing.lines"
    assert time.perf_counter() - start < 10  # parsing and judging it took minutes and gigabytes
    few = TestClient(_app(tmp_path, max_lines=3)).post("/enhance", content=_lines_json(4),
                                                       headers={"content-type": "application/json"})
    assert few.status_code == 413 and "the drawing has 4 lines, more than the 3 accepted" in few.json()["message"]


def _slow_rule_base() -> str:
    """A valid rule base that takes seconds to lint: many stages of many rules."""
    rule = "      - {{id: r{0}, when: 'length > {0} and contrast < 5 or steepness > 1', then: [reject]}}\n"
    stages = "".join(f"  - name: s{s}\n    rules:\n" + "".join(rule.format(s * 120 + k) for k in range(120))
                     for s in range(13))
    return 'name: slow\nversion: "1"\nstages:\n' + stages


def test_a_slow_lint_does_not_stop_health_answering(tmp_path):
    app = _app(tmp_path)
    text = _slow_rule_base().encode()

    async def scenario():
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://test") as client:
            async def lint():
                answer = await client.post("/rules/lint", content=text)
                return answer, time.perf_counter()

            linting = asyncio.create_task(lint())
            await asyncio.sleep(0.2)  # the lint has started
            health = await client.get("/health")
            answered = time.perf_counter()
            linted, done = await linting
            return health, answered, linted, done

    health, answered, linted, done = asyncio.run(scenario())
    assert health.status_code == 200 and linted.status_code == 200 and linted.json()["ok"]
    assert answered < done - 0.3, "/health waited for the lint to finish"


def test_work_past_the_time_limit_is_answered_503(tmp_path):
    client = TestClient(_app(tmp_path, time_limit_s=0.05))
    res = client.post("/rules/lint", content=_slow_rule_base().encode())
    assert res.status_code == 503 and res.json()["error"] == "S112" and res.headers["retry-after"] == "1"
    assert "took longer than the 0.05 s allowed" in res.json()["message"]
    assert client.get("/health").status_code == 200


def _png_header(width: int, height: int) -> bytes:
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + b"IHDR" + ihdr + struct.pack(">I", zlib.crc32(b"IHDR" + ihdr))


def test_an_upload_declaring_too_many_pixels_is_refused_before_it_is_decoded(tmp_path):
    client = TestClient(_app(tmp_path, max_pixels=1_000_000))
    for route in ("/detect", "/enhance/image", "/hypotheses/image?camera=c&potholes=true"):
        res = client.post(route, files={"file": ("huge.png", _png_header(20000, 20000))})
        assert res.status_code == 413 and res.json()["error"] == "S203", route
        assert "huge.png: the PNG header declares 20000x20000 pixels" in res.json()["message"]
        assert res.json()["diagnostics"][0]["field"] == "body"
