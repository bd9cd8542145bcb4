import pytest

from quadhil.pio import firmware_elf_path


@pytest.fixture(scope="session")
def elf():
    path = firmware_elf_path()
    assert path.exists(), f"{path} missing: scripts/setup.sh builds it"
    return path
