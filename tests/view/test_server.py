"""The live view's server without a browser: access rules, command checks, bounded sampling, and
that viewers coming and going (or freezing) never touch the run."""

import asyncio
import base64
import json
import os
import re
import socket
import struct
import threading
import time
import urllib.error
import urllib.request

import aiohttp
import pytest

from quadhil.loop import runlog
from quadhil import scenario
from quadhil.loop.live import LiveChannel
from quadhil.loop.lockstep import LockstepRun
from quadhil.view import ViewError, start_view

NO_PROXY = urllib.request.build_opener(urllib.request.ProxyHandler({}))


def http_get(url: str, headers: dict | None = None) -> tuple[int, str]:
    try:
        with NO_PROXY.open(urllib.request.Request(url, headers=headers or {}), timeout=5) as r:
            return r.status, r.read().decode()
    except urllib.error.HTTPError as e:
        return e.code, ""


def fake_sample(k: int) -> dict:
    row = [0.008 * k] + [0.0] * (len(runlog.COLUMNS) - 1)
    return {"row": row, "columns": runlog.COLUMNS, "telemetry": None, "frame": None,
            "wall": time.time()}


@pytest.fixture
def view():
    servers = []

    def start(channel=None, **kw):
        s = start_view(channel or LiveChannel(), open_browser=False, **kw)
        servers.append(s)
        return s
    yield start
    for s in servers:
        s.close()


async def messages(url: str, seconds: float, **kw) -> list[dict]:
    out = []
    async with aiohttp.ClientSession() as session:
        async with session.ws_connect(url, **kw) as ws:
            end = time.monotonic() + seconds
            while (left := end - time.monotonic()) > 0:
                try:
                    msg = await ws.receive(timeout=left)
                except asyncio.TimeoutError:
                    break
                if msg.type != aiohttp.WSMsgType.TEXT:
                    break
                out.append(json.loads(msg.data))
    return out


def ws_url(server) -> str:
    return f"ws://127.0.0.1:{server.port}/ws"


def test_rate_must_be_20_to_60_hz(view):
    for bad in (10, 61):
        with pytest.raises(ViewError, match="20-60 Hz"):
            view(rate_hz=bad)


def test_non_loopback_bind_needs_a_token(view):
    with pytest.raises(ViewError, match="needs a token"):
        view(bind="0.0.0.0")


def test_with_a_token_every_request_must_carry_it(view):
    s = view(bind="0.0.0.0", token="t0k")
    base = f"http://127.0.0.1:{s.port}"
    assert http_get(base + "/")[0] == 403
    assert http_get(base + "/?token=wrong")[0] == 403
    status, html = http_get(base + "/?token=t0k")
    assert status == 200
    assets = re.findall(r'"(/static/[^"]+)"', html)
    assert len(assets) >= 6 and all(a.endswith("?token=t0k") for a in assets), assets
    for asset in assets:
        assert http_get(base + asset)[0] == 200
        assert http_get(base + asset.split("?")[0])[0] == 403
    with pytest.raises(aiohttp.WSServerHandshakeError) as e:
        asyncio.run(messages(f"ws://127.0.0.1:{s.port}/ws", 1.0))
    assert e.value.status == 403
    got = asyncio.run(messages(f"ws://127.0.0.1:{s.port}/ws?token=t0k", 0.5))
    assert got[0]["type"] == "hello" and got[0]["columns"] == runlog.COLUMNS


def test_loopback_refuses_foreign_hosts_and_origins(view):
    s = view()
    assert http_get(s.url)[0] == 200
    assert http_get(s.url, {"Host": f"evil.example:{s.port}"})[0] == 403   # DNS rebinding
    with pytest.raises(aiohttp.WSServerHandshakeError) as e:
        asyncio.run(messages(ws_url(s), 1.0, origin="http://evil.example"))
    assert e.value.status == 403
    assert asyncio.run(messages(ws_url(s), 0.3, origin=s.url.rstrip("/")))[0]["type"] == "hello"


