"""One emulated board: the Emulator class over libquademu (binding.py)."""

from __future__ import annotations

import ctypes as C
import os
import threading
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from quadhil import files, protocol
from quadhil.emulator.binding import (FAULT, FAULT_KINDS, FLASH_BYTES, MOTORS, MPU6050_ADDR,
                                      MS5611_ADDR, MSG, OK, RC_CHANNELS, STOPPED, UARTS, Config,
                                      EmulatorError, Endpoints, Fault, FirmwareCrash, ProfileCount,
                                      ProfileFn, Stats, default_motor_outputs, load_library)

_EDGE_RING = 256


class Emulator:
    """One emulated board. Lockstep calls (run_to, step, step_with_input) advance it to exact
    cycles; serve() runs it free at real time with UART0 on a pty and/or TCP.

    eeprom_path: file the 4 KB EEPROM is loaded from (if it exists) and saved to.
    motor_outputs: timer outputs of motors 1..4, default protocol.toml's board.motor_outputs.
    vcd_path / vcd_signals: trace of motor1-4, uart0-3_tx/_rx or port pins like "PE3".
    gdb_port: start halted with simavr's GDB server there (it binds all interfaces).
    heartbeat_symbol: the firmware's 1 kHz tick counter in RAM, default protocol.toml's
    board.heartbeat_symbol; heartbeat_ms: it must advance within this emulated window (0: off),
    the first advance after start or a reset may take boot_ms.
    mpu6050: attach an MPU-6050 at 0x68 on the I2C bus (else the bus is empty), lying flat and
    still until mpu6050_set().
    ms5611: attach an MS5611 barometer at 0x77 beside it, in the standard atmosphere at sea
    level until ms5611_set().
    bootloader_hex: Intel hex of a bootloader for the boot section, where every reset starts (the
    Mega's BOOTRST fuse); elf_path None is then an erased application. reset_on_open: opening
    serve()'s pty resets the board, as the DTR line of a Mega's USB-serial chip does.
    battery: (volts, sag_v) of battery_set(), else no battery (the firmware reads 0 V).
    The RC receiver (protocol.toml [rc]) is off until rc_enable().
    """

    def __init__(self, elf_path: str | os.PathLike | None, eeprom_path: str | os.PathLike | None = None,
                 motor_outputs: Sequence[str] | None = None, vcd_path: str | os.PathLike | None = None,
                 vcd_signals: Sequence[str] | None = None, gdb_port: int | None = None, *,
                 heartbeat_symbol: str | None = None, heartbeat_ms: float = 50.0,
                 boot_ms: float = 1000.0, raise_on_reset: bool = False, log_level: int = 2,
                 mpu6050: bool = False, ms5611: bool = False, bootloader_hex: str | os.PathLike | None = None,
                 reset_on_open: bool = False, battery: tuple[float, float] | None = None):
        self._h = None                  # before anything can fail: close() runs from __del__
        self._lock = None
        lib = load_library()
        self._lib = lib
        outputs = list(motor_outputs) if motor_outputs is not None else default_motor_outputs()
        if len(outputs) != MOTORS:
            raise EmulatorError(f"motor_outputs needs {MOTORS} entries, got {outputs!r}")
        cfg = Config()
        lib.qe_config_init(C.byref(cfg))
        cfg.elf_path = os.fsencode(elf_path) if elf_path is not None else None
        cfg.bootloader_hex = os.fsencode(bootloader_hex) if bootloader_hex is not None else None
        cfg.reset_on_open = int(reset_on_open)
        cfg.eeprom_path = os.fsencode(eeprom_path) if eeprom_path is not None else None
        cfg.motor_outputs = ",".join(outputs).encode()
        cfg.vcd_path = os.fsencode(vcd_path) if vcd_path is not None else None
        cfg.vcd_signals = ",".join(vcd_signals).encode() if vcd_signals else None
        cfg.gdb_port = gdb_port or 0
        hb = heartbeat_symbol or protocol.load().board["heartbeat_symbol"]
        cfg.heartbeat_symbol = hb.encode()
        cfg.heartbeat_ms, cfg.boot_ms = heartbeat_ms, boot_ms
        cfg.raise_on_reset, cfg.log_level = int(raise_on_reset), log_level
        rc = protocol.load().raw["rc"]
        cfg.ppm_pin = rc["pin"].encode()
        cfg.ppm_frame_us, cfg.ppm_mark_us = rc["frame_us"], rc["mark_us"]
        cfg.ppm_sync_min_us = rc["sync_min_us"]
        if eeprom_path is not None:     # the EEPROM file is written: one writer at a time
            self._lock = files.lock(eeprom_path, "open for writing", EmulatorError,
                                    "one writer per EEPROM image")
        err = C.create_string_buffer(MSG)
        self._h = lib.qe_open(C.byref(cfg), err, MSG)
        if not self._h:
            self.close()
            raise EmulatorError(err.value.decode(errors="replace"))
        self.elf_path = Path(elf_path) if elf_path is not None else None
        self.frequency = lib.qe_frequency(self._h)
        self._mot = np.zeros(MOTORS)
        self._mot_p = self._mot.ctypes.data
        self._rx = C.create_string_buffer(1 << 16)
        self._edges = np.zeros(_EDGE_RING, dtype=np.uint32)
        self._stop = threading.Event()
        self._gyro, self._accel = (C.c_double * 3)(), (C.c_double * 3)()
        self._rc = (C.c_uint16 * RC_CHANNELS)()
        # bound once: the closed loop calls these thousands of times per second
        self._step_io = lib.qe_step_io
        self._mpu_set = lib.qe_mpu6050_set
        self._baro_set = lib.qe_ms5611_set
        if mpu6050:
            self.mpu6050_attach()
        if ms5611:
            self.ms5611_attach()
        if battery:
            self.battery_set(*battery)

    # -- lifetime --------------------------------------------------------------------------
    def close(self) -> None:
        """Save the EEPROM, finish the VCD, free the core. Idempotent."""
        h, self._h = self._h, None      # cleared first: a signal handler re-entering close()
        if h:                           # finds nothing left to free
            self._lib.qe_close(h)
        lock, self._lock = self._lock, None
        files.unlock(lock)

    def __enter__(self) -> "Emulator":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        self.close()

    def _handle(self):
        if not self._h:
            raise EmulatorError("the emulator is closed")
        return self._h

    def check_status(self, rc: int) -> None:
        """Raise what a library call's status rc means (FirmwareCrash, EmulatorError); OK
        passes."""
        self._check(rc)

    def _check(self, rc: int) -> None:
        if rc == OK:
            return
        if rc == FAULT:
            f = Fault()
            self._lib.qe_get_fault(self._h, C.byref(f))
            raise FirmwareCrash(FAULT_KINDS.get(f.kind, str(f.kind)), f.pc, f.cycle,
                                f.message.decode(errors="replace"))
        raise EmulatorError(self._lib.qe_last_error(self._h).decode(errors="replace"))

    # -- lockstep --------------------------------------------------------------------------
    @property
    def cycle(self) -> int:
        return self._lib.qe_cycle(self._handle())

    @property
    def time_s(self) -> float:
        return self.cycle / self.frequency

    def run_to(self, cycle: int) -> None:
        """Advance to an absolute cycle (at most one instruction past it)."""
        self._check(self._lib.qe_run_to(self._handle(), cycle))

    def step(self, cycles: int) -> None:
        """Advance by cycles from the previous target, so steps never accumulate drift."""
        self._check(self._lib.qe_step(self._handle(), cycles))

    def step_with_input(self, cycles: int, port: int = 0, data: bytes = b"") -> np.ndarray:
        """The closed loop's step in one C call: queue data on a UART, step, return motors_us()."""
        rc = self._step_io(self._h or self._handle(), cycles, port, data, len(data), self._mot_p)
        if rc:
            self._check(rc)
        return self._mot.copy()

    def native_entry(self) -> tuple[int, int, int, int, int]:
        """This emulator's handle and the addresses of qe_step_io, qe_uart_read,
        qe_mpu6050_set and qe_ms5611_set in the loaded library, for the native lockstep loop
        (quadhil._dynamics.LockstepKernel), which steps it without a Python call per step."""
        def address(f) -> int:
            return C.cast(f, C.c_void_p).value
        return (self._handle(), address(self._step_io), address(self._lib.qe_uart_read),
                address(self._mpu_set), address(self._baro_set))

    def uart_write(self, port: int, data: bytes) -> None:
        """Queue host->AVR bytes; they enter the AVR as fast as its UART takes them, none lost."""
        self._check(self._lib.qe_uart_write(self._handle(), port, bytes(data), len(data)))

    def uart_read(self, port: int) -> bytes:
        """AVR->host bytes transmitted since the last read."""
        if not 0 <= port < UARTS:
            raise EmulatorError(f"no UART{port} (the atmega2560 has UART0-3)")
        h, out = self._handle(), []
        while n := self._lib.qe_uart_read(h, port, self._rx, len(self._rx)):
            out.append(self._rx.raw[:n])
        return b"".join(out)

    def motors_us(self) -> np.ndarray:
        """ESC pulse widths of motors 1..4 in microseconds, from the timer registers."""
        self._lib.qe_motors_us(self._handle(), self._mot_p)
        return self._mot.copy()

    def enable_edge_capture(self, enable: bool = True) -> None:
        """Time the motor pins' compare-output edges (validates motors_us())."""
        self._lib.qe_edge_capture(self._handle(), int(enable))

    def edge_pulses_us(self) -> list[np.ndarray]:
        """Per motor, the pulse widths (us) seen on the pin since the last call (<= 256 each)."""
        h, p, us = self._handle(), self._edges.ctypes.data, self.frequency / 1e6
        return [self._edges[:self._lib.qe_edge_widths(h, m, p, _EDGE_RING)] / us
                for m in range(MOTORS)]

    # -- sensors -------------------------------------------------------------------------
    def mpu6050_attach(self, addr: int = MPU6050_ADDR) -> None:
        """Put an MPU-6050 on the I2C bus (7-bit addr; 0x69 is AD0 high). Once per emulator."""
        self._check(self._lib.qe_mpu6050_attach(self._handle(), addr))

    def mpu6050_set(self, gyro_radps: Sequence[float], accel_mps2: Sequence[float],
                    temp_c: float = 25.0) -> None:
        """The MPU-6050's sample from now on, in its own (sensor) axes: angular rate [rad/s],
        specific force [m/s^2], die temperature [deg C]. It scales them by the ranges the
        firmware configured, saturating like the chip."""
        g, a = self._gyro, self._accel
        g[0], g[1], g[2] = gyro_radps
        a[0], a[1], a[2] = accel_mps2
        status = self._mpu_set(self._h or self._handle(), g, a, temp_c)
        if status:
            self._check(status)

    def ms5611_attach(self, addr: int = MS5611_ADDR) -> None:
        """Put an MS5611 barometer on the I2C bus (7-bit addr 0x77; 0x76 is CSB high). Once
        per emulator."""
        self._check(self._lib.qe_ms5611_attach(self._handle(), addr))

    def ms5611_set(self, pressure_pa: float, temp_c: float = 25.0) -> None:
        """What the MS5611's next conversions measure: pressure [Pa] and temperature [deg C],
        the raw values being those the datasheet's compensation turns into them."""
        status = self._baro_set(self._h or self._handle(), pressure_pa, temp_c)
        if status:
            self._check(status)

    def ms5611_prom_set(self, words: Sequence[int]) -> None:
        """Another part's PROM: eight 16-bit words as given (word 7's CRC-4 nibble is not
        recomputed, so a corrupt PROM can be modelled); the firmware reads it at boot."""
        if len(words) != 8 or not all(0 <= w <= 0xFFFF for w in words):
            raise EmulatorError(f"the MS5611 PROM is eight 16-bit words, got {list(words)!r}")
        self._check(self._lib.qe_ms5611_prom_set(self._handle(), (C.c_uint16 * 8)(*words)))

    def set_rc(self, channels_us: Sequence[int]) -> None:
        """The receiver's channel pulses [us], protocol.toml's [rc] channels in order; they take
        effect at the next PPM frame."""
        if len(channels_us) != RC_CHANNELS:
            raise EmulatorError(f"set_rc needs {RC_CHANNELS} channels, got {len(channels_us)}")
        for i, us in enumerate(channels_us):
            if not 0 <= us <= 0xFFFF:
                raise EmulatorError(f"RC channel {i + 1}: {us} us is out of range")
            self._rc[i] = int(us)
        self._check(self._lib.qe_ppm_set(self._handle(), self._rc))

    def rc_enable(self, on: bool = True) -> None:
        """Start the PPM signal (set_rc first) or stop it: a signal loss, the line idles high."""
        self._check(self._lib.qe_ppm_enable(self._handle(), int(on)))

    def battery_set(self, volts: float, sag_v: float = 0.0) -> None:
        """The flight battery on the board's divider (protocol.toml board.vbat_*): `volts` with
        the motors stopped, `sag_v` less at full throttle on all four."""
        b = protocol.load().board
        divider = (b["vbat_r_top_ohm"] + b["vbat_r_bottom_ohm"]) / b["vbat_r_bottom_ohm"]
        self._check(self._lib.qe_battery_set(self._handle(), b["vbat_adc"], divider, volts,
                                             sag_v))

    def eeprom_flush(self) -> None:
        """Write the EEPROM file now (else once the firmware's writes are over, and at close)."""
        self._check(self._lib.qe_eeprom_flush(self._handle()))

    def eeprom(self) -> bytes:
        buf = C.create_string_buffer(8192)
        n = self._lib.qe_eeprom(self._handle(), buf, len(buf))
        return buf.raw[:n]

    def flash(self) -> bytes:
        """The 256 KB flash as it is now (what a bootloader's self-programming wrote)."""
        buf = C.create_string_buffer(FLASH_BYTES)
        n = self._lib.qe_flash(self._handle(), buf, len(buf))
        return buf.raw[:n]

    @property
    def resets(self) -> int:
        return self.stats()["resets"]

    def stats(self) -> dict:
        s = Stats()
        self._lib.qe_get_stats(self._handle(), C.byref(s))
        emulated = s.cycles / self.frequency
        return {
            "cycles": s.cycles,
            "emulated_s": emulated,
            "sleep_cycles": s.sleep_cycles,
            "sleep_fraction": s.sleep_cycles / s.cycles if s.cycles else 0.0,
            "resets": s.resets,
            "wall_s": s.wall_s,
            "realtime_factor": emulated / s.wall_s if s.wall_s else 0.0,
            "heartbeat": s.heartbeat if s.heartbeat_addr >= 0 else None,
            "uart": [{"in": u.in_, "out": u.out, "queued": u.queued, "dropped": u.dropped,
                      "xoff": u.xoff} for u in s.uart],
            "mpu6050_reads": s.mpu6050_reads,
            "ms5611_conversions": s.ms5611_conversions,
            "ppm_frames": s.ppm_frames,
            "ppm_late_max_cycles": s.ppm_late_max,
        }

    # -- profiler ------------------------------------------------------------------------
    def profile_enable(self, on: bool = True) -> None:
        """Charge every cycle the lockstep calls run to the firmware function it ran in (the
        ELF's symbols), interrupts to their handlers. Counters accumulate from the first enable;
        off (the default) the run loop is the plain one."""
        self._check(self._lib.qe_profile_enable(self._handle(), int(on)))

    def profile_functions(self) -> list[dict]:
        """The profile's rows by address, the last one the code no symbol covers: name (as in
        the ELF), addr and size in bytes, vector (the interrupt it handles; -1 none, -2 several).
        Empty before profile_enable()."""
        h = self._handle()
        n = self._lib.qe_profile_functions(h, None, 0)
        rows = (ProfileFn * n)()
        self._lib.qe_profile_functions(h, rows, n)
        return [{"name": r.name.decode(errors="replace"), "addr": r.addr, "size": r.size,
                 "vector": r.vector} for r in rows]

    def profile_counts(self) -> np.ndarray:
        """Counters so far, one row per profile_functions() row: cycles, isr_cycles, calls,
        interrupts (uint64)."""
        h = self._handle()
        n = self._lib.qe_profile_counts(h, None, 0)
        out = np.zeros((n, len(ProfileCount._fields_)), dtype=np.uint64)
        self._lib.qe_profile_counts(h, out.ctypes.data, n)
        return out

    def profile_word_cycles(self) -> np.ndarray:
        """Cycles so far at every flash word (uint64, index = byte address / 2): an
        instruction's at its first word, an interrupt's entry at its vector slot. Empty before
        profile_enable()."""
        return self._profile_words(self._lib.qe_profile_word_cycles, np.uint64)

    def profile_word_rows(self) -> np.ndarray:
        """The profile_functions() row every flash word belongs to (uint32)."""
        return self._profile_words(self._lib.qe_profile_word_rows, np.uint32)

    def _profile_words(self, fn, dtype) -> np.ndarray:
        h = self._handle()
        out = np.zeros(fn(h, None, 0), dtype=dtype)
        fn(h, out.ctypes.data, len(out))
        return out

    # -- free-running ----------------------------------------------------------------------
    def serve(self, pty: bool = True, tcp_port: int | None = None, bind: str = "127.0.0.1",
              realtime_factor: float = 1.0, duration: float | None = None,
              on_ready: Callable[[dict], None] | None = None,
              pty_link: str | os.PathLike | None = None,
              on_slice: Callable[["Emulator"], None] | None = None,
              slice_s: float = 0.05) -> dict:
        """Run paced at realtime_factor x real time with UART0 on a pty and/or a TCP server
        (tcp_port 0 picks a free port) until stop(), duration wall seconds, or an exception
        (KeyboardInterrupt included). on_ready(endpoints) runs once both are open; endpoints is
        {"pty": path or None, "pty_link": path or None, "tcp": (host, port) or None}. pty_link
        makes a symlink to the pty for the duration. on_slice(self) runs between slices of
        slice_s wall seconds (e.g. a virtual load cell reading the motors). Returns the
        endpoints."""
        h, ep, link_lock = self._handle(), Endpoints(), None
        self._check(self._lib.qe_bridge_open(h, int(pty), bind.encode(),
                                             -1 if tcp_port is None else tcp_port, C.byref(ep)))
        info = {"pty": ep.pty.decode() or None, "pty_link": None,
                "tcp": (bind, ep.tcp_port) if tcp_port is not None else None}
        try:
            if pty_link is not None and info["pty"]:
                link = Path(pty_link)
                link_lock = files.lock(link, "served as the pty link of an emulator",
                                       EmulatorError, "it is left alone")
                if link.is_symlink():   # a stale link: its emulator is gone
                    link.unlink()
                link.symlink_to(info["pty"])
                info["pty_link"] = str(link)
            if on_ready:
                on_ready(info)
            end = None if duration is None else time.monotonic() + duration
            while not self._stop.is_set():
                left = slice_s if end is None else min(slice_s, end - time.monotonic())
                if left <= 0:
                    break
                rc = self._lib.qe_bridge_run(h, realtime_factor, left)
                if rc == STOPPED:
                    break
                self._check(rc)
                if on_slice:
                    on_slice(self)
        finally:
            self._stop.clear()
            self._lib.qe_bridge_close(h)
            if info["pty_link"]:
                Path(info["pty_link"]).unlink(missing_ok=True)
            files.unlock(link_lock)
        return info

    def stop(self) -> None:
        """End serve() from another thread or a signal handler."""
        self._stop.set()
        if self._h:
            self._lib.qe_bridge_stop(self._h)
