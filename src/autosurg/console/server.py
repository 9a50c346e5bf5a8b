"""The console's web server: loopback only, a random token in every URL, one WebSocket.

:class:`ConsoleServer` runs an aiohttp application in its own thread and event loop. Every
path starts with ``/<token>/`` (``secrets.token_urlsafe``); any other request is refused
with 403, and it binds to 127.0.0.1 only. ``/<token>/`` is the page, ``/<token>/static/...``
its scripts (three.js vendored at set-up time, :mod:`.vendor`), ``/<token>/ws`` the event
stream (:mod:`.schema`). :meth:`ConsoleServer.publish` may be called from any thread;
frames go through :meth:`ConsoleServer.publish_frame`, encoded (JPEG) in a worker thread,
and a frame still waiting when a newer one comes is dropped (the page always gets the
latest, whatever the encoding rate).
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import secrets
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from aiohttp import WSMsgType, web

from .schema import SCHEMA, dumps, message, now_ms

STATIC = Path(__file__).parent / "static"
HOST = "127.0.0.1"


class ConsoleServer:
    """Serves the page and the event stream.

    Parameters
    ----------
    port : TCP port on 127.0.0.1 (0: a free one)
    on_control : ``f(action, args, who)`` for a request from the page (called in the
        server's thread); None: the page is read-only (replay)
    encode_frame : ``f(payload) -> dict``: a frame payload (:meth:`publish_frame`) to the
        ``frame`` message's data (run in a worker thread)
    on_frame : optional ``f(message)`` for each encoded frame (the console records them)
    """

    def __init__(
        self,
        port: int = 0,
        on_control: Callable[[str, dict, str], None] | None = None,
        encode_frame: Callable[[Any], dict] | None = None,
        on_frame: Callable[[dict], None] | None = None,
        replay: bool = False,
    ) -> None:
        self.token = secrets.token_urlsafe(18)
        self.port = int(port)
        self.on_control, self.encode_frame, self.on_frame = on_control, encode_frame, on_frame
        self.replay = replay
        self.history: list[str] = []  # every message but frames, for a page that connects late
        self.last_frame: str | None = None
        self.state: dict = {}
        self.clients: set[web.WebSocketResponse] = set()
        self.frames_sent = 0
        self.frames_dropped = 0
        self._seq = 0
        self._pending_frame: tuple[Any, float, float] | None = None  # (payload, t, emitted at ms)
        self._encoding = False
        self._loop: asyncio.AbstractEventLoop | None = None
        self._runner: web.AppRunner | None = None
        self._ready = threading.Event()
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.port}/{self.token}/"

    # ------------------------------------------------------------ lifecycle
    def start(self) -> ConsoleServer:
        """Start serving (returns once the port is bound; OSError if it cannot be)."""
        self._thread = threading.Thread(target=self._serve, name="console-server", daemon=True)
        self._thread.start()
        self._ready.wait(30)
        if self._error is not None:
            raise self._error
        return self

    def stop(self) -> None:
        if self._loop is None:
            return
        fut = asyncio.run_coroutine_threadsafe(self._shutdown(), self._loop)
        with contextlib.suppress(Exception):  # shutting down: nothing left to tell
            fut.result(10)
        self._loop.call_soon_threadsafe(self._loop.stop)
        if self._thread is not None:
            self._thread.join(10)
        self._loop = None

    def _serve(self) -> None:
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        try:
            loop.run_until_complete(self._startup())
        except BaseException as exc:  # noqa: BLE001 - reported to start()
            self._error = exc
            self._ready.set()
            return
        self._loop = loop
        self._ready.set()
        loop.run_forever()
        loop.close()

    async def _startup(self) -> None:
        app = web.Application(middlewares=[self._require_token])
        t = self.token
        app.router.add_get(f"/{t}/", self._page)
        app.router.add_get(f"/{t}/ws", self._ws)
        app.router.add_static(f"/{t}/static/", STATIC, follow_symlinks=False)
        self._runner = web.AppRunner(app, access_log=None)
        await self._runner.setup()
        site = web.TCPSite(self._runner, HOST, self.port)
        await site.start()
        self.port = self._runner.addresses[0][1]  # the port bound when 0 was asked

    async def _shutdown(self) -> None:
        for ws in list(self.clients):
            await ws.close()
        if self._runner is not None:
            await self._runner.cleanup()

    # ------------------------------------------------------------ HTTP
    @web.middleware
    async def _require_token(self, request: web.Request, handler: Callable) -> web.StreamResponse:
        parts = request.path.split("/", 2)
        if len(parts) < 2 or not secrets.compare_digest(parts[1].encode(), self.token.encode()):
            return web.Response(status=403, text="403: this console needs the token from its URL.\n")
        return await handler(request)

    async def _page(self, request: web.Request) -> web.StreamResponse:
        return web.FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})

    async def _ws(self, request: web.Request) -> web.StreamResponse:
        # no per-message deflate: aiohttp compresses a large message (a frame) in an executor,
        # so a small message sent after it could overtake it and the page would see a gap
        ws = web.WebSocketResponse(heartbeat=20, max_msg_size=1 << 20, compress=False)
        await ws.prepare(request)
        who = f"{request.remote or 'local'} (console page)"
        # the history first (the page renders it but does not time it), then the hello, then live
        # messages; no await between the last history message and joining the clients
        if self.last_frame is not None:
            await ws.send_str(self.last_frame)
        i = 0
        while i < len(self.history):
            await ws.send_str(self.history[i])
            i += 1
        hello = message(
            "hello", {"schema": SCHEMA, "replay": self.replay, "controls": self.on_control is not None, "backlog": i}
        )
        text = self._stamp(hello, count=False)
        self.clients.add(ws)
        await ws.send_str(text)
        try:
            async for msg in ws:
                if msg.type != WSMsgType.TEXT or self.on_control is None:
                    continue
                try:
                    import json

                    req = json.loads(msg.data)
                    action = str(req.pop("control"))
                    self.on_control(action, req, who)
                except (ValueError, KeyError, TypeError) as exc:
                    await ws.send_str(
                        self._stamp(message("state", self.state | {"error": f"request refused: {exc}"}), count=False)
                    )
        finally:
            self.clients.discard(ws)
        return ws

    # ------------------------------------------------------------ publishing
    def _stamp(self, msg: dict, count: bool = True) -> str:
        if count:
            self._seq += 1
        msg["seq"] = self._seq
        msg["sent"] = round(now_ms(), 2)
        return dumps(msg)

    def _send_now(self, msg: dict) -> None:
        text = self._stamp(msg)
        if msg["kind"] == "frame":
            self.last_frame = text
        else:
            self.history.append(text)
        if msg["kind"] == "state":
            self.state = msg["data"]
        for ws in list(self.clients):
            if not ws.closed:
                asyncio.ensure_future(ws.send_str(text))

    def publish(self, msg: dict) -> None:
        """Push a message (:mod:`.schema`) to every page, from any thread."""
        if self._loop is not None:
            self._loop.call_soon_threadsafe(self._send_now, msg)

    def publish_frame(self, payload: Any, t: float) -> None:
        """Encode and push a frame; a frame not yet encoded when the next comes is dropped."""
        if self._loop is None or self.encode_frame is None:
            return
        self._loop.call_soon_threadsafe(self._queue_frame, payload, t)

    def _queue_frame(self, payload: Any, t: float) -> None:
        if self._pending_frame is not None:
            self.frames_dropped += 1
        self._pending_frame = (payload, t, now_ms())
        if not self._encoding:
            self._encoding = True
            asyncio.ensure_future(self._encode_loop())

    async def _encode_loop(self) -> None:
        loop = asyncio.get_running_loop()
        encode = self.encode_frame
        try:
            while encode is not None and self._pending_frame is not None:  # frames are queued only with an encoder
                payload, t, emitted = self._pending_frame
                self._pending_frame = None
                data = await loop.run_in_executor(None, encode, payload)
                msg = message("frame", data, t, emitted)
                self._send_now(msg)
                self.frames_sent += 1
                if self.on_frame is not None:
                    self.on_frame(msg)
        finally:
            self._encoding = False


def jpeg_base64(rgb: Any, quality: int = 80) -> str:
    """Base64 JPEG of an RGB image (H, W, 3) uint8."""
    import cv2

    ok, buf = cv2.imencode(".jpg", rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("Expected an RGB image that OpenCV can encode.")
    return base64.b64encode(buf.tobytes()).decode("ascii")


__all__ = ["ConsoleServer", "HOST", "jpeg_base64"]
