"""libquademu (emulator/, C on libsimavr) through ctypes: the library, the mirrors of the structs
of emulator/include/quademu.h, and their check against the library's own ABI table (qe_abi)."""

from __future__ import annotations

import ctypes as C
import os
from pathlib import Path

from quadhil import protocol

_P = protocol.load()
F_CPU = _P.board["f_cpu"]
RC_CHANNELS = len(_P.raw["rc"]["channels"])
UARTS = 4
MOTORS = 4
MPU6050_ADDR = 0x68
MS5611_ADDR = 0x77     # CSB low, as on MultiWii's boards
MSG = 256
FLASH_BYTES = 256 * 1024
# The Arduino Mega 2560's own bootloader, as Debian's arduino-core-avr ships it (setup.sh installs
# that package for the firmware build already).
BOOTLOADER_HEX = ("/usr/share/arduino/hardware/arduino/avr/bootloaders/stk500v2/"
                  "stk500boot_v2_mega2560.hex")
PROFILE_NAME = 128
EEPROM_BYTES = 4096     # the ATmega2560's; libquademu refuses an image file of another size

OK, FAULT, STOPPED, ERROR = 0, 1, 2, -1
FAULT_KINDS = {1: "crash", 2: "done", 3: "invalid_opcode", 4: "hang", 5: "reset"}


class EmulatorError(Exception):
    """The emulator cannot do what was asked: bad firmware file, bad argument, system error."""


class FirmwareCrash(EmulatorError):
    """Supervision tripped: the firmware crashed, stopped, hung, executed an invalid opcode or
    (with raise_on_reset) reset. `kind` is one of FAULT_KINDS' values; `pc` is a byte address."""

    def __init__(self, kind: str, pc: int, cycle: int, detail: str):
        self.kind, self.pc, self.cycle, self.detail = kind, pc, cycle, detail
        super().__init__(f"firmware {kind} at PC 0x{pc:05x}, cycle {cycle} "
                         f"({cycle / F_CPU * 1e3:.3f} ms): {detail}")


class Config(C.Structure):
    _fields_ = [("elf_path", C.c_char_p), ("eeprom_path", C.c_char_p),
                ("motor_outputs", C.c_char_p), ("vcd_path", C.c_char_p),
                ("vcd_signals", C.c_char_p), ("gdb_port", C.c_int),
                ("heartbeat_symbol", C.c_char_p),
                ("heartbeat_ms", C.c_double), ("boot_ms", C.c_double),
                ("raise_on_reset", C.c_int), ("log_level", C.c_int),
                ("ppm_pin", C.c_char_p), ("ppm_frame_us", C.c_uint32),
                ("ppm_mark_us", C.c_uint32), ("ppm_sync_min_us", C.c_uint32),
                ("bootloader_hex", C.c_char_p), ("reset_on_open", C.c_int)]


class UartStats(C.Structure):
    _fields_ = [(n, C.c_uint64) for n in ("in_", "out", "queued", "dropped", "xoff")]


class Stats(C.Structure):
    _fields_ = [("cycles", C.c_uint64), ("sleep_cycles", C.c_uint64), ("resets", C.c_uint64),
                ("wall_s", C.c_double), ("heartbeat_addr", C.c_int32),
                ("heartbeat", C.c_uint32), ("uart", UartStats * UARTS),
                ("mpu6050_reads", C.c_uint64), ("ppm_frames", C.c_uint64),
                ("ppm_late_max", C.c_uint32), ("ms5611_conversions", C.c_uint64)]


class Fault(C.Structure):
    _fields_ = [("kind", C.c_int), ("pc", C.c_uint32), ("cycle", C.c_uint64),
                ("message", C.c_char * MSG)]


class Endpoints(C.Structure):
    _fields_ = [("pty", C.c_char * 128), ("tcp_port", C.c_int)]


class ProfileFn(C.Structure):
    _fields_ = [("name", C.c_char * PROFILE_NAME), ("addr", C.c_uint32), ("size", C.c_uint32),
                ("vector", C.c_int32)]


class ProfileCount(C.Structure):
    _fields_ = [(n, C.c_uint64) for n in ("cycles", "isr_cycles", "calls", "interrupts")]


# quademu.h's name of every mirror; a field named like a Python keyword carries a trailing "_".
STRUCTS = {"qe_config_t": Config, "qe_uart_stats_t": UartStats, "qe_stats_t": Stats,
           "qe_fault_t": Fault, "qe_endpoints_t": Endpoints, "qe_profile_fn_t": ProfileFn,
           "qe_profile_count_t": ProfileCount}
CONSTANTS = {"QE_UARTS": UARTS, "QE_MOTORS": MOTORS, "QE_PPM_CHANNELS": RC_CHANNELS,
             "QE_MSG_LEN": MSG, "QE_PROFILE_NAME": PROFILE_NAME}


