import threading

import pytest

from quadhil.board.client import MspClient
from quadhil.emulator import Emulator
from quadhil.pio import firmware_elf_path


@pytest.fixture(scope="session")
def elf():
    path = firmware_elf_path()
    assert path.exists(), f"{path} missing: scripts/setup.sh builds it"
    return path


@pytest.fixture
def board(elf, tmp_path):
    """A client of the emulated board served on its pty, as a real-time run reaches it."""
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
