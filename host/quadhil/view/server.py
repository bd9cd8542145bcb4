"""The live view's web server: aiohttp on its own thread and event loop, so the closed loop never
waits for a browser.

One sampler task reads the LiveChannel at `rate_hz` and offers each connected page the latest
sample; a page still busy receiving the previous one simply gets the next (a slot per page,
overwritten, never a queue), so a slow or vanished tab costs the loop nothing and a run 20x
faster than real time still reaches the page at `rate_hz`. Replies from the loop are few and
all of them reach every page (several tabs see the same record switch and gains)."""

from __future__ import annotations

import asyncio
import collections
import hmac
import ipaddress
import json
import logging
import math
import threading
import webbrowser
from pathlib import Path
from urllib.parse import quote

from aiohttp import WSMsgType, web

from quadhil import protocol
from quadhil.loop import runlog
from quadhil.loop.live import LiveChannel
from quadhil.board.gains import GAIN_KEYS
from quadhil import axes
from quadhil.view import commands
from quadhil.errors import InputError

STATIC = Path(__file__).with_name("static")
VENDOR_FILES = ("three.js", "uPlot.esm.js", "uPlot.min.css")   # made by scripts/setup_web.sh
RATE_RANGE = (20.0, 60.0)
log = logging.getLogger(__name__)


class ViewError(RuntimeError):
    pass


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _compact(v):
    """Five significant digits are plenty for a display and keep a sample under 1 kB; JSON has
    no NaN, so a non-finite value travels as null."""
    if isinstance(v, float):
        return float(f"{v:.5g}") if math.isfinite(v) else None
    return v


class _Page:
    """One connected WebSocket: an outbox for replies and a single slot for the latest sample."""

    def __init__(self, ws: web.WebSocketResponse) -> None:
        self.ws = ws
        self.outbox: collections.deque[str] = collections.deque(maxlen=256)
        self.sample: str | None = None
        self.wake = asyncio.Event()

    def offer_sample(self, text: str) -> None:
        self.sample = text
        self.wake.set()

    def offer(self, message: dict) -> None:
        self.outbox.append(json.dumps(message))
        self.wake.set()

    async def pump(self) -> None:
        try:
            while not self.ws.closed:
                await self.wake.wait()
                self.wake.clear()
                while self.outbox:
                    await self.ws.send_str(self.outbox.popleft())
                if self.sample is not None:
                    text, self.sample = self.sample, None
                    await self.ws.send_str(text)
        except ConnectionError:
            pass                        # the tab went away; its handler cleans up


