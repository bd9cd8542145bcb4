import functools
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import fakeloop  # noqa: E402


@pytest.fixture
def fake():
    return fakeloop.fake_runner


@functools.cache
def firmware_status() -> str | None:
    """None if the built firmware flies a short pitch step under the emulator, else why not."""
    from quadhil import experiments as ex
    from quadhil.pio import firmware_elf_path
    elf = firmware_elf_path()
    if not elf.exists():
        return f"no firmware ELF at {elf} (build it with `quadhil build`)"
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        task = ex.RunTask("probe", ex.step_scenario("pitch", None, 1.0, 0),
                          str(Path(tmp) / "probe.csv"), elf=str(elf))
        out = ex.execute_task(task)
        if not out.ok:
            return f"the firmware does not fly yet: {out.error}"
        try:
            ex.step_cost(task.log_path, "pitch")
        except ValueError as e:
            return f"the firmware's probe run gives no step: {e}"
    return None


@pytest.fixture(scope="session")
def firmware(tmp_path_factory):
    """A private copy of the built ELF: a rebuild during the session cannot make a serial run
    and its parallel twin fly different firmware."""
    why = firmware_status()
    assert not why, why
    import shutil
    from quadhil.pio import firmware_elf_path
    copy = tmp_path_factory.mktemp("fw") / "firmware.elf"
    shutil.copyfile(firmware_elf_path(), copy)
    return str(copy)
