"""Suite-wide fixtures: scheduling for parallel runs (pytest-xdist, `-n 2 --dist loadfile` in the
README's test command), and the emulated real-time rig.

Modules marked `realtime` pace an emulated board by the wall clock (free-running emulator, live
view in a browser): they measure rates and deadlines, so such a module runs with no other test of
the session beside it (a module, because a module-scoped run may go on between its tests). The
rest run in parallel. Two file locks do it: every other test holds `run` shared, a realtime
module holds it exclusive; `turn` is taken briefly before `run`, so a waiting realtime module
keeps new tests from starting (no starvation). Without xdist the locks are never contended.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest


def pytest_configure(config):
    config.addinivalue_line("markers", "realtime: paced by the wall clock; the module runs alone "
                                       "when the suite runs in parallel")


@pytest.fixture(scope="session")
def _schedule_dir(tmp_path_factory) -> Path:
    # the parent of a worker's base temp is shared by all workers of one session
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@contextlib.contextmanager
def _hold(folder: Path, exclusive: bool):
    with open(folder / "schedule.turn", "a") as turn, open(folder / "schedule.run", "a") as run:
        fcntl.flock(turn, fcntl.LOCK_EX)
        fcntl.flock(run, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        fcntl.flock(turn, fcntl.LOCK_UN)
        try:
            yield
        finally:
            fcntl.flock(run, fcntl.LOCK_UN)


def _realtime(node) -> bool:
    return node.get_closest_marker("realtime") is not None


@pytest.fixture(scope="module", autouse=True)
def _realtime_module_alone(request, _schedule_dir):
    if not _realtime(request.node):
        yield
        return
    with _hold(_schedule_dir, exclusive=True):
        yield


@pytest.fixture(autouse=True)
def _beside_others(request, _schedule_dir):
    if _realtime(request.node):
        yield
        return
    with _hold(_schedule_dir, exclusive=False):
        yield


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.fixture
def emulated_rig(elf, tmp_path):
    """`quadhil emu` free-running at real time: the board on a pty (yielded as its path) and its
    clamped rig's load-cell wrench on a UDP port (yielded as a `--loadcell` URL)."""
    link, udp = tmp_path / "board", free_udp_port()
    emu = subprocess.Popen([sys.executable, "-m", "quadhil.cli", "emu", "--elf", str(elf),
                            "--pty-link", str(link), "--loadcell-udp", f"127.0.0.1:{udp}",
                            "--eeprom", str(tmp_path / "ee.bin"), "--duration", "30"],
                           stdout=subprocess.PIPE, text=True)
    try:
        for _ in range(50):
            if link.exists():
                break
            time.sleep(0.1)
        assert link.exists(), "emulator did not publish its pty"
        yield link, f"udp://127.0.0.1:{udp}"
    finally:
        emu.terminate()
        emu.wait(timeout=10)
