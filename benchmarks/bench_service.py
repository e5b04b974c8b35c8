"""The HTTP service: what answering over HTTP costs, its throughput under load, and live rule base changes.

Enhance
    Drawings of 300 and 3,000 lines (``bench_engine.drawing``: detector-like segments at the
    benchmark density) judged by ``rules/linesel-1992.yaml``. Three ways in, each timed as the
    median of ``--repeat`` calls after one warm-up: the Python API (``Engine.enhance``), the
    service in process (FastAPI's TestClient: JSON encoding, validation, routing, the answer's
    JSON), and the service over a socket (``hephaestos serve`` in a subprocess, ``httpx``).
    The ratio is each time over the API's.

Detect
    ``samples/scene.png`` through ``detect_image`` (the API) and through ``POST /detect``
    (multipart upload, over the socket).

Load
    ``POST /enhance`` of one 300-line drawing with the default rule base, from 1, 2, 4 and 8
    client threads (each with its own keep-alive connection, a request as soon as the last was
    answered) for ``--seconds`` each, against ``hephaestos serve --workers W`` (one HTTP process,
    W engine processes) for each W of ``--workers``: requests per second, median and 99th
    percentile latency, errors. The peer, in the same run, is the arrangement the service had
    before: W uvicorn processes on one socket, each a whole app whose work runs in its own
    threads (:func:`peer_app`). The client runs on the same machine and takes some of its
    cores; it reads only the version fields of each answer. The engine's own time per drawing
    (``Engine.enhance``, median) is measured in the same run, before and after, since the
    machine is shared.

Replacements
    The same load at concurrency 8 while ``--replacements`` uploads (``PUT /rules/default``)
    alternate between a valid text (its own ``version:`` and a ``MINLINELENGTH`` of its own) and
    a text with a lint error. Counted: failed requests, results of a refused text, and results
    whose version (header and ``rule_base_activation``) is not the version whose text they show
    (``rule_base_version``, ``parameters.MINLINELENGTH``).

Loopback only; every phase is bounded in time and in requests.
Run: ``python benchmarks/bench_service.py [--repeat 7] [--seconds 10] [--workers 1 2] [--replacements 100]
[--no-peer]``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from pathlib import Path

import httpx

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_engine import drawing  # noqa: E402

from hephaestos.engine import Engine, RULES_DIR  # noqa: E402
from hephaestos.engine.api import default_rules_path  # noqa: E402
from hephaestos.app.service import create_app  # noqa: E402

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message=r".*install `httpx2`")
    from fastapi.testclient import TestClient  # noqa: E402

THESIS = default_rules_path("linesel-1992")
DEFAULT = default_rules_path("default")
SAMPLE = HERE.parent / "samples" / "scene.png"
TOKEN = "bench-service-token-0123456789"
MAX_REQUESTS = 5000  # per load phase, whatever --seconds says
# The version fields lead the answer's JSON (EnhancementResult's field order): read them from its head.
_FIELDS = re.compile(rb'"rule_base_version":"([^"]*)".*?"rule_base_activation":(\d+|null)')
_MINLINE = re.compile(rb'"MINLINELENGTH":([0-9.eE+-]+)')


def median_times(funcs, repeat: int) -> list[float]:
    """Median wall time of each function over ``repeat`` rounds after a warm-up round.

    The functions take turns within a round, so that a change in the machine's load (it is
    shared) falls on all of them alike.
    """
    times: list[list[float]] = [[] for _ in funcs]
    for round_ in range(repeat + 1):
        for func, kept in zip(funcs, times):
            start = time.perf_counter()
            func()
            if round_:
                kept.append(time.perf_counter() - start)
    return [statistics.median(t) for t in times]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


#: Settings of :func:`peer_app` (JSON), from the benchmark to the peer's uvicorn processes.
PEER_ENV = "BENCH_SERVICE_PEER"


def peer_app():
    """The peer's app in one of its uvicorn processes (uvicorn's factory): threads, no engine processes."""
    settings = json.loads(os.environ[PEER_ENV])
    return create_app(rules_dir=settings["rules"], db_path=settings["db"], rules_store=settings["store"],
                      token=settings["token"])


class Server:
    """``hephaestos serve`` (or, given ``peer_workers``, the peer) on a free loopback port, for the ``with`` block."""

    def __init__(self, *args: str, peer_workers: int | None = None):
        self.args = list(args)
        self.peer_workers = peer_workers

    def _command(self, port: int) -> tuple[list[str], dict[str, str]]:
        if self.peer_workers is None:
            script = Path(sys.executable).parent / "hephaestos"
            return [str(script), "serve", "--host", "127.0.0.1", "--port", str(port), *self.args], dict(os.environ)
        options = dict(zip(self.args[::2], self.args[1::2]))
        settings = {"rules": options["--rules"], "store": options["--rules-store"], "db": options.get("--db"),
                    "token": Path(options["--token-file"]).read_text(encoding="utf-8").strip()}
        command = [sys.executable, "-m", "uvicorn", "bench_service:peer_app", "--factory", "--app-dir", str(HERE),
                   "--host", "127.0.0.1", "--port", str(port), "--workers", str(self.peer_workers),
                   "--log-level", "warning"]
        return command, {**os.environ, PEER_ENV: json.dumps(settings)}

    def __enter__(self) -> "Server":
        port = _free_port()
        command, environment = self._command(port)
        self.process = subprocess.Popen(command, env=environment, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.base = f"http://127.0.0.1:{port}"
        self.http = httpx.Client(base_url=self.base, timeout=60)
        deadline = time.monotonic() + 60
        while True:
            try:
                self.http.get("/health").raise_for_status()
                return self
            except httpx.TransportError:
                if self.process.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError("hephaestos serve did not start") from None
                time.sleep(0.1)

    def __exit__(self, *exc) -> None:
        self.http.close()
        self.process.terminate()
        self.process.wait(timeout=30)


def _checked(response: httpx.Response) -> httpx.Response:
    response.raise_for_status()
    return response


def enhance_table(repeat: int, server: Server) -> list[str]:
    engine = Engine.load(THESIS)
    client = TestClient(create_app(rules_dir=[THESIS]))
    rows = ["| lines | API (ms) | service in process (ms) | ratio | service over HTTP (ms) | ratio |",
            "|---:|---:|---:|---:|---:|---:|"]
    for n in (300, 3000):
        d = drawing(n)
        body = {"drawing": d.model_dump(mode="json"), "rules": "linesel-1992"}
        api, asgi, http = median_times([lambda: engine.enhance(d),
                                        lambda: _checked(client.post("/enhance", json=body)),
                                        lambda: _checked(server.http.post("/enhance", json=body))], repeat)
        rows.append(f"| {n:,} | {api * 1e3:.1f} | {asgi * 1e3:.1f} | {asgi / api:.2f} | {http * 1e3:.1f} "
                    f"| {http / api:.2f} |")
    return rows


def health_row(repeat: int, server: Server) -> str:
    (health,) = median_times([lambda: _checked(server.http.get("/health"))], repeat)
    return f"GET /health over HTTP: {health * 1e3:.1f} ms (the fixed cost of a request)"


def detect_table(repeat: int, server: Server) -> list[str]:
    from hephaestos.vision.pipeline import detect_image

    data = SAMPLE.read_bytes()
    api, http = median_times([lambda: detect_image([SAMPLE]).to_drawing(),
                              lambda: _checked(server.http.post("/detect", files={"file": ("scene.png", data)}))],
                             repeat)
    return ["| image | API (ms) | POST /detect over HTTP (ms) | ratio |", "|---|---:|---:|---:|",
            f"| {SAMPLE.name} | {api * 1e3:.0f} | {http * 1e3:.0f} | {http / api:.2f} |"]


# ------------------------------------------------------------------ load
class Load:
    """``concurrency`` client threads posting one body to ``/enhance`` until ``stop`` is set or time runs out."""

    def __init__(self, base: str, body: bytes, concurrency: int, seconds: float):
        self.base, self.body, self.concurrency, self.seconds = base, body, concurrency, seconds
        self.records: list[tuple[float, int, str, bytes]] = []  # latency, status, header, head of the body
        self.stop = threading.Event()
        self._lock = threading.Lock()

    def _client(self, deadline: float) -> None:
        headers = {"content-type": "application/json"}
        with httpx.Client(base_url=self.base, timeout=60) as http:
            while not self.stop.is_set() and time.monotonic() < deadline and len(self.records) < MAX_REQUESTS:
                start = time.perf_counter()
                try:
                    res = http.post("/enhance", content=self.body, headers=headers)
                    record = (time.perf_counter() - start, res.status_code, res.headers.get("x-rule-base-version", ""),
                              res.content[:2000])
                except httpx.HTTPError as exc:
                    record = (time.perf_counter() - start, 0, "", repr(exc).encode())
                with self._lock:
                    self.records.append(record)

    def run(self) -> float:
        """Run the clients; the elapsed wall time."""
        deadline = time.monotonic() + self.seconds
        threads = [threading.Thread(target=self._client, args=(deadline,)) for _ in range(self.concurrency)]
        start = time.perf_counter()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        return time.perf_counter() - start


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q * (len(ordered) - 1))))]


def _measures(load: Load, elapsed: float) -> tuple[int, float, float, float, int]:
    """Requests, requests/s, p50 and p99 (ms), errors of a load phase."""
    latencies = [r[0] for r in load.records]
    return (len(latencies), len(latencies) / elapsed, statistics.median(latencies) * 1e3,
            _percentile(latencies, 0.99) * 1e3, sum(r[1] != 200 for r in load.records))


def _row(arrangement: str, workers: int, concurrency: int, measured: tuple) -> str:
    count, rate, p50, p99, errors = measured
    return f"| {arrangement} | {workers} | {concurrency} | {count} | {rate:.1f} | {p50:.0f} | {p99:.0f} | {errors} |"


def _engine_ms(body_drawing, repeat: int) -> tuple[float, float]:
    """Median wall and CPU time (ms) of ``Engine.enhance`` of the drawing with the default rule base."""
    engine = Engine.load(DEFAULT)
    engine.enhance(body_drawing)
    walls, cpus = [], []
    for _ in range(repeat):
        wall, cpu = time.perf_counter(), time.process_time()
        engine.enhance(body_drawing)
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    return statistics.median(walls) * 1e3, statistics.median(cpus) * 1e3


def _tree(pid: int) -> list[int]:
    """Process ``pid`` and its descendants now (Linux ``/proc``)."""
    found, todo = [], [pid]
    while todo:
        current = todo.pop()
        found.append(current)
        for task in Path(f"/proc/{current}/task").glob("*/children"):
            todo.extend(int(child) for child in task.read_text().split())
    return found


def _cpu_seconds(pids: list[int]) -> float:
    """User plus system CPU time of processes ``pids`` so far (Linux ``/proc``)."""
    total = 0
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except FileNotFoundError:  # a process that ended: its time is not counted
            continue
        total += int(fields[11]) + int(fields[12])
    return total / os.sysconf("SC_CLK_TCK")


ARRANGEMENTS = {"engine processes": False, "peer: uvicorn workers": True}


def load_table(args, store: Path, token_file: Path) -> list[str]:
    d = drawing(300)
    body = json.dumps({"drawing": d.model_dump(mode="json"), "rules": "default"}).encode()
    before = _engine_ms(d, args.repeat)
    rows = ["| arrangement | workers | concurrency | requests | requests/s | p50 (ms) | p99 (ms) | errors |",
            "|---|---:|---:|---:|---:|---:|---:|---:|"]
    measured: dict[tuple[str, int, int], tuple] = {}
    served_cpu = None
    arrangements = [a for a, peer in ARRANGEMENTS.items() if not (peer and args.no_peer)]
    for workers in args.workers:
        for arrangement in arrangements:
            peer_workers = workers if ARRANGEMENTS[arrangement] else None
            with Server("--rules", str(RULES_DIR), "--workers", str(workers), "--rules-store",
                        str(store / f"{arrangement[:4]}{workers}"), "--token-file", str(token_file),
                        peer_workers=peer_workers) as server:
                Load(server.base, body, 2 * workers, 2).run()  # warm-up: every process compiles its engine
                pids = _tree(server.process.pid)
                for concurrency in args.concurrency:
                    load = Load(server.base, body, concurrency, args.seconds)
                    cpu = _cpu_seconds(pids)
                    key = (arrangement, workers, concurrency)
                    measured[key] = _measures(load, load.run())
                    rows.append(_row(*key, measured[key]))
                    if peer_workers is None and workers == 1 and concurrency == 1:  # the requests' CPU alone
                        served_cpu = (_cpu_seconds(pids) - cpu) / len(load.records) * 1e3
    rows.extend(_ratio_rows(measured))
    after = _engine_ms(d, args.repeat)
    rows.append(f"\nEngine.enhance of the same 300-line drawing, default rule base, in this process: "
                f"{before[0]:.0f} ms before the load, {after[0]:.0f} ms after (median of {args.repeat}); "
                f"CPU {before[1]:.0f} and {after[1]:.0f} ms")
    if served_cpu is not None:
        rows.append(f"CPU of the service per request (1 engine process and the HTTP process, concurrency 1): "
                    f"{served_cpu:.0f} ms, so at most {1e3 / served_cpu:.0f} requests/s per core this service has "
                    f"to itself")
    return rows


def _ratio_rows(measured: dict[tuple[str, int, int], tuple]) -> list[str]:
    """Engine processes over the peer at each workers and concurrency both ran."""
    out = []
    for (arrangement, workers, concurrency), ours in measured.items():
        peer = measured.get(("peer: uvicorn workers", workers, concurrency))
        if arrangement != "engine processes" or peer is None:
            continue
        out.append(f"- {workers} workers, concurrency {concurrency}: requests/s {ours[1] / peer[1]:.2f} x the "
                   f"peer's, p99 {ours[3] / peer[3]:.2f} x")
    return ["", "Engine processes against the peer:", *out] if out else []


def _texts(count: int) -> list[tuple[str, str]]:
    """``count`` rule base texts alternating valid and invalid, each with a version of its own."""
    text = DEFAULT.read_text(encoding="utf-8")
    out = []
    for k in range(count):
        version = f'version: "r{k}-{"ok" if k % 2 == 0 else "bad"}"'
        changed = re.sub(r'^version: "[^"]*"', version, text, count=1, flags=re.M)
        if k % 2 == 0:  # a MINLINELENGTH of its own, to tell from a result which text judged it
            changed = changed.replace("MINLINELENGTH: {default: 20,", f"MINLINELENGTH: {{default: {20 + (k + 1) / 1000},")
        else:  # a unit the language does not have: lint refuses it
            changed = changed.replace("MINLINELENGTH: {default: 20, unit: px", "MINLINELENGTH: {default: 20, unit: pc")
        out.append((f"r{k}-{'ok' if k % 2 == 0 else 'bad'}", changed))
    return out


def replacement_table(args, store: Path, token_file: Path) -> list[str]:
    d = drawing(300)
    body = json.dumps({"drawing": d.model_dump(mode="json"), "rules": "default"}).encode()
    texts = _texts(args.replacements)
    workers = max(args.workers)
    outcomes: list[tuple[str, int, int | None]] = []  # its version label, status, version number activated
    with Server("--rules", str(RULES_DIR), "--workers", str(workers), "--rules-store", str(store / "replace"),
                "--token-file", str(token_file)) as server:
        Load(server.base, body, 2 * workers, 2).run()
        load = Load(server.base, body, 8, args.replacement_seconds)

        def replace() -> None:
            headers = {"content-type": "text/yaml", "authorization": f"Bearer {TOKEN}"}
            with httpx.Client(base_url=server.base, timeout=60) as http:
                for label, text in texts:
                    res = http.put("/rules/default", content=text, headers=headers)
                    number = res.json().get("version") if res.status_code == 200 else None
                    outcomes.append((label, res.status_code, number))
                    time.sleep(0.05)
            load.stop.set()

        replacer = threading.Thread(target=replace)
        replacer.start()
        elapsed = load.run()
        replacer.join()
        versions = server.http.get("/rules/default/versions").json()
    by_number = {v["version"]: v["rule_base_version"] for v in versions}
    refused = {label for label, status, _ in outcomes if label.endswith("bad")}
    failed = sum(r[1] != 200 for r in load.records)
    from_refused = mismatched = 0
    seen = set()
    for _, status, header, head in load.records:
        if status != 200:
            continue
        found = _FIELDS.search(head)
        minline = _MINLINE.search(head)
        declared, number = found.group(1).decode(), found.group(2).decode()
        from_refused += declared in refused
        seen.add(number)
        expected_min = 20 + (int(declared[1:].split("-")[0]) + 1) / 1000 if declared.startswith("r") else 20.0
        if (header != f"default={number}" or by_number.get(int(number)) != declared
                or minline is None or abs(float(minline.group(1)) - expected_min) > 1e-9):
            mismatched += 1
    valid_ok = sum(1 for label, status, _ in outcomes if label.endswith("ok") and status == 200)
    invalid_refused = sum(1 for label, status, _ in outcomes if label.endswith("bad") and status == 422)
    latencies = [r[0] for r in load.records]
    return [
        f"{workers} workers, concurrency 8, {len(outcomes)} uploads in {elapsed:.1f} s "
        f"({valid_ok} valid activated, {invalid_refused} invalid refused with 422):",
        f"{len(load.records)} requests ({len(load.records) / elapsed:.1f}/s, p50 {statistics.median(latencies) * 1e3:.0f} ms, "
        f"p99 {_percentile(latencies, 0.99) * 1e3:.0f} ms), {failed} failed, {from_refused} results of a refused "
        f"text, {mismatched} results not naming the version they ran on; {len(seen)} versions seen in results",
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--seconds", type=float, default=10.0, help="Length of each load phase.")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--concurrency", type=int, nargs="+", default=[1, 2, 4, 8])
    parser.add_argument("--replacements", type=int, default=100)
    parser.add_argument("--replacement-seconds", type=float, default=180.0, help="Upper bound of that phase.")
    parser.add_argument("--no-latency", action="store_true", help="Skip the enhance, detect and health tables.")
    parser.add_argument("--no-peer", action="store_true", help="Load only hephaestos serve, not the peer.")
    args = parser.parse_args()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=HERE).stdout.strip()
    print(f"commit {commit or 'unknown'}; medians of {args.repeat} runs after a warm-up\n")
    if not args.no_latency:
        with Server("--rules", str(THESIS)) as server:
            print("\n".join(enhance_table(args.repeat, server)))
            print()
            print("\n".join(detect_table(args.repeat, server)))
            print()
            print(health_row(args.repeat, server))
            print()
    with tempfile.TemporaryDirectory(prefix="bench-service-") as folder:
        token_file = Path(folder) / "token"
        token_file.write_text(TOKEN, encoding="utf-8")
        print("\n".join(load_table(args, Path(folder), token_file)))
        print()
        print("\n".join(replacement_table(args, Path(folder), token_file)))


if __name__ == "__main__":
    main()
