"""Supervision: every way the firmware can die is raised as FirmwareCrash within one step,
naming the cause, the PC and the cycle; resets are counted."""

import pytest

from emu_helpers import MS, exchange, run_ms
from quadhil.emulator import Emulator, EmulatorError, FirmwareCrash

STEP = 8 * MS


def provoke(emu, command: bytes):
    """Boot, send the command, and step until supervision trips; return (exception, steps)."""
    assert exchange(emu, 0, b"", ms=10) == b"boot\n"
    emu.uart_write(0, command)
    for steps in range(1, 50):
        try:
            emu.step(STEP)
        except FirmwareCrash as e:
            return e, steps
    pytest.fail("no fault raised")


@pytest.mark.parametrize("command, kind, detail", [
    (b"C", "crash", "Invalid write address"),
    (b"D", "done", "interrupts disabled"),
    (b"I", "invalid_opcode", "Invalid Opcode"),
])
def test_fault_raised_in_the_step_it_happens(fw, command, kind, detail):
    with Emulator(fw["faults"]) as emu:
        e, steps = provoke(emu, command)
        assert steps == 1
        assert e.kind == kind and detail in e.detail
        assert 0 < e.pc < 0x40000 and 10 * MS < e.cycle <= emu.cycle
        assert f"PC 0x{e.pc:05x}" in str(e) and f"cycle {e.cycle}" in str(e)
        assert isinstance(e, EmulatorError)
        with pytest.raises(FirmwareCrash):      # a dead core stays dead
            emu.step(STEP)


def test_invalid_opcode_pc_is_the_instruction(fw):
    with Emulator(fw["faults"]) as emu:
        e, _ = provoke(emu, b"I")
        assert f"{e.pc:04x}: Invalid Opcode" in e.detail


def test_hang_detected_by_heartbeat(fw):
    with Emulator(fw["faults"], heartbeat_ms=20) as emu:
        e, steps = provoke(emu, b"H")           # cli; for (;;): interrupts off, ticks stop
        assert e.kind == "hang" and "qh_tick_count stuck" in e.detail
        # detected between 20 ms and 25 ms (a quarter window late at most) after the last tick
        assert 20 * MS <= e.cycle - 10 * MS <= 25 * MS + STEP
        assert steps <= 4


def test_heartbeat_symbol_is_configurable(fw):
    # faults_nohb is the faults firmware with its counter renamed no_heartbeat
    with Emulator(fw["faults_nohb"], heartbeat_symbol="no_heartbeat", heartbeat_ms=20) as emu:
        e, _ = provoke(emu, b"H")
        assert e.kind == "hang" and "no_heartbeat stuck" in e.detail


def test_boot_gets_a_longer_window(fw):
    with Emulator(fw["faults"], heartbeat_ms=1, boot_ms=100) as emu:
        run_ms(emu, 200, step_ms=8)             # 1 ms window, yet booting is not a hang
        assert emu.stats()["heartbeat"] > 150


def test_heartbeat_off(fw):
    with Emulator(fw["faults"], heartbeat_ms=0) as emu:
        exchange(emu, 0, b"H", ms=200)
    with Emulator(fw["faults_nohb"]) as emu:    # no qh_tick_count symbol in the ELF
        assert emu.stats()["heartbeat"] is None
        exchange(emu, 0, b"H", ms=200)


def test_watchdog_reset_is_counted_and_the_firmware_reboots(fw):
    with Emulator(fw["faults"]) as emu:
        assert exchange(emu, 0, b"", ms=10) == b"boot\n"
        assert exchange(emu, 0, b"W", ms=60) == b"Wboot wdt\n"
        assert emu.resets == 1
        # after the reset the UART pump waits for the new XON, and nothing is lost
        assert exchange(emu, 0, b"still alive") == b"still alive"
        assert emu.stats()["uart"][0]["dropped"] == 0


def test_jump_to_zero_is_counted_as_a_reset(fw):
    with Emulator(fw["faults"]) as emu:
        assert exchange(emu, 0, b"", ms=10) == b"boot\n"
        assert exchange(emu, 0, b"Z", ms=60) == b"Zboot\n"
        assert emu.resets == 1


def test_raise_on_reset(fw):
    with Emulator(fw["faults"], raise_on_reset=True) as emu:
        e, _ = provoke(emu, b"W")
        assert e.kind == "reset" and e.detail == "watchdog reset"
        assert emu.resets == 1
        run_ms(emu, 20)                         # a reset fault is reported once; the run goes on
        assert emu.uart_read(0).endswith(b"boot wdt\n")
