"""The argparse types of the options: each checks one value as it is parsed and returns it, so a
bad value stops the command before any work. A refused value raises a CliError that names the
option and what it accepts. argparse lets any exception but ArgumentTypeError, TypeError and
ValueError through parse_args, so these read exactly like the checks of several options together
in the commands (one line, exit 2).

Each type's `kind` says what sort of value it takes: the tests feed every option the bad values
of its kind."""

from __future__ import annotations

import ipaddress
import math
import os
import stat
from pathlib import Path

from quadhil.cli.errors import CliError

NAME_MAX_CHARS = 100        # a run name: file names add suffixes such as "-hil-mocap.png"


def _fmt(v: float) -> str:
    return str(v) if isinstance(v, int) else f"{v:g}"


class Quantity:
    """A finite number in the axis's display unit (deg for angles, m for positions), or with an
    explicit unit: 15deg, 0.26rad, 1.25m. -> (value, unit or None); the axis converts it
    (axes.Axis.si), since which units fit depends on it."""
    kind = "quantity"
    UNITS = ("deg", "rad", "m")

    def __init__(self, option: str) -> None:
        self.option = option

    def __call__(self, text: str) -> tuple[float, str | None]:
        t = text.strip()
        unit = next((u for u in self.UNITS if t.endswith(u)), None)
        number = t[:-len(unit)].strip() if unit else t
        try:
            v = float(number)
        except ValueError:
            v = math.nan
        if not math.isfinite(v):
            raise CliError(f"{self.option} must be a finite number, got {text[:40]} (optionally "
                           f"with a unit, {', '.join(self.UNITS)}: 15deg, 0.26rad, 1.25m)")
        return v, unit


class Number:
    """A finite number (a whole one with integer=True) in [lo, hi]; either end may be open
    (excluded) or absent."""
    kind = "number"

    def __init__(self, option: str, lo: float | None = None, hi: float | None = None, *,
                 lo_open: bool = False, hi_open: bool = False, unit: str = "",
                 integer: bool = False) -> None:
        self.option, self.lo, self.hi = option, lo, hi
        self.lo_open, self.hi_open, self.unit, self.integer = lo_open, hi_open, unit, integer

    def bounds(self) -> str:
        """'in [0, 1) s', '> 0 s', '<= 5' or '' (none)."""
        unit = f" {self.unit}" if self.unit else ""
        lo, hi = self.lo, self.hi
        if lo is not None and hi is not None:
            return (f"in {'(' if self.lo_open else '['}{_fmt(lo)}, {_fmt(hi)}"
                    f"{')' if self.hi_open else ']'}{unit}")
        if lo is not None:
            return f"{'>' if self.lo_open else '>='} {_fmt(lo)}{unit}"
        if hi is not None:
            return f"{'<' if self.hi_open else '<='} {_fmt(hi)}{unit}"
        return ""

    def contains(self, v: float) -> bool:
        lo, hi = self.lo, self.hi
        return math.isfinite(v) and (lo is None or (v > lo if self.lo_open else v >= lo)) \
            and (hi is None or (v < hi if self.hi_open else v <= hi))

    def __call__(self, text: str) -> float | int:
        try:
            v = int(text) if self.integer else float(text)
        except ValueError:
            v = None
        if v is not None and self.contains(v):
            return v
        number = "a whole number" if self.integer else "a finite number"
        bounds = self.bounds()
        need = bounds if v is not None and bounds else " ".join(filter(None, (number, bounds)))
        raise CliError(f"{self.option} must be {need}, got {text[:40]}")


class Vector:
    """n comma-separated numbers, each within +-limit."""
    kind = "vector"

    def __init__(self, option: str, n: int, limit: float, unit: str) -> None:
        self.option, self.n, self.limit, self.unit = option, n, limit, unit

    def __call__(self, text: str) -> tuple[float, ...]:
        try:
            v = tuple(float(x) for x in text.split(","))
        except ValueError:
            raise CliError(f"{self.option}: expected {self.n} comma-separated numbers, got "
                           f"{text!r}") from None
        if len(v) != self.n:
            raise CliError(f"{self.option}: expected {self.n} comma-separated numbers, got "
                           f"{len(v)}")
        if not all(map(math.isfinite, v)):
            raise CliError(f"{self.option}: numbers must be finite, got {text!r}")
        if max(map(abs, v)) > self.limit:
            raise CliError(f"{self.option}: each number must be within +-{self.limit:g} "
                           f"{self.unit}, got {text!r}")
        return v


