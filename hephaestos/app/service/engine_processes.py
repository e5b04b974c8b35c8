"""The service's engine processes: the CPU-bound work of every request, in one queue (issue 12).

``hephaestos serve --workers N`` runs one HTTP process and N engine processes. The work of a
route (:func:`~hephaestos.app.service.limits.run_limited`) goes to the first engine process that
is free, in the order the requests came, whichever connection they came on. N HTTP processes on
one socket, the design this replaces, pinned each keep-alive connection to the process that
accepted it, and the kernel hands connections out unevenly: the clients of one process waited
for each other while the other core idled (``docs/benchmarks.md``, "The service under load").

An engine process that dies (a crash inside durable_rules) fails only the request it was running
and is started again. One that runs past the request's time limit is killed and started again,
so the work stops, which a thread's cannot. A job is a module-level function and its arguments,
pickled; its answer or exception comes back the same way.
"""

from __future__ import annotations

import asyncio
import importlib
import logging
import multiprocessing
import os
import queue
import signal
import threading
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import Any

import anyio

__all__ = ["EngineProcesses", "EngineProcessDied"]

_log = logging.getLogger(__name__)


class EngineProcessDied(RuntimeError):
    """The engine process running a job ended before it answered."""


#: Imported by an engine process as it starts, so that its first request does not wait for them.
PRELOAD = ("hephaestos.app.service.app",)


def _serve(conn: Connection) -> None:
    """The loop of one engine process: run each job it is sent, answer ``(True, value)`` or ``(False, exc)``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group: the HTTP process stops us
    for module in PRELOAD:
        importlib.import_module(module)
    while True:
        try:
            func, args, kwargs = conn.recv()
        except (EOFError, OSError):  # the HTTP process is gone
            return
        try:
            reply = (True, func(*args, **kwargs))
        except Exception as exc:  # noqa: BLE001 - every error of a job is the request's answer
            # a pickled exception loses its traceback: keep where it came from for the service's log
            exc.add_note(f"in engine process {os.getpid()}:\n{traceback.format_exc()}")
            reply = (False, exc)
        try:
            conn.send(reply)
        except Exception as exc:  # noqa: BLE001 - an answer that does not pickle; nothing was written
            conn.send((False, RuntimeError(f"the answer could not be sent back: {type(exc).__name__}: {exc}")))


@dataclass(eq=False)
class _Job:
    """One request's work, from the queue to the engine process that runs it and back to its future."""

    func: Callable[..., Any]
    args: tuple
    kwargs: dict
    loop: asyncio.AbstractEventLoop
    future: asyncio.Future
    state: str = "waiting"  # then "running" and "done", or "abandoned" (out of time or cancelled)
    engine: "_EngineProcess | None" = None
    lock: threading.Lock = field(default_factory=threading.Lock)

    def abandon(self) -> None:
        """Stop the job: dropped if it waits, its process killed if it runs (the dispatcher starts another)."""
        with self.lock:
            if self.state == "running":
                self.engine.process.kill()
            if self.state in ("waiting", "running"):
                self.state = "abandoned"

    def settle(self, outcome: tuple[bool, Any]) -> None:
        """Give the request its answer (in the event loop), unless it stopped waiting."""
        if self.future.done():
            return
        ok, value = outcome
        if ok:
            self.future.set_result(value)
        else:
            self.future.set_exception(value)


class _EngineProcess:
    """One engine process, the pipe to it and the thread that feeds it jobs from the queue."""

    def __init__(self, context: multiprocessing.context.BaseContext):
        self._context = context
        self._start()

    def _start(self) -> None:
        ours, theirs = self._context.Pipe()
        self.process = self._context.Process(target=_serve, args=(theirs,), name="hephaestos-engine", daemon=True)
        self.process.start()
        theirs.close()
        self.conn = ours

    def _call(self, job: _Job) -> tuple[bool, Any]:
        """Send one job and wait for its answer, ``(True, value)`` or ``(False, exception)``."""
        try:
            self.conn.send((job.func, job.args, job.kwargs))
            return self.conn.recv()
        except (EOFError, OSError):
            return False, EngineProcessDied(f"the engine process (pid {self.process.pid}) ended while running "
                                            "the request; it was started again")
        except Exception as exc:  # noqa: BLE001 - a job that does not pickle: nothing was sent
            return False, exc

    def feed(self, jobs: queue.Queue, closing: threading.Event) -> None:
        """Run the jobs of the queue one after the other, until it gives None (a thread's loop).

        The next job is sent as soon as an answer came back, without waiting for the event loop.
        """
        while (job := jobs.get()) is not None:
            with job.lock:
                if job.state != "waiting":  # abandoned while it waited
                    continue
                job.state, job.engine = "running", self
            ok, value = self._call(job)
            with job.lock:
                abandoned, job.state = job.state == "abandoned", "done"
            if closing.is_set():
                return
            if abandoned or isinstance(value, EngineProcessDied):  # killed, or it died: a new one
                self.process.join(timeout=5)
                _log.warning("engine process %s ended (exit code %s) %s; starting another", self.process.pid,
                             self.process.exitcode, "past its time limit" if abandoned else "running a request")
                self._restart()
            if not abandoned:
                try:
                    job.loop.call_soon_threadsafe(job.settle, (ok, value))
                except RuntimeError:  # the event loop is closed: nobody waits for the answer
                    pass

    def _restart(self) -> None:
        self.stop()
        self._start()

    def stop(self) -> None:
        self.process.kill()
        self.process.join()
        self.conn.close()


class EngineProcesses:
    """``count`` engine processes and the one queue of the requests' jobs, first come, first served.

    Use in the event loop that runs the requests: :meth:`run` a job, :meth:`close` at shutdown.
    """

    def __init__(self, count: int):
        if count < 1:
            raise ValueError(f"engine processes: {count}; at least 1")
        context = multiprocessing.get_context("spawn")  # the HTTP process has threads: no fork
        self._processes = [_EngineProcess(context) for _ in range(count)]
        self._jobs: queue.Queue[_Job | None] = queue.Queue()
        self._closing = threading.Event()
        self._feeders = [threading.Thread(target=p.feed, args=(self._jobs, self._closing), daemon=True,
                                          name="hephaestos-engine-feed") for p in self._processes]
        for feeder in self._feeders:
            feeder.start()

    @property
    def pids(self) -> list[int]:
        """The engine processes' ids, now."""
        return [p.process.pid for p in self._processes]

    async def run(self, limit_s: float, func: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        """``func(*args, **kwargs)`` in the first engine process free, within ``limit_s`` seconds of waiting and work.

        Raises
        ------
        TimeoutError
            The time ran out; a job that had started is stopped (its process killed and started again).
        EngineProcessDied
            The process died running the job (it was started again).
        Exception
            What the job raised.
        """
        loop = asyncio.get_running_loop()
        job = _Job(func, args, kwargs, loop, loop.create_future())
        self._jobs.put(job)
        try:
            with anyio.fail_after(limit_s):
                return await job.future
        finally:
            job.abandon()  # nothing once it is done; else out of time or cancelled: stop it

    def close(self) -> None:
        """Stop every engine process and its thread."""
        self._closing.set()
        for process in self._processes:
            process.stop()
        for _ in self._feeders:
            self._jobs.put(None)
        for feeder in self._feeders:
            feeder.join(timeout=10)
