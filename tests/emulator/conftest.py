import sys
from pathlib import Path

import pytest

# the helper modules beside this file import under any pytest import mode
sys.path.insert(0, str(Path(__file__).resolve().parent))
import fwbuild  # noqa: E402

from quadhil import emulator  # noqa: E402


@pytest.fixture(scope="session")
def fw() -> dict[str, Path]:
    if not emulator.library_path().exists():
        pytest.fail(f"{emulator.library_path()} is not built (cmake --build, then cmake --install "
                    f"--prefix host)")
    return fwbuild.build_all()


@pytest.fixture
def echo(fw):
    with emulator.Emulator(fw["echo"]) as emu:
        yield emu