# --- files and folders -----------------------------------------------------------------------

def _stat(option: str, path: str) -> os.stat_result | None:
    """The path's status; None if it does not exist. A path that cannot be looked up (a
    component is a file, a name is too long, no permission) is refused here."""
    try:
        return os.stat(path)
    except FileNotFoundError:
        return None
    except OSError as e:
        raise CliError(f"{option}: cannot use {path}: {e.strerror}") from None


def _writable_folder(option: str, path: str) -> None:
    """Where a file or folder will be created: the nearest existing ancestor must be a folder
    this process may write in."""
    p = Path(path).absolute()
    for parent in p.parents:
        st = _stat(option, str(parent))
        if st is None:
            continue
        if not stat.S_ISDIR(st.st_mode):
            raise CliError(f"{option}: cannot create {path}: {parent} is not a folder")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise CliError(f"{option}: cannot create {path}: {parent} is not writable")
        return


def _what(mode: int) -> str:
    return "a folder" if stat.S_ISDIR(mode) else "not a regular file"


class Checked:
    """A type that names its option in its messages."""

    def __init__(self, option: str) -> None:
        self.option = option


class InputFile(Checked):
    """An existing, readable regular file. Its contents are checked where they are read."""
    kind = "input_file"

    def __call__(self, text: str) -> str:
        st = _stat(self.option, text)
        if st is None:
            raise CliError(f"{self.option}: cannot read {text}: no such file")
        if not stat.S_ISREG(st.st_mode):
            raise CliError(f"{self.option}: cannot read {text}: {_what(st.st_mode)}")
        if not os.access(text, os.R_OK):
            raise CliError(f"{self.option}: cannot read {text}: permission denied")
        return text


class OutputFile(Checked):
    """A file to write: a new one in a writable folder, or an existing file (replaced)."""
    kind = "output_file"
    folder = False

    def __call__(self, text: str) -> str:
        st = _stat(self.option, text)
        if st is None:
            _writable_folder(self.option, text)
        elif stat.S_ISDIR(st.st_mode) != self.folder:
            raise CliError(f"{self.option}: {text} is {'not ' if self.folder else ''}a folder")
        elif not os.access(text, os.W_OK | (os.X_OK if self.folder else 0)):
            raise CliError(f"{self.option}: {text} is not writable")
        return text


class OutputDir(OutputFile):
    """A folder to write into: an existing folder, or one that can be created."""
    kind = "output_dir"
    folder = True


class Firmware(InputFile):
    """A firmware ELF the emulator accepts: an AVR ELF built for the board's MCU (opening an
    emulator on it takes under a millisecond and runs the emulator's own checks)."""
    kind = "firmware"

    def __call__(self, text: str) -> str:
        from quadhil.pio import FirmwareNotFound, firmware_elf
        if _stat(self.option, text) is None:
            try:
                firmware_elf(text)
            except FirmwareNotFound as e:
                raise CliError(f"{self.option}: {e}") from None
        super().__call__(text)
        from quadhil.emulator import Emulator, EmulatorError
        try:
            Emulator(text).close()
        except EmulatorError as e:
            raise CliError(f"{self.option}: {e}") from None
        return text


def _eeprom_bytes() -> int:
    from quadhil.emulator.binding import EEPROM_BYTES   # ctypes only, not the emulator's numpy
    return EEPROM_BYTES


class EepromImage(Checked):
    """The emulated board's EEPROM file: none yet (a board that never saved: factory defaults;
    created where it may be), or a regular file of exactly the EEPROM's size."""
    kind = "eeprom"

    def __call__(self, text: str) -> str:
        st = _stat(self.option, text)
        if st is None:
            _writable_folder(self.option, text)
        elif not stat.S_ISREG(st.st_mode):
            raise CliError(f"{self.option}: {text} is {_what(st.st_mode)}, not an EEPROM image")
        elif st.st_size != (EEPROM_BYTES := _eeprom_bytes()):
            raise CliError(f"{self.option}: {text} holds {st.st_size} bytes; an EEPROM image "
                           f"holds the board's {EEPROM_BYTES}")
        return text