class ViewServer:
    def __init__(self, channel: LiveChannel, bind: str = "127.0.0.1", port: int = 0,
                 token: str | None = None, rate_hz: float = 30.0) -> None:
        if not RATE_RANGE[0] <= rate_hz <= RATE_RANGE[1]:
            raise ViewError(f"view rate must be {RATE_RANGE[0]:g}-{RATE_RANGE[1]:g} Hz, "
                            f"not {rate_hz}")
        token = token or None
        if not is_loopback(bind) and not token:
            raise ViewError(f"the view can arm the motors and change gains: binding {bind} "
                            "(not loopback) needs a token")
        missing = [f for f in VENDOR_FILES if not (STATIC / "vendor" / f).is_file()]
        if missing:
            raise ViewError(f"front-end libraries missing ({', '.join(missing)}): "
                            "run scripts/setup_web.sh")
        self.channel = channel
        self.bind, self.port, self.token, self.rate_hz = bind, port, token, rate_hz
        # Shown to pages that connect later; updated from the loop's replies.
        self.state: dict = {"recording": None, "gains": {}}
        self.listeners: list = []       # callables(reply dict), run on the server thread
        self._pages: set[_Page] = set()
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._thread = threading.Thread(target=self._main, name="quadhil-view", daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._error is not None:
            raise ViewError(f"cannot serve the view on {bind}:{port}: {self._error}")

    @property
    def url(self) -> str:
        """For a browser on this machine (on all interfaces, loopback is one of them)."""
        host = "127.0.0.1" if self.bind in ("0.0.0.0", "::", "") else self.bind
        host = f"[{host}]" if ":" in host else host
        return f"http://{host}:{self.port}/{self._query}"

    @property
    def _query(self) -> str:
        return f"?token={quote(self.token, safe='')}" if self.token else ""

    @property
    def pages(self) -> int:
        return len(self._pages)

    def submit(self, kind: str, args: dict | None = None, network: bool = False) -> int:
        """Check a command and queue it for the loop; the id comes back with its reply."""
        return self.channel.submit(kind, **commands.check(kind, args, network))

    def close(self) -> None:
        if self._loop is not None and self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._stop.set)
            self._thread.join(5.0)

    # --- server thread ---
    def _main(self) -> None:
        self._loop = asyncio.new_event_loop()
        try:
            self._loop.run_until_complete(self._serve())
        except BaseException as e:      # reported by the constructor if start-up failed
            self._error = e
        finally:
            self._ready.set()
            self._loop.close()

    async def _serve(self) -> None:
        app = web.Application(middlewares=[self._guard])
        app.router.add_get("/", self._index)
        app.router.add_get("/ws", self._websocket)
        app.router.add_static("/static/", STATIC)
        runner = web.AppRunner(app, access_log=None)
        await runner.setup()
        try:
            site = web.TCPSite(runner, self.bind, self.port)
            await site.start()
            self.port = runner.addresses[0][1]
            self._stop = asyncio.Event()
            self._ready.set()
            sampler = asyncio.create_task(self._sample())
            await self._stop.wait()
            sampler.cancel()
            for page in list(self._pages):
                await page.ws.close(code=1001, message=b"view closed")
        finally:
            await runner.cleanup()

    @web.middleware
    async def _guard(self, request: web.Request, handler):
        if self.token is not None:
            given = request.query.get("token", "")
            if not hmac.compare_digest(given.encode(), self.token.encode()):
                raise web.HTTPForbidden(text="this view needs ?token=...")
        else:
            # Loopback without a token: refuse other Host names (DNS rebinding) and pages of
            # other origins opening the WebSocket (browsers do not apply CORS to WebSockets).
            hosts = {f"{h}:{self.port}" for h in ("127.0.0.1", "localhost", "[::1]", self.bind)}
            origin = request.headers.get("Origin")
            if request.host not in hosts or (origin and origin != f"http://{request.host}"):
                raise web.HTTPForbidden(text="foreign host or origin")
        return await handler(request)

    async def _index(self, request: web.Request) -> web.Response:
        # Every request must carry the token: the page's own asset URLs get it too.
        html = (STATIC / "index.html").read_text().replace("{{q}}", self._query)
        return web.Response(text=html, content_type="text/html",
                            headers={"Cache-Control": "no-store"})

    def _hello(self) -> dict:
        """What the page needs to lay itself out, from the sources of truth (protocol.toml,
        runlog, scenario), so new telemetry fields or loops show up without touching it."""
        proto = protocol.load()
        board = proto.raw["board"]
        return {"type": "hello", "columns": runlog.COLUMNS, "axis_columns": runlog.AXIS_COLUMNS,
                "state_columns": runlog.STATE_COLUMNS,
                "wrench_columns": runlog.WRENCH_COLUMNS + runlog.MOTOR_COLUMNS,
                "telemetry_fields": [[f.name, f.unit] for f in proto["QH_TELEMETRY"].out.fields],
                "frame_fields": [[f.name, f.unit] for f in proto["QH_HIL_STATE"].inp.fields
                                 if f.name != "seq"],
                "scale": proto.scale, "enums": proto.raw["enum"],
                "loops": [lp["name"] for lp in proto.loops], "gain_keys": GAIN_KEYS,
                "steps": {n: {"size": a.step_size, "mode": a.mode} for n, a in axes.AXES.items()},
                "motor_us": [board["motor_min_us"], board["motor_max_us"]],
                "rate_hz": self.rate_hz, "meta": self.channel.meta, "state": self.state}

    async def _websocket(self, request: web.Request) -> web.WebSocketResponse:
        # The heartbeat closes a socket whose tab froze or vanished without a word.
        ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=1 << 16)
        await ws.prepare(request)
        page = _Page(ws)
        page.offer(self._hello())
        self._pages.add(page)
        pump = asyncio.create_task(page.pump())
        try:
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    self._command(page, msg.data)
        finally:
            self._pages.discard(page)
            pump.cancel()
        return ws

    def _command(self, page: _Page, text: str) -> None:
        """{"ref": n, "kind": ..., "args": {...}} -> {"type": "ack", "ref", "id"}; the loop's
        reply follows with that id. A refused command is answered at once, ok false."""
        ref = None
        try:
            msg = json.loads(text)
            if not isinstance(msg, dict) or not isinstance(msg.get("args", {}), dict):
                raise InputError("a command is {ref, kind, args: {...}}")
            ref = msg.get("ref")
            page.offer({"type": "ack", "ref": ref,
                        "id": self.submit(msg.get("kind"), msg.get("args"), network=True)})
        except ValueError as e:
            page.offer({"type": "reply", "ref": ref, "kind": None, "ok": False,
                        "error": str(e)})

    async def _sample(self) -> None:
        loop = asyncio.get_running_loop()
        period = 1.0 / self.rate_hz
        due = loop.time()
        last_seq = None
        while True:
            due += period
            await asyncio.sleep(max(0.0, due - loop.time()))
            due = max(due, loop.time() - period)    # after a stall, resume; never burst
            for reply in self.channel.take_replies():
                self._note(reply)
                for page in self._pages:
                    page.offer({"type": "reply", **reply})
            seq, sample = self.channel.snapshot()
            if sample is None or seq == last_seq or not self._pages:
                continue
            last_seq = seq
            text = json.dumps({"type": "sample", "seq": seq,
                               "row": [_compact(v) for v in sample["row"]],
                               "tele": sample["telemetry"], "frame": sample["frame"]})
            for page in self._pages:
                page.offer_sample(text)

    def _note(self, reply: dict) -> None:
        if reply["ok"] and reply["kind"] == "record_start":
            self.state["recording"] = reply["path"]
        elif reply["ok"] and reply["kind"] == "record_stop":
            self.state["recording"] = None
        elif reply["ok"] and reply["kind"] == "get_gains":
            self.state["gains"].update(reply["gains"])
        for listener in self.listeners:
            try:
                listener(reply)
            except Exception:           # a listener's bug must not stop the view's sampling
                log.exception("view reply listener failed")


def start_view(channel: LiveChannel, bind: str = "127.0.0.1", port: int = 0,
               token: str | None = None, open_browser: bool = True,
               rate_hz: float = 30.0) -> ViewServer:
    """Serve the live view of `channel` (port 0 picks a free one); see ViewServer."""
    server = ViewServer(channel, bind, port, token, rate_hz)
    if open_browser:
        try:
            webbrowser.open(server.url)
        except webbrowser.Error:
            pass                        # no browser here: the URL is printed by the caller
    return server
