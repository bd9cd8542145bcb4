"""Running PlatformIO for this repository, online or with the offline override.

`scripts/pio_offline.py` writes `.quadhil/pio/offline.ini`; when that file exists, PlatformIO must
use the project's own core dir (where the offline tool-scons lives) and must not phone home.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import subprocess
import sys
from pathlib import Path

PIO_STATE_DIR = Path(".quadhil") / "pio"  # relative to the repository root, git-ignored


class PioError(RuntimeError):
    """A PlatformIO command failed or PlatformIO is not installed."""


def repo_root() -> Path:
    """The repository holding platformio.ini: found from this file, else from the cwd."""
    for start in (Path(__file__).resolve().parent, Path.cwd().resolve()):
        for folder in (start, *start.parents):
            if (folder / "platformio.ini").is_file():
                return folder
    raise PioError("cannot find the quadhil repository (no platformio.ini above "
                   f"{Path(__file__).resolve().parent} or {Path.cwd()})")


def core_dir() -> Path:
    return repo_root() / PIO_STATE_DIR / "core"


def offline_config_path() -> Path:
    return repo_root() / PIO_STATE_DIR / "offline.ini"


def pio_env() -> dict:
    """os.environ, plus the offline core dir and no network chatter if the override exists."""
    env = dict(os.environ)
    if offline_config_path().is_file():
        env.update(
            PLATFORMIO_CORE_DIR=str(core_dir()),
            PLATFORMIO_SETTING_ENABLE_TELEMETRY="no",
            # Otherwise a 7-day upgrade check calls the registry.
            PLATFORMIO_DISABLE_UPGRADE_CHECK="true",
        )
    return env


def firmware_elf_path(env: str = "megaatmega2560") -> Path:
    """Where PlatformIO builds environment `env`'s firmware (it need not exist)."""
    return repo_root() / ".pio" / "build" / env / "firmware.elf"


class FirmwareNotFound(FileNotFoundError):
    """The firmware ELF to fly does not exist: not built yet, or a wrong path."""


def firmware_elf(elf: str | Path | None = None, env: str = "megaatmega2560") -> Path:
    """The firmware ELF every run, board and command flies: `elf`, else the build output of
    `env`; FirmwareNotFound, saying how to get one, when it is missing."""
    path = Path(elf) if elf else firmware_elf_path(env)
    if not path.is_file():
        how = "build it with `quadhil build`" if not elf else "give the path of a built ELF"
        raise FirmwareNotFound(f"firmware ELF {path} not found: {how}")
    return path


def _pio_executable() -> str:
    # The interpreter's own venv first (an installed quadhil), then the repository's dev venv.
    for candidate in (Path(sys.executable).with_name("pio"), repo_root() / ".venv" / "bin" / "pio"):
        if candidate.is_file():
            return str(candidate)
    found = shutil.which("pio")
    if not found:
        raise PioError("PlatformIO not found: pip install platformio into the venv")
    return found


@contextlib.contextmanager
def _one_at_a_time():
    """PlatformIO keeps per-project state (.pio/build, its checksums): two runs at once in one
    repository (two terminals, parallel tests) would rebuild over each other, so they take turns."""
    folder = repo_root() / PIO_STATE_DIR
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "run.lock", "a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            print("waiting for another PlatformIO run in this repository to finish",
                  file=sys.stderr, flush=True)
            fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def run_pio(args, check: bool = True, **kwargs) -> subprocess.CompletedProcess:
    """Run `pio *args` in the repository root, one at a time; extra kwargs go to subprocess.run."""
    cmd = [_pio_executable(), *map(str, args)]
    kwargs.setdefault("cwd", repo_root())
    with _one_at_a_time():
        result = subprocess.run(cmd, env=pio_env(), **kwargs)
    if check and result.returncode != 0:
        message = f"command failed (exit {result.returncode}): pio {' '.join(cmd[1:])}"
        output = result.stderr or result.stdout or ""  # None unless the caller captured it
        if isinstance(output, bytes):
            output = output.decode(errors="replace")
        if output:
            message += "\n" + "\n".join(output.rstrip().splitlines()[-20:])
        raise PioError(message)
    return result
