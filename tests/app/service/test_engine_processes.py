"""The service's engine processes (issue 12): one queue for every request, crashes and overruns contained."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import time
import warnings

import pytest

from hephaestos.app.service import create_app
from hephaestos.app.service.engine_processes import EngineProcessDied, EngineProcesses
from hephaestos.app.service.errors import ServiceError
from hephaestos.app.service.limits import Limits
from hephaestos.engine import RULES_DIR
from hephaestos.models import Line, LineDrawing

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # starlette's TestClient prefers httpx2 and says so at import
    from fastapi.testclient import TestClient

DRAWING = LineDrawing(width=200, height=200, lines=[
    Line(id=1, x1=10, y1=10, x2=150, y2=10), Line(id=2, x1=10, y1=40, x2=12, y2=41),
    Line(id=3, x1=152, y1=10, x2=190, y2=11), Line(id=4, x1=20, y1=60, x2=20, y2=180)])


# Jobs: module-level, so that an engine process (spawned) can import them by name.
def _pid() -> int:
    return os.getpid()


def _crash() -> None:
    os.kill(os.getpid(), signal.SIGSEGV)  # what a crash inside durable_rules' C code does


def _sleep_then_pid(seconds: float) -> tuple[float, int]:
    start = time.time()
    time.sleep(seconds)
    return start, os.getpid()


def _refuse() -> None:
    raise ServiceError.at_field(422, "S100", "refused in the engine process", "body.x")


def _fail() -> None:
    raise ValueError("a bug")


async def _gather(coroutines, timeout: float = 60):
    """Every coroutine's answer, run together in the loop of the caller."""
    return await asyncio.wait_for(asyncio.gather(*coroutines), timeout)


@pytest.fixture(scope="module")
def loop_and_processes():
    """Two engine processes, used from one event loop (as the service does)."""
    loop = asyncio.new_event_loop()
    processes = loop.run_until_complete(_started(2))
    yield loop, processes
    processes.close()
    loop.close()


async def _started(count: int) -> EngineProcesses:
    return EngineProcesses(count)


def test_jobs_run_in_the_engine_processes_and_their_errors_come_back_whole(loop_and_processes):
    loop, processes = loop_and_processes
    pids = set(loop.run_until_complete(_gather(processes.run(60, _pid) for _ in range(6))))
    assert pids <= set(processes.pids) and os.getpid() not in pids
    with pytest.raises(ServiceError) as caught:
        loop.run_until_complete(processes.run(60, _refuse))
    assert caught.value.status == 422 and caught.value.body.diagnostics[0].field == "body.x"
    with pytest.raises(ValueError, match="a bug") as failed:  # an unexpected error says where it was raised
        loop.run_until_complete(processes.run(60, _fail))
    assert any("in engine process" in note and "_fail" in note for note in failed.value.__notes__)
    with pytest.raises(Exception, match="pickle"):  # a job that cannot be sent fails alone
        loop.run_until_complete(processes.run(60, _sleep_then_pid, lambda: 0))
    assert loop.run_until_complete(processes.run(60, _pid)) in processes.pids


def test_requests_wait_in_one_queue_first_come_first_served(loop_and_processes):
    loop, processes = loop_and_processes

    async def scenario():
        jobs = []
        for k in range(6):  # two at a time run; the others wait in the order they came
            jobs.append(asyncio.create_task(processes.run(60, _sleep_then_pid, 0.3)))
            await asyncio.sleep(0.02)
        return await asyncio.gather(*jobs)

    answers = loop.run_until_complete(scenario())
    starts = [start for start, _ in answers]
    assert starts == sorted(starts)
    assert {pid for _, pid in answers} == set(processes.pids)  # both processes took their turns