class PtyLink(Checked):
    """Where `quadhil emu` makes its symlink to the pty: in an existing folder, replacing at
    most an older symlink."""
    kind = "pty_link"

    def __call__(self, text: str) -> str:
        p = Path(text)
        if p.is_symlink():
            return text
        if _stat(self.option, text) is not None:
            raise CliError(f"{self.option}: {text} exists and is not a symlink")
        parent = _stat(self.option, str(p.absolute().parent))
        if parent is None or not stat.S_ISDIR(parent.st_mode):
            raise CliError(f"{self.option}: {p.absolute().parent} is not a folder")
        return text


# --- boards, links and names -----------------------------------------------------------------

def host_port(text: str, option: str, allow_zero: bool = False) -> tuple[str, int]:
    """HOST:PORT (an empty host is 127.0.0.1); port 0 only with allow_zero (pick a free one)."""
    host, sep, port = text.rpartition(":")
    lo = 0 if allow_zero else 1
    if not sep or not port.isdigit() or not lo <= int(port) <= 65535:
        raise CliError(f"{option}: expected HOST:PORT with a port {lo}-65535, got {text!r}")
    return host or "127.0.0.1", int(port)


class IPv4(Checked):
    """An IPv4 address to bind, as the emulator's bridge takes it (localhost: 127.0.0.1)."""
    kind = "address"

    def __call__(self, text: str) -> str:
        try:
            return str(ipaddress.IPv4Address("127.0.0.1" if text == "localhost" else text))
        except ValueError:
            raise CliError(f"{self.option}: expected an IPv4 address like 127.0.0.1, got "
                           f"{text!r}") from None


class HostPort(Checked):
    """HOST:PORT -> (host, port), a port 1-65535."""
    kind = "host_port"

    def __call__(self, text: str) -> tuple[str, int]:
        return host_port(text, self.option)


class DaskAddress(Checked):
    """A Dask scheduler: [tcp|tls]://HOST:PORT or HOST:PORT (tcp), a port 1-65535."""
    kind = "dask_address"
    SCHEMES = ("tcp", "tls")

    def __call__(self, text: str) -> str:
        scheme, sep, rest = text.partition("://")
        if not sep:
            scheme, rest = "tcp", text
        if scheme not in self.SCHEMES:
            raise CliError(f"{self.option}: expected tcp://HOST:PORT or tls://HOST:PORT, got "
                           f"{text!r}")
        host, port = host_port(rest, self.option)
        return f"{scheme}://{host}:{port}"


class Target(Checked):
    """A board: `emu`, a pyserial URL (socket://HOST:PORT checked), or a serial device. A
    device path that does not exist is left to the opening (an unreachable target, exit 3);
    one that exists must be a character device."""
    kind = "target"

    def __call__(self, text: str) -> str:
        if text == "emu":
            return text
        scheme, sep, rest = text.partition("://")
        if sep:
            if scheme == "socket":
                host_port(rest.partition("?")[0], f"{self.option} {text}")
            return text
        st = _stat(self.option, text)
        if st is not None and not stat.S_ISCHR(st.st_mode):
            raise CliError(f"{self.option}: {text} is not a serial device ("
                           f"{'a folder' if stat.S_ISDIR(st.st_mode) else 'a file'})")
        return text


class LoadCell(Checked):
    """hil's --loadcell: udp://HOST:PORT, replay:FILE, nidaq:CHANNELS or a serial target."""
    kind = "loadcell"

    def __call__(self, text: str) -> str:
        if text.startswith("replay:"):
            InputFile(f"{self.option} replay:")(text.removeprefix("replay:"))
        elif text.startswith("udp://"):
            host_port(text.removeprefix("udp://"), self.option, allow_zero=True)
        elif not text.startswith("nidaq:"):
            Target(self.option)(text)
        return text


class RunName(Checked):
    """A run's name, which names its files: no folders, no control characters."""
    kind = "name"

    def __call__(self, text: str) -> str:
        if len(text) > NAME_MAX_CHARS or text in (".", "..") or any(
                c in "/\\" or not c.isprintable() for c in text):
            raise CliError(f"{self.option}: a file-name-safe name of at most {NAME_MAX_CHARS} "
                           f"characters (no / or \\), got {text[:40]!r}")
        return text
