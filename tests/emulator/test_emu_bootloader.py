"""The Mega's stk500v2 bootloader under the emulator: at the boot-section reset vector, its
window before the application starts, bytes in that window, self-programming above 64 KB, and the
reset on every open of the pty (the USB-serial chip's DTR)."""

import os
import random
import subprocess
import threading
import time

import pytest

from quadhil import protocol
from quadhil.board.client import MspClient, open_target, reset_settle_s
from quadhil.board.msp import NoReply, request_frame
from quadhil.emulator import BOOTLOADER_HEX, Emulator
from quadhil.pio import firmware_elf_path

pytestmark = pytest.mark.realtime  # paced by the wall clock: runs alone (tests/conftest.py)

MS = 16000
BOOT = 0x3E000


@pytest.fixture(scope="module")
def elf():
    path = firmware_elf_path()
    assert path.exists(), f"{path} missing: scripts/setup.sh builds it"
    return str(path)


def first_tick_ms(emu, limit_ms=10000):
    """Emulated ms until the application's tick counter first moves."""
    for ms in range(limit_ms):
        if emu.stats()["heartbeat"]:
            return ms
        emu.step(MS)
    raise AssertionError("the application never started")


def test_the_reset_vector_is_the_boot_section_and_the_application_erased():
    with Emulator(None, bootloader_hex=BOOTLOADER_HEX) as emu:
        flash = emu.flash()
    assert len(flash) == 256 * 1024
    assert set(flash[:BOOT]) == {0xFF}
    assert flash[BOOT:BOOT + 4] != b"\xff" * 4


def test_a_hex_outside_a_boot_section_is_refused(tmp_path):
    bad = tmp_path / "app.hex"
    bad.write_text(":0400000001020304F2\n:00000001FF\n")
    with pytest.raises(Exception, match="not at a boot section"):
        Emulator(None, bootloader_hex=str(bad))
    bad.write_text("hello\n")
    with pytest.raises(Exception, match="line 1 is not an Intel hex record"):
        Emulator(None, bootloader_hex=str(bad))


def test_the_bootloader_window_is_what_hosts_wait_out(elf):
    with Emulator(elf, heartbeat_ms=0) as emu:
        alone = first_tick_ms(emu)
    with Emulator(elf, heartbeat_ms=0, bootloader_hex=BOOTLOADER_HEX) as emu:
        booted = first_tick_ms(emu)
    window = booted - alone
    print(f"bootloader window: {window} ms (application alone ticks at {alone} ms)")
    assert 800 <= window < protocol.load().raw["link"]["bootloader_window_ms"]


def test_bytes_in_the_window_never_reach_the_application(elf):
    with Emulator(elf, heartbeat_ms=0, bootloader_hex=BOOTLOADER_HEX) as emu:
        emu.step(100 * MS)
        emu.uart_write(0, request_frame("IDENT"))
        started = 100 + first_tick_ms(emu)
        # the bootloader took the bytes and the link: no IDENT reply, and it held on for its
        # own timeout after the last byte instead of the ~0.83 s window
        assert not emu.uart_read(0).startswith(b"$M>")
        assert started > 4000
        emu.step(300 * MS)
        emu.uart_write(0, request_frame("IDENT"))
        emu.step(50 * MS)
        assert emu.uart_read(0).startswith(b"$M>")


@pytest.fixture
def served(request):
    """A bootloader board on a pty; request.param: (elf or None, reset_on_open, speed)."""
    elf, reset, speed = request.param
    emu = Emulator(elf, heartbeat_ms=0, bootloader_hex=BOOTLOADER_HEX, reset_on_open=reset)
    info, ready = {}, threading.Event()

    def on_ready(ep):
        info.update(ep)
        ready.set()

    th = threading.Thread(target=emu.serve, kwargs={"on_ready": on_ready, "duration": 120,
                                                     "realtime_factor": speed})
    th.start()
    assert ready.wait(5)
    yield emu, info["pty"]
    emu.stop()
    th.join(10)
    emu.close()


def open_close(pty):
    fd = os.open(pty, os.O_RDWR | os.O_NOCTTY)
    time.sleep(0.05)
    os.close(fd)
    time.sleep(0.05)


@pytest.mark.parametrize("served", [(None, True, 1.0)], indirect=True)
def test_every_open_resets_the_board(served):
    emu, pty = served
    for _ in range(3):
        open_close(pty)
    assert emu.resets == 3


@pytest.mark.parametrize("served", [(None, False, 1.0)], indirect=True)
def test_no_reset_keeps_the_board_running(served):
    emu, pty = served
    open_close(pty)
    assert emu.resets == 0


@pytest.mark.parametrize("served", [(firmware_elf_path(), True, 1.0)], indirect=True)
def test_the_connect_sequence_waits_out_the_reset(served):
    _, pty = served
    hasty = MspClient.open(pty, timeout=0.2, retries=1)     # talks straight into the bootloader
    with pytest.raises(NoReply):
        hasty.request("IDENT")
    hasty.close()
    time.sleep(0.1)
    t0 = time.monotonic()
    with open_target(pty, timeout=0.5) as c:
        assert c.request("IDENT")["version"] > 0
    assert time.monotonic() - t0 >= reset_settle_s()


def write_hex(path, data):
    """Intel hex with extended linear address records every 64 KB."""
    lines = []
    for base in range(0, len(data), 16):
        if base % 0x10000 == 0:
            rec = bytes([2, 0, 0, 4, base >> 24 & 0xFF, base >> 16 & 0xFF])
            lines.append(":" + (rec + bytes([-sum(rec) & 0xFF])).hex().upper())
        chunk = data[base:base + 16]
        rec = bytes([len(chunk), base >> 8 & 0xFF, base & 0xFF, 0]) + chunk
        lines.append(":" + (rec + bytes([-sum(rec) & 0xFF])).hex().upper())
    lines.append(":00000001FF")
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("served", [(None, True, 4.0)], indirect=True)
def test_self_programming_writes_every_page_above_64k(served, tmp_path):
    emu, pty = served
    # the bootloader starts what it wrote: an application that only spins (rjmp .-2)
    data = b"\xff\xcf" + random.Random(7).randbytes(100_000 - 2)
    write_hex(tmp_path / "big.hex", data)
    t0 = time.monotonic()
    r = subprocess.run(["avrdude", "-c", "wiring", "-p", "atmega2560", "-b", "115200", "-P", pty,
                        "-D", "-U", f"flash:w:{tmp_path / 'big.hex'}:i"],
                       capture_output=True, text=True, timeout=120)
    print(f"100,000 bytes written and verified in {time.monotonic() - t0:.1f} s at 4x")
    assert r.returncode == 0, r.stderr
    flash = emu.flash()
    assert flash[:len(data)] == data
    assert set(flash[len(data):BOOT]) == {0xFF}
