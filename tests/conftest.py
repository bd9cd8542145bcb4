"""Suite-wide fixtures: scheduling for parallel runs (pytest-xdist, `-n 2 --dist loadfile` in the
README's test command), and the emulated real-time rig.

Modules marked `realtime` pace an emulated board by the wall clock (free-running emulator, live
view in a browser): they measure rates and deadlines, so such a module runs with no other test of
the session beside it (a module, because a module-scoped run may go on between its tests). The
rest run in parallel. Two file locks do it: every other test holds `run` shared, a realtime
module holds it exclusive; `turn` is taken briefly before `run`, so a waiting realtime module
keeps new tests from starting (no starvation). Without xdist the locks are never contended.

`--fast` runs the fast tier, for the inner loop of development: only the tests that boot no
firmware (unit tests and fakes), in well under a minute. A test is in it unless it asks for a
firmware fixture or its module flies or opens a board, builds or fuzzes firmware, or runs
pytest on a project that does (FIRMWARE_USE); an emulator opened in the fast tier fails the
test, so a test the selection missed is found, not run slowly.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest


FIRMWARE_FIXTURES = {"elf", "emulated_board", "closed_loop", "board", "emulated_rig",
                     "start_emu", "flights", "served"}
FIRMWARE_USE = re.compile(r"Emulator\(|EmulatorTransport|LockstepRun|RealtimeRun|api\.run|"
                          r"cli_main|import main\b|quadhil\.cli\b|run_pio|EmulatedBoard|"
                          r"open_target\(|fwbuild|run_sweep|tune_gains|\.check\(|\.make\(|"
                          r"benches\.load|\"api\.md\"|\"pytest\"|libFuzzer|simavr")


def pytest_addoption(parser):
    parser.addoption("--fast", action="store_true",
                     help="the fast tier: only tests that boot no firmware (tests/conftest.py)")


def pytest_configure(config):
    config.addinivalue_line("markers", "realtime: paced by the wall clock; the module runs alone "
                                       "when the suite runs in parallel")


def _boots_firmware(item, sources: dict) -> bool:
    if FIRMWARE_FIXTURES & set(getattr(item, "fixturenames", ())):
        return True
    path = Path(str(item.fspath))
    if path not in sources:
        sources[path] = bool(FIRMWARE_USE.search(path.read_text()))
    return sources[path]


def pytest_collection_modifyitems(config, items):
    if not config.getoption("--fast"):
        return
    sources: dict = {}
    slow = [i for i in items if _boots_firmware(i, sources)]
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = [i for i in items if i not in slow]


@pytest.fixture(autouse=True)
def _fast_tier_boots_nothing(request, monkeypatch):
    if request.config.getoption("--fast"):
        from quadhil.emulator import board

        def refuse(self, *args, **kwargs):
            raise AssertionError(f"{request.node.nodeid} boots the firmware but ran in the fast "
                                 f"tier: add what it uses to tests/conftest.py FIRMWARE_USE")
        monkeypatch.setattr(board.Emulator, "__init__", refuse)
    yield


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
def start_emu(tmp_path):
    """`quadhil emu` free-running at real time: start_emu(*args) starts it with those arguments,
    the board on a pty and its clamped rig's load-cell wrench on a free UDP port, and returns
    the pty's path and the `--loadcell` URL. Each board stops at the test's end."""
    running = []

    def start(*args):
        n = len(running)
        link, udp = tmp_path / f"board{n or ''}", free_udp_port()
        running.append(subprocess.Popen(
            [sys.executable, "-m", "quadhil.cli", "emu", "--pty-link", str(link),
             "--loadcell-udp", f"127.0.0.1:{udp}", "--eeprom", str(tmp_path / f"ee{n or ''}.bin"),
             *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
        for _ in range(100):
            if link.exists():
                break
            time.sleep(0.1)
        assert link.exists(), "emulator did not publish its pty"
        return link, f"udp://127.0.0.1:{udp}"

    yield start
    for emu in running:
        emu.terminate()
        emu.wait(timeout=10)


@pytest.fixture
def emulated_rig(elf, start_emu):
    """The firmware ELF on a `start_emu` board for 30 s: its pty and `--loadcell` URL."""
    return start_emu("--elf", str(elf), "--duration", "30")