def test_bad_commands_are_refused_before_the_loop(view):
    ch = LiveChannel()
    s = view(ch)

    async def go():
        async with aiohttp.ClientSession() as session:
            async with session.ws_connect(ws_url(s)) as ws:
                assert (await ws.receive_json())["type"] == "hello"
                cmds = [("setpoint", {"z": 100.0}),          # outside the wire range
                        ("setpoint", {"pitch": 0.1, "thrust": 1}),
                        ("setpoint", {"mode": "acro"}),
                        ("set_gains", {"loop": "pitch", "kp": 1.0}),
                        ("set_gains", {"loop": "nope", "kp": 1, "ki": 0, "kd": 0,
                                       "i_limit": 0, "out_limit": 0}),
                        ("record_start", {"path": "/tmp/elsewhere.csv"}),   # no files by URL
                        ("fly_away", {}),
                        ("arm", {})]
                for ref, (kind, args) in enumerate(cmds):
                    await ws.send_json({"ref": ref, "kind": kind, "args": args})
                return [await ws.receive_json() for _ in cmds]
    answers = asyncio.run(go())
    assert [a["ok"] for a in answers[:-1]] == [False] * 7
    assert answers[-1] == {"type": "ack", "ref": 7, "id": 1}
    assert [c.kind for c in ch.drain()] == ["arm"]


def test_sampling_is_bounded_whatever_the_publish_rate(view):
    """A publisher 40x faster than the 125 Hz loop: the page still gets `rate_hz` samples a
    second, each the latest (sequence numbers jump), never a backlog."""
    ch = LiveChannel()
    stop = threading.Event()
    published = [0]

    def publish():
        while not stop.is_set():
            published[0] += 1
            ch.publish(fake_sample(published[0]))
            time.sleep(0.0002)
    threading.Thread(target=publish, daemon=True).start()
    try:
        for rate in (20, 60):
            s = view(ch, rate_hz=rate)
            n0 = published[0]
            got = [m for m in asyncio.run(messages(ws_url(s), 2.0)) if m["type"] == "sample"]
            publish_rate = (published[0] - n0) / 2.0
            assert 0.8 * rate * 2 <= len(got) <= 1.1 * rate * 2 + 2, (rate, len(got))
            seqs = [m["seq"] for m in got]
            assert all(b > a for a, b in zip(seqs, seqs[1:]))
            assert (seqs[-1] - seqs[0]) / (len(seqs) - 1) > 0.5 * publish_rate / rate
    finally:
        stop.set()


def raw_websocket(port: int) -> socket.socket:
    """A bare client: the handshake only, then whatever the test does with the socket."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=5)
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall(f"GET /ws HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                 f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                 "Sec-WebSocket-Version: 13\r\n\r\n".encode())
    assert b" 101 " in sock.recv(256)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    return sock


def test_viewers_dropping_or_freezing_do_not_disturb_the_run(elf, tmp_path, view):
    """The same run with pages that vanish mid-run (reset, polite close) or freeze (never read)
    logs byte for byte what it logs with no view at all, unpaced. The watched run is paced at
    10x, so it lasts ~1.3 s whatever the machine and the page stays for dozens of samples."""
    sc = scenario.step("pitch")

    def run(name, channel, pace=None):
        return LockstepRun(elf, sc, tmp_path / f"{name}.csv", live=channel, pace=pace)

    plain = run("plain", LiveChannel()).run()

    ch = LiveChannel()
    s = view(ch)
    watched = run("watched", ch, pace=10.0)

    async def go():
        async with aiohttp.ClientSession() as session:
            stays = await session.ws_connect(ws_url(s))
            leaves = await session.ws_connect(ws_url(s))
            resets, frozen = raw_websocket(s.port), raw_websocket(s.port)
            task = asyncio.create_task(asyncio.to_thread(watched.run))
            seen = after_drop = 0
            while not task.done():
                try:
                    msg = await stays.receive(timeout=0.2)
                except asyncio.TimeoutError:
                    continue
                if json.loads(msg.data)["type"] != "sample":
                    continue
                seen += 1
                if seen == 2:
                    resets.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER,
                                      struct.pack("ii", 1, 0))
                    resets.close()               # RST: a crashed tab
                    await leaves.close()         # a tab closed normally
                after_drop += seen > 2
            pages = s.pages
            await stays.close()
            frozen.close()
            return await task, after_drop, pages
    result, after_drop, pages = asyncio.run(go())
    assert pages == 2, "the server let go of the two pages that left"
    assert after_drop >= 3, "the page still connected kept receiving samples"
    assert (tmp_path / "watched.csv").read_bytes() == (tmp_path / "plain.csv").read_bytes()
    assert result.steps == plain.steps
