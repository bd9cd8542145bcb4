"""A half-sent frame left on the emulated board's TCP port by a client that went away must not
make the next client fail: the firmware drops it after the inter-byte timeout (and counts it),
and a new client stays silent that long before its first request."""

import socket
import threading
import time

import pytest

from quadhil import protocol
from quadhil.board.client import MspClient
from quadhil.emulator import Emulator
from quadhil.pio import firmware_elf_path

pytestmark = pytest.mark.realtime  # paced by the wall clock: runs alone (tests/conftest.py)


def test_the_next_client_gets_its_reply_after_a_half_frame(tmp_path):
    emu = Emulator(str(firmware_elf_path()), eeprom_path=str(tmp_path / "ee.bin"))
    ready, info = threading.Event(), {}

    def on_ready(ep):
        info.update(ep)
        ready.set()
    th = threading.Thread(target=emu.serve, kwargs={"pty": False, "tcp_port": 0,
                                                    "on_ready": on_ready, "duration": 20})
    th.start()
    try:
        assert ready.wait(5)
        host, port = info["tcp"]
        time.sleep(0.4)                                     # the firmware boots
        gains = protocol.load()["QH_GAINS"].id
        with socket.create_connection((host, port)) as s:   # $M< size 64, an id, one byte
            s.sendall(b"$M<" + bytes((64, gains, 0)))
        time.sleep(0.05)
        with MspClient.open(f"socket://{host}:{port}", timeout=0.3, retries=0) as c:
            t0 = time.monotonic()
            assert c.request("QH_GAINS", {"loop": 0})["loop"] == 0
            assert time.monotonic() - t0 < 0.3
            assert c.request("QH_TELEMETRY")["rx_timeout"] == 1
    finally:
        emu.stop()
        th.join(10)
        emu.close()
