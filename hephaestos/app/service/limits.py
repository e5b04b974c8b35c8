"""What one request may cost the service: its body, its drawing, its image, its time (issue 12, item 1).

The welding supervisor calls the service many times a minute; one bad or huge
request must not take it down or stall the others. :class:`Limits` holds the
bounds (``create_app(limits=...)``); :class:`BodyLimit` is the ASGI middleware
that enforces the body size on every route, for a declared ``Content-Length``
and for a chunked body that declares none, and refuses a drawing of too many
lines before its JSON is parsed (the engine holds kilobytes per line, so a
body under the size limit can still hold a drawing that needs gigabytes);
:func:`run_limited` runs the CPU-bound work of a route (lint,
detect, enhance, hypotheses) off the event loop, so that it keeps answering
(``/health`` among them), and answers 503 when it takes longer than the time
limit.

The work runs in the app's engine processes when it has them (``hephaestos
serve``), and there work past its time limit is killed. Without them (an app
made by ``create_app`` in a process of its own) it runs in a worker thread,
which cannot be stopped from outside: work past its time limit is abandoned;
it finishes in the background and its answer is dropped. The bound on what it
can cost is given by the other limits.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import anyio
import anyio.to_thread
from starlette.requests import Request
from starlette.responses import JSONResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from hephaestos.app.service.engine_processes import EngineProcessDied
from hephaestos.app.service.errors import ServiceError
from hephaestos.app.service.images import MAX_BODY_BYTES

__all__ = ["Limits", "limits_of", "BodyLimit", "run_limited", "check_line_count", "DRAWING_ROUTES"]

T = TypeVar("T")

#: The routes whose JSON body carries a line drawing (counted before it is parsed).
DRAWING_ROUTES = frozenset({"/enhance", "/hypotheses"})


@dataclass(frozen=True)
class Limits:
    """The bounds of one request.

    Attributes
    ----------
    max_body_bytes : int
        Largest request body (bytes): a 16-bit 4096 x 4096 image is 32 MiB uncompressed.
    max_lines : int
        Most lines of a drawing sent (the engine holds kilobytes per line: 50,000 lines take
        the default rule base some hundreds of megabytes).
    time_limit_s : float
        Longest a route's work may take (seconds): a 6000 x 6000 image takes about half a minute
        to detect on one core.
    max_pixels : int or None
        Most pixels of an image, read from its header before it is decoded; None:
        :func:`hephaestos.vision.imageio.max_pixels` (100 megapixels, or ``$HEPHAESTOS_MAX_PIXELS``).
    """

    max_body_bytes: int = MAX_BODY_BYTES
    max_lines: int = 50_000
    time_limit_s: float = 120.0
    max_pixels: int | None = None

    @classmethod
    def from_environment(cls) -> "Limits":
        """The defaults, with ``$HEPHAESTOS_MAX_LINES`` and ``$HEPHAESTOS_TIME_LIMIT`` (seconds) where set."""
        values: dict[str, Any] = {}
        for variable, name, kind in (("HEPHAESTOS_MAX_LINES", "max_lines", int),
                                     ("HEPHAESTOS_TIME_LIMIT", "time_limit_s", float)):
            text = os.environ.get(variable, "").strip()
            if text:
                try:
                    values[name] = kind(text)
                except ValueError:
                    raise ValueError(f"{variable}={text!r}: expected a number") from None
                if not values[name] > 0:
                    raise ValueError(f"{variable}={text!r}: expected a number > 0")
        return cls(**values)


def limits_of(request: Request) -> Limits:
    """The limits of the app serving ``request``."""
    return getattr(request.app.state, "limits", None) or Limits()


def _too_large(size: int, limit: int, declared: bool) -> ServiceError:
    how = "declares" if declared else "sent"
    message = f"the request body ({how} {size} bytes) is larger than the {limit} bytes accepted"
    return ServiceError.at_field(413, "S104", message, "body")


def _too_many_lines(count: int, limit: int, field: str) -> ServiceError:
    message = f"the drawing has {count} lines, more than the {limit} accepted; send it in parts"
    return ServiceError.at_field(413, "S113", message, field)


def check_line_count(count: int, limit: int, field: str) -> None:
    """413 (S113) naming ``field`` when a drawing of ``count`` lines is over ``limit`` (``Limits.max_lines``)."""
    if count > limit:
        raise _too_many_lines(count, limit, field)


class BodyLimit:
    """ASGI middleware: every request body read whole, within ``Limits.max_body_bytes``, before the route runs.

    A declared length over the limit is refused before anything is read; a chunked body is
    counted as it arrives and refused as soon as it passes the limit. The routes of
    :data:`DRAWING_ROUTES` are refused when their JSON has more ``"x1"`` keys (one per line) than
    ``Limits.max_lines``, before any of it is parsed. The route then reads the body as usual.
    """

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        app = scope.get("app")
        limits = getattr(getattr(app, "state", None), "limits", None) or Limits()
        headers = dict(scope.get("headers") or [])
        declared = headers.get(b"content-length", b"").decode("latin-1")
        if declared.isdigit() and int(declared) > limits.max_body_bytes:
            await self._refuse(_too_large(int(declared), limits.max_body_bytes, True), scope, receive, send)
            return
        chunks, size = [], 0
        while True:
            message = await receive()
            if message["type"] != "http.request":  # the client went away
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > limits.max_body_bytes:
                await self._refuse(_too_large(size, limits.max_body_bytes, False), scope, receive, send)
                return
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        if scope.get("path") in DRAWING_ROUTES and body.count(b'"x1"') > limits.max_lines:
            error = _too_many_lines(body.count(b'"x1"'), limits.max_lines, "body.drawing.lines")
            await self._refuse(error, scope, receive, send)
            return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    @staticmethod
    async def _refuse(error: ServiceError, scope: Scope, receive: Receive, send: Send) -> None:
        response = JSONResponse(status_code=error.status, content=error.body.model_dump(mode="json"),
                                headers={"Connection": "close"})
        await response(scope, receive, send)


async def run_limited(request: Request, func: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """``func(*args, **kwargs)`` within the app's time limit: in an engine process when the app has
    them (:mod:`~hephaestos.app.service.engine_processes`; ``func`` and its arguments are pickled),
    else in a worker thread.

    Raises
    ------
    ServiceError
        503 (S112) when the work takes longer than ``Limits.time_limit_s``: an engine process is
        killed and started again; a thread is abandoned (it cannot be stopped) and its result
        dropped. 503 (S114) when the engine process running it died (it is started again).
    """
    limit = limits_of(request).time_limit_s
    processes = getattr(request.app.state, "engine_processes", None)
    try:
        if processes is not None:
            return await processes.run(limit, func, *args, **kwargs)
        with anyio.fail_after(limit):
            return await anyio.to_thread.run_sync(functools.partial(func, *args, **kwargs), abandon_on_cancel=True)
    except TimeoutError:
        message = f"the request took longer than the {limit:g} s allowed and was stopped; try a smaller input"
        raise _unavailable("S112", message) from None
    except EngineProcessDied as exc:
        raise _unavailable("S114", str(exc)) from None


def _unavailable(code: str, message: str) -> ServiceError:
    """503 with ``Retry-After``: the request may be sent again."""
    return ServiceError(503, ServiceError.at_field(503, code, message, None).body, headers={"Retry-After": "1"})