def check_abi(lib: C.CDLL, structs: dict = STRUCTS, constants: dict = CONSTANTS) -> None:
    """Raise EmulatorError at the first size, field offset or array length where the ctypes
    mirrors disagree with the library."""
    def abi(name: str) -> int:
        value = lib.qe_abi(name.encode())
        if value < 0:
            raise EmulatorError(f"libquademu does not describe {name}: the binding and the "
                                f"library come from different versions")
        return value

    for name, value in constants.items():
        if (want := abi(name)) != value:
            raise EmulatorError(f"{name} is {want} in libquademu, {value} in the binding")
    for name, struct in structs.items():
        if (want := abi(name)) != C.sizeof(struct):
            raise EmulatorError(f"struct {name} is {want} bytes in libquademu, "
                                f"{C.sizeof(struct)} in the binding's {struct.__name__}")
        for field, *_ in struct._fields_:
            c_name = f"{name}.{field.rstrip('_')}"
            offset = getattr(struct, field).offset
            if (want := abi(c_name)) != offset:
                raise EmulatorError(f"{c_name} is at offset {want} in libquademu, "
                                    f"{offset} in the binding's {struct.__name__}")


def library_path() -> Path:
    """libquademu.so: $QUADHIL_EMULATOR_LIB, else the copy CMake installs into the quadhil
    package folder."""
    env = os.environ.get("QUADHIL_EMULATOR_LIB")
    return Path(env) if env else Path(__file__).resolve().parent.parent / "libquademu.so"


_lib_cache = None


def load_library() -> C.CDLL:
    """The library, loaded and checked once."""
    global _lib_cache
    if _lib_cache is None:
        path = library_path()
        if not path.exists():
            raise EmulatorError(
                f"{path} is missing: build it with cmake -S . -B build/dev && cmake --build "
                f"build/dev && cmake --install build/dev --prefix host")
        so = C.CDLL(str(path))
        h, u64, i, sz, p, d = C.c_void_p, C.c_uint64, C.c_int, C.c_size_t, C.c_void_p, C.c_double
        for name, res, args in [
            ("qe_abi", C.c_long, [C.c_char_p]),
            ("qe_config_init", None, [C.POINTER(Config)]),
            ("qe_open", h, [C.POINTER(Config), C.c_char_p, sz]),
            ("qe_close", None, [h]),
            ("qe_last_error", C.c_char_p, [h]),
            ("qe_cycle", u64, [h]),
            ("qe_frequency", C.c_uint32, [h]),
            ("qe_run_to", i, [h, u64]),
            ("qe_step", i, [h, u64]),
            ("qe_step_io", i, [h, u64, i, C.c_char_p, sz, p]),
            ("qe_uart_write", i, [h, i, C.c_char_p, sz]),
            ("qe_uart_read", sz, [h, i, p, sz]),
            ("qe_motors_us", None, [h, p]),
            ("qe_edge_capture", i, [h, i]),
            ("qe_edge_widths", sz, [h, i, p, sz]),
            ("qe_get_stats", None, [h, C.POINTER(Stats)]),
            ("qe_get_fault", i, [h, C.POINTER(Fault)]),
            ("qe_eeprom", sz, [h, p, sz]),
            ("qe_eeprom_flush", i, [h]),
            ("qe_flash", sz, [h, p, sz]),
            ("qe_mpu6050_attach", i, [h, i]),
            ("qe_mpu6050_set", i, [h, p, p, d]),
            ("qe_ms5611_attach", i, [h, i]),
            ("qe_ms5611_set", i, [h, d, d]),
            ("qe_ms5611_prom_set", i, [h, p]),
            ("qe_ppm_set", i, [h, p]),
            ("qe_battery_set", i, [h, i, d, d, d]),
            ("qe_ppm_enable", i, [h, i]),
            ("qe_bridge_open", i, [h, i, C.c_char_p, i, C.POINTER(Endpoints)]),
            ("qe_bridge_run", i, [h, d, d]),
            ("qe_bridge_stop", None, [h]),
            ("qe_bridge_close", None, [h]),
            ("qe_profile_enable", i, [h, i]),
            ("qe_profile_functions", sz, [h, p, sz]),
            ("qe_profile_counts", sz, [h, p, sz]),
            ("qe_profile_word_cycles", sz, [h, p, sz]),
            ("qe_profile_word_rows", sz, [h, p, sz]),
        ]:
            try:
                fn = getattr(so, name)
            except AttributeError:
                raise EmulatorError(f"{path} has no {name}: it is older than this binding, "
                                    f"rebuild and reinstall it") from None
            fn.restype, fn.argtypes = res, args
        check_abi(so)
        _lib_cache = so
    return _lib_cache


def default_motor_outputs() -> list[str]:
    return list(_P.board["motor_outputs"])
