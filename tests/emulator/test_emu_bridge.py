"""Free-running mode: UART0 of the emulated board on a pty and a loopback TCP port, reached with
pyserial like any serial tool would."""

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import serial

from quadhil.emulator import Emulator, EmulatorError, serve_cli

pytestmark = pytest.mark.realtime  # paced by the wall clock: runs alone (tests/conftest.py)


@pytest.fixture
def served(fw, tmp_path):
    """An echo board served on a pty (with a symlink) and an ephemeral TCP port."""
    emu = Emulator(fw["echo"])
    ready = threading.Event()
    info = {}

    def on_ready(ep):
        info.update(ep)
        ready.set()

    errors = []

    def run():
        try:
            emu.serve(pty=True, tcp_port=0, on_ready=on_ready, pty_link=tmp_path / "board")
        except Exception as e:      # noqa: BLE001 - handed to the test
            errors.append(e)
            ready.set()

    t = threading.Thread(target=run)
    t.start()
    assert ready.wait(5)
    yield emu, info, tmp_path / "board"
    emu.stop()
    t.join(5)
    assert not t.is_alive() and not errors
    emu.close()


def roundtrip(port, data: bytes) -> bytes:
    port.write(data)
    got = b""
    deadline = time.monotonic() + 3
    while len(got) < len(data) and time.monotonic() < deadline:
        got += port.read(len(data) - len(got))
    return got


def test_tcp_echo(served):
    emu, info, _ = served
    host, port = info["tcp"]
    assert host == "127.0.0.1" and port > 0
    with serial.serial_for_url(f"socket://{host}:{port}", timeout=0.2) as s:
        assert roundtrip(s, b"over tcp") == b"over tcp"
        assert roundtrip(s, bytes(range(256)) * 4) == bytes(range(256)) * 4


def test_a_second_tcp_client_is_refused_and_the_first_keeps_the_board(served):
    """One client at a time: a second tool connecting mid-session is closed at once, and the
    session's connection goes on working; once it leaves, the next client gets the board."""
    _, info, _ = served
    host, port = info["tcp"]
    url = f"socket://{host}:{port}"
    with serial.serial_for_url(url, timeout=0.2) as first:
        assert roundtrip(first, b"first") == b"first"
        with socket.create_connection((host, port), timeout=2) as second:
            assert second.recv(16) == b""       # closed by the board
        assert roundtrip(first, b"still here") == b"still here"
    time.sleep(0.1)
    with serial.serial_for_url(url, timeout=0.2) as third:
        assert roundtrip(third, b"third") == b"third"


def test_pty_echo(served):
    _, info, link = served
    assert info["pty"].startswith("/dev/pts/")
    assert link.is_symlink() and os.readlink(link) == info["pty"]
    with serial.Serial(str(link), 115200, timeout=0.2) as s:
        assert roundtrip(s, b"over the pty") == b"over the pty"


def test_paced_at_real_time(served):
    emu, _, _ = served
    t0, c0 = time.monotonic(), emu.cycle
    time.sleep(0.5)
    rate = (emu.cycle - c0) / (time.monotonic() - t0) / emu.frequency
    assert 0.8 < rate < 1.2


def test_stop_cleans_up(fw, tmp_path):
    with Emulator(fw["echo"]) as emu:
        threading.Timer(0.2, emu.stop).start()
        t0 = time.monotonic()
        info = emu.serve(pty=True, tcp_port=0, pty_link=tmp_path / "board")
        assert time.monotonic() - t0 < 2
        assert not (tmp_path / "board").exists()
        with pytest.raises(OSError):
            serial.serial_for_url(f"socket://127.0.0.1:{info['tcp'][1]}", timeout=0.2)
        # the core is usable again in lockstep after serving
        emu.step(16000)


def test_duration_and_realtime_factor(fw):
    with Emulator(fw["echo"]) as emu:
        t0 = time.monotonic()
        emu.serve(pty=False, duration=0.3, realtime_factor=5.0)
        assert time.monotonic() - t0 < 1
        assert 1.2 < emu.time_s < 1.8


def test_bad_bind_address(fw):
    with Emulator(fw["echo"]) as emu:
        with pytest.raises(EmulatorError, match="bad bind address"):
            emu.serve(pty=False, tcp_port=0, bind="localhost:80")


def test_serve_cli_prints_endpoints_and_stops_on_sigterm(fw):
    code = ("import sys; from quadhil.emulator import serve_cli; "
            f"sys.exit(serve_cli({str(fw['echo'])!r}, tcp_port=0))")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    lines = [p.stdout.readline().strip(), p.stdout.readline().strip()]
    assert lines[0].startswith("pty: /dev/pts/") and lines[1].startswith("tcp: 127.0.0.1:")
    port = int(lines[1].rsplit(":", 1)[1])
    with serial.serial_for_url(f"socket://127.0.0.1:{port}", timeout=0.2) as s:
        assert roundtrip(s, b"cli") == b"cli"
    p.send_signal(signal.SIGTERM)
    assert p.wait(5) == 0


