"""The board ELF for the emulated-board tests (test_emulated_*.py), built once per session."""

import sys
from pathlib import Path

import pytest

from quadhil import emulator
from quadhil.pio import firmware_elf_path, run_pio

sys.path.insert(0, str(Path(__file__).resolve().parent))  # msp_frames


@pytest.fixture(scope="session")
def elf():
    assert emulator.library_path().exists(), f"{emulator.library_path()} is not built"
    run_pio(["run", "-e", "megaatmega2560"], capture_output=True, text=True)
    return firmware_elf_path()