def test_a_crashed_engine_process_fails_only_its_request_and_is_started_again(loop_and_processes, caplog):
    loop, processes = loop_and_processes
    before = set(processes.pids)

    async def scenario():
        crash = asyncio.create_task(processes.run(60, _crash))
        others = [asyncio.create_task(processes.run(60, _sleep_then_pid, 0.2)) for _ in range(3)]
        return await asyncio.gather(crash, *others, return_exceptions=True)

    crashed, *others = loop.run_until_complete(scenario())
    assert isinstance(crashed, EngineProcessDied) and "was started again" in str(crashed)
    assert f"exit code {-signal.SIGSEGV}" in caplog.text and "running a request" in caplog.text
    assert all(isinstance(answer, tuple) for answer in others)
    after = set(processes.pids)
    assert len(after) == 2 and len(after & before) == 1  # the crashed one was replaced
    assert set(loop.run_until_complete(_gather(processes.run(60, _pid) for _ in range(4)))) <= after


def test_a_job_past_its_time_limit_is_killed_not_abandoned(loop_and_processes):
    loop, processes = loop_and_processes
    start = time.perf_counter()
    with pytest.raises(TimeoutError):
        loop.run_until_complete(processes.run(0.5, _sleep_then_pid, 30))
    assert time.perf_counter() - start < 5
    # the killed process's place was taken: every process answers at once, none is still sleeping
    answers = loop.run_until_complete(_gather((processes.run(10, _pid) for _ in range(4)), timeout=20))
    assert set(answers) <= set(processes.pids)


def _app(tmp_path, processes: int, **limits):
    return create_app(rules_dir=RULES_DIR, db_path=tmp_path / "none.sqlite", rules_store=tmp_path / "store",
                      limits=Limits(**limits), engine_processes=processes)


def _without_times(result: dict) -> dict:
    for stage in result["stages"]:
        stage.pop("seconds")
    return result


def test_the_service_gives_the_same_answers_from_engine_processes_as_from_threads(tmp_path):
    body = {"drawing": DRAWING.model_dump(mode="json"), "rules": "default", "parameters": {"MINLINELENGTH": 5}}
    threads = TestClient(_app(tmp_path, 0)).post("/enhance", json=body)
    with TestClient(_app(tmp_path, 1)) as client:
        assert client.app.state.engine_processes is not None
        processed = client.post("/enhance", json=body)
        refused = client.post("/enhance", json={**body, "parameters": {"NO_SUCH": 1}})
        unread = client.post("/enhance", json={**body, "drawing": {"width": "ten", "height": 5, "lines": []}})
    assert threads.status_code == processed.status_code == 200
    assert threads.headers["x-rule-base-version"] == processed.headers["x-rule-base-version"]
    assert _without_times(threads.json()) == _without_times(processed.json())
    assert refused.status_code == 422 and refused.json()["diagnostics"][0]["field"] == "body.parameters.NO_SUCH"
    assert unread.status_code == 422 and unread.json()["diagnostics"][0]["field"] == "body.drawing.width"


def test_a_lint_past_the_time_limit_is_stopped_and_the_service_goes_on(tmp_path):
    from tests.app.service.test_limits import _slow_rule_base

    with TestClient(_app(tmp_path, 1, time_limit_s=0.3)) as client:
        before = client.app.state.engine_processes.pids
        res = client.post("/rules/lint", content=_slow_rule_base().encode())
        assert res.status_code == 503 and res.json()["error"] == "S112" and "was stopped" in res.json()["message"]
        deadline = time.monotonic() + 10  # killed at once; the next one is started by its feeding thread
        while client.app.state.engine_processes.pids == before and time.monotonic() < deadline:
            time.sleep(0.05)
        assert client.app.state.engine_processes.pids != before
        client.app.state.limits = Limits()  # time for the new process to start and compile the rule base
        again = client.post("/enhance", json={"drawing": DRAWING.model_dump(mode="json")})
        assert again.status_code == 200, again.text


def test_a_bad_json_body_is_located_as_before(tmp_path):
    client = TestClient(_app(tmp_path, 0))
    broken = client.post("/enhance", content=b'{"drawing": {"width": 10, ', headers={"content-type": "application/json"})
    assert broken.status_code == 422 and broken.json()["error"] == "S100"
    assert broken.json()["diagnostics"][0]["field"].startswith("body")
    wrong = client.post("/enhance", content=json.dumps({"drawing": {"width": "ten", "height": 5, "lines": []}}),
                        headers={"content-type": "application/json"})
    assert wrong.status_code == 422 and wrong.json()["diagnostics"][0]["field"] == "body.drawing.width"