def test_serve_cli_reports_a_crash(fw, capsys):
    class Out:
        """Receives the endpoint lines; on the tcp one, a client tells the board to crash."""
        def write(self, text):
            if text.startswith("tcp: "):
                port = int(text.rsplit(":", 1)[1])
                threading.Thread(target=self.crash, args=(port,)).start()

        def flush(self):
            pass

        @staticmethod
        def crash(port):
            with serial.serial_for_url(f"socket://127.0.0.1:{port}", timeout=0.5) as s:
                s.write(b"C")
                time.sleep(0.5)

    assert serve_cli(fw["faults"], pty=False, tcp_port=0, out=Out(), duration=3) == 1
    assert "firmware crash" in capsys.readouterr().err


IDLE_S = 2.0    # QE_BRIDGE_IDLE_MS, emulator/include/quademu.h


def test_the_idle_time_is_the_bridges():
    header = (Path(__file__).resolve().parents[2] / "emulator" / "include" / "quademu.h")
    assert f"#define QE_BRIDGE_IDLE_MS {round(IDLE_S * 1000)}" in header.read_text()


def test_the_link_has_one_owner_and_each_hears_only_its_own_replies(served):
    """The TCP client speaks first and owns the link: the pty's bytes are dropped and it hears
    none of the client's replies; once the client leaves, the pty gets the board."""
    _, info, link = served
    host, port = info["tcp"]
    with serial.Serial(str(link), 115200, timeout=0.2) as pty:
        with serial.serial_for_url(f"socket://{host}:{port}", timeout=0.2) as tcp:
            assert roundtrip(tcp, b"tcp asks") == b"tcp asks"
            pty.write(b"pty asks")
            assert roundtrip(tcp, b"tcp again") == b"tcp again"   # not b"pty asks..."
            time.sleep(0.2)
            assert pty.read(64) == b""              # neither its echo nor the client's
        time.sleep(0.1)
        assert roundtrip(pty, b"pty now") == b"pty now"


def test_an_idle_tcp_client_is_dropped_and_frees_the_board(served):
    _, info, link = served
    host, port = info["tcp"]
    with socket.create_connection((host, port), timeout=IDLE_S + 2) as silent:
        t0 = time.monotonic()
        assert silent.recv(16) == b""               # closed by the board, having sent nothing
        assert IDLE_S - 0.2 < time.monotonic() - t0 < IDLE_S + 1
    with serial.serial_for_url(f"socket://{host}:{port}", timeout=0.2) as tcp:
        assert roundtrip(tcp, b"next client") == b"next client"


def test_an_owner_idle_for_the_stated_time_hands_the_link_over(served):
    _, info, link = served
    host, port = info["tcp"]
    with serial.Serial(str(link), 115200, timeout=0.2) as pty:
        assert roundtrip(pty, b"pty owns") == b"pty owns"
        with serial.serial_for_url(f"socket://{host}:{port}", timeout=0.2) as tcp:
            t0 = time.monotonic()
            while time.monotonic() - t0 < IDLE_S - 0.6:
                tcp.write(b"dropped")
                time.sleep(0.3)
                assert tcp.read(64) == b""
            time.sleep(0.8)                         # the pty said nothing for IDLE_S: it lets go
            assert roundtrip(tcp, b"tcp owns") == b"tcp owns"


def test_a_second_pty_link_on_a_live_one_is_refused_and_left_alone(served, fw):
    emu, info, link = served
    with Emulator(fw["echo"]) as other:
        with pytest.raises(EmulatorError, match=rf"{link} is served as the pty link of an "
                                                r"emulator by pid \d+ .*: it is left alone"):
            other.serve(pty=True, pty_link=link, duration=0.2)
    assert os.readlink(link) == info["pty"]         # still the first one's
    with serial.Serial(str(link), 115200, timeout=0.2) as s:
        assert roundtrip(s, b"first") == b"first"


def test_a_stale_pty_link_is_replaced(fw, tmp_path):
    link = tmp_path / "board"
    link.symlink_to("/dev/pts/999999")             # its emulator was killed
    with Emulator(fw["echo"]) as emu:
        threading.Timer(0.3, emu.stop).start()
        info = emu.serve(pty=True, pty_link=link)
        assert info["pty_link"] == str(link)
    assert not link.is_symlink()
