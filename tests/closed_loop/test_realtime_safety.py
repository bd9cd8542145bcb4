"""Real-time HIL safety against the emulated board over its pty: no arming without a stable
tare, and a lost load-cell stream disarms the board and ends the run with a clear error."""

import threading
import time

import numpy as np
import pytest

from quadhil.board import msp
from quadhil.board.client import MspClient
from quadhil import scenario
from quadhil.emulator import Emulator
from quadhil.loop.realtime import HilError, RealtimeRun

pytestmark = pytest.mark.realtime  # paced by the wall clock: runs alone (tests/conftest.py)


class FakeCell:
    """A load cell at hover thrust with chosen noise, that can go silent."""

    def __init__(self, noise=0.0, silent_after=None):
        self.rng = np.random.default_rng(1)
        self.noise = noise
        self.silent_after = silent_after
        self.t0 = time.monotonic()
        self.last = None

    def read(self):
        now = time.monotonic()
        if self.silent_after is None or now - self.t0 < self.silent_after:
            w = np.array([0, 0, -1.2 * 9.80665, 0, 0, 0]) + self.noise * self.rng.standard_normal(6)
            self.last = (w, now)
        return self.last

    def close(self):
        pass


@pytest.fixture
def board(elf, tmp_path):
    emu = Emulator(str(elf), eeprom_path=str(tmp_path / "ee.bin"))
    ready = threading.Event()
    info = {}

    def on_ready(ep):
        info.update(ep)
        ready.set()

    th = threading.Thread(target=emu.serve, kwargs={"on_ready": on_ready, "duration": 30})
    th.start()
    assert ready.wait(5)
    client = MspClient.open(info["pty"], timeout=0.5)
    yield client
    client.close()
    emu.stop()
    th.join(10)
    emu.close()


def armed(client):
    return bool(client.request("STATUS")["flags"] & 1)


def test_no_arming_without_a_stable_tare(board, tmp_path):
    run = RealtimeRun(board, FakeCell(noise=2.0), scenario.hover(1.0), tmp_path / "a.csv")
    with pytest.raises(HilError, match="not at rest"):
        run.run()
    assert not armed(board)


def test_lost_load_cell_stream_disarms(board, tmp_path):
    run = RealtimeRun(board, FakeCell(silent_after=2.5), scenario.hover(5.0), tmp_path / "b.csv")
    with pytest.raises(HilError, match="load-cell stream lost"):
        run.run()
    assert not armed(board)
    assert (tmp_path / "b.csv").stat().st_size > 1000
