"""The live view's ASGI app (starlette) and its server (uvicorn, in a background thread).

Routes: ``GET /`` the page; ``GET /api/status`` the snapshot as JSON; ``GET /api/events``
server-sent events (an ``status`` event with the snapshot whenever it changed, at most every
:data:`UPDATE_S`, and at least every :data:`HEARTBEAT_S` as a heartbeat); ``POST /api/abort``,
``/api/hold``, ``/api/resume`` the operator's requests (202 with the snapshot; 409 once the run
has finished). Bound to 127.0.0.1 only: the page can stop a rig, so it is not offered to the
network.
"""
from __future__ import annotations

import asyncio
import json
import socket
import threading
import time
from pathlib import Path

import uvicorn
from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, StreamingResponse
from starlette.routing import Route

__all__ = ["app", "Server", "PAGE", "UPDATE_S", "HEARTBEAT_S"]

PAGE = Path(__file__).with_name("page.html")
#: the shortest interval between two events to one page (s): every change is in the next one
UPDATE_S = 0.2
#: the longest interval without an event (s): the page shows the link alive
HEARTBEAT_S = 1.0


def app(state, operator, closing: threading.Event) -> Starlette:
    """The app over ``state`` (:class:`~mvp.live.state.LiveState`) and ``operator``."""

    async def page(request: Request):
        return FileResponse(PAGE, media_type="text/html")

    async def status(request: Request):
        return JSONResponse(state.snapshot())

    def command(action):
        async def endpoint(request: Request):
            if state.finished:
                return JSONResponse({"error": "the run has finished", **state.snapshot()}, status_code=409)
            action()
            return JSONResponse(state.snapshot(), status_code=202)
        return endpoint

    async def events(request: Request):
        async def stream():
            sent, sent_at = -1, 0.0
            yield "retry: 1000\n\n"
            while True:
                now = time.monotonic()
                version = state.version
                if version != sent or now - sent_at >= HEARTBEAT_S:
                    yield f"event: status\ndata: {json.dumps(state.snapshot())}\n\n"
                    sent, sent_at = version, now
                if closing.is_set() and sent == state.version:
                    return
                await asyncio.sleep(UPDATE_S)
        return StreamingResponse(stream(), media_type="text/event-stream",
                                 headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})

    return Starlette(routes=[Route("/", page), Route("/api/status", status), Route("/api/events", events),
                             Route("/api/abort", command(operator.abort), methods=["POST"]),
                             Route("/api/hold", command(operator.hold), methods=["POST"]),
                             Route("/api/resume", command(operator.resume), methods=["POST"])])


class Server:
    """uvicorn serving :func:`app` from a daemon thread on ``host``:``port`` (0: a free port,
    bound here so that :attr:`url` is known before :meth:`start`)."""

    def __init__(self, state, operator, host: str = "127.0.0.1", port: int = 0):
        self.closing = threading.Event()
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.socket.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.socket.bind((host, port))
        except OSError as exc:
            self.socket.close()
            raise ValueError(f"--port {port}: cannot serve the live view on {host}:{port} ({exc.strerror})") from None
        self.host, self.port = host, self.socket.getsockname()[1]
        config = uvicorn.Config(app(state, operator, self.closing), log_level="warning", access_log=False,
                                lifespan="off", timeout_graceful_shutdown=2)
        self.server = uvicorn.Server(config)
        self.thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/"

    def start(self) -> None:
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [self.socket]},
                                       name="mvp-live-view", daemon=True)
        self.thread.start()
        deadline = time.monotonic() + 10.0
        while not self.server.started and self.thread.is_alive() and time.monotonic() < deadline:
            time.sleep(0.01)
        if not self.server.started:
            raise RuntimeError(f"the live view's server did not start on {self.url}")

    def close(self, linger_s: float = 0.5) -> None:
        """Let the open pages receive the last snapshot (up to ``linger_s``), then stop."""
        self.closing.set()
        if self.thread is None:
            self.socket.close()
            return
        time.sleep(linger_s if self.server.server_state.connections else 0.0)
        self.server.should_exit = True
        self.thread.join(timeout=5.0)
        self.socket.close()
