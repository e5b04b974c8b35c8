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
import functools
import importlib
import multiprocessing
import signal
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

import anyio
import anyio.to_thread

__all__ = ["EngineProcesses", "EngineProcessDied"]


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
            reply = (False, exc)
        try:
            conn.send(reply)
        except Exception as exc:  # noqa: BLE001 - an answer that does not pickle; nothing was written
            conn.send((False, RuntimeError(f"the answer could not be sent back: {type(exc).__name__}: {exc}")))


class _EngineProcess:
    """One engine process and the pipe to it."""

    def __init__(self, context: multiprocessing.context.BaseContext):
        self._context = context
        self._start()

    def _start(self) -> None:
        ours, theirs = self._context.Pipe()
        self.process = self._context.Process(target=_serve, args=(theirs,), name="hephaestos-engine", daemon=True)
        self.process.start()
        theirs.close()
        self.conn = ours

    def call(self, func: Callable[..., Any], args: tuple, kwargs: dict) -> tuple[bool, Any]:
        """Run one job and wait for its answer, ``(True, value)`` or ``(False, exception)`` (blocking: in a thread)."""
        conn = self.conn  # a restart while this waits gives the process a new pipe; this one ends with EOF
        try:
            conn.send((func, args, kwargs))
            return conn.recv()
        except (EOFError, OSError):
            conn.close()
            raise EngineProcessDied(f"the engine process (pid {self.process.pid}) ended while running the request; "
                                    "it was started again") from None

    def restart(self) -> None:
        """Kill the process (if it still runs) and start a new one."""
        self.process.kill()
        self.process.join()
        self._start()

    def stop(self) -> None:
        self.process.kill()
        self.process.join()
        self.conn.close()


class EngineProcesses:
    """``count`` engine processes and the queue of the requests that wait for one.

    Use in the event loop that runs the requests: :meth:`run` a job, :meth:`close` at shutdown.
    """

    def __init__(self, count: int):
        if count < 1:
            raise ValueError(f"engine processes: {count}; at least 1")
        context = multiprocessing.get_context("spawn")  # the HTTP process has threads: no fork
        self._processes = [_EngineProcess(context) for _ in range(count)]
        self._free: asyncio.Queue[_EngineProcess] = asyncio.Queue()
        for process in self._processes:
            self._free.put_nowait(process)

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
        engine = None
        answered = False  # the process finished the job and waits for the next
        try:
            with anyio.fail_after(limit_s):
                engine = await self._free.get()  # asyncio.Queue serves its waiters first come, first served
                call = functools.partial(engine.call, func, args, kwargs)
                ok, value = await anyio.to_thread.run_sync(call, abandon_on_cancel=True)
                answered = True
        finally:
            if engine is not None:
                if not answered:  # died, out of time or cancelled: stop what it may still be doing
                    engine.restart()
                self._free.put_nowait(engine)
        if not ok:
            raise value
        return value

    def close(self) -> None:
        """Stop every engine process."""
        for process in self._processes:
            process.stop()
