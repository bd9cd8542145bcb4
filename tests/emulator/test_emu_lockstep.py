"""Lockstep API: exact cycle targets, UART pump without loss, motor readout, statistics."""

import numpy as np
import pytest

from emu_helpers import MS, exchange, run_ms
from quadhil.emulator import Emulator, EmulatorError


# An instruction is never split: a target can be passed by the last instruction (<= 5 cycles)
# plus an interrupt entry it triggered (5 cycles on a 3-byte-PC core).
SLACK = 10


def test_run_to_lands_on_target(echo):
    for target in (1, 1000, 5 * MS + 3, 80 * MS, 80 * MS + 1):
        echo.run_to(target)
        # a sleeping core is fast-forwarded: only the boundary timer stops it at the target
        assert target <= echo.cycle <= target + SLACK
    echo.run_to(10)                      # the past: nothing happens
    assert echo.cycle >= 80 * MS


def test_steps_stay_on_the_grid(echo):
    for i in range(1, 200):
        echo.step(8 * MS)
        assert 0 <= echo.cycle - i * 8 * MS <= SLACK


def test_echo_on_two_uarts(echo):
    run_ms(echo, 5)
    assert exchange(echo, 0, b"hello, board") == b"hello, board"
    assert exchange(echo, 1, b"second port") == b"second port"
    assert echo.uart_read(0) == b""


def test_bytes_written_before_rx_is_enabled_are_kept(fw):
    with Emulator(fw["echo"]) as emu:
        emu.uart_write(0, b"early bird")     # cycle 0: the firmware has not set RXEN yet
        assert exchange(emu, 0, b"", ms=20) == b"early bird"


def test_burst_faster_than_the_uart_is_buffered_not_dropped(echo):
    data = bytes(range(32, 127)) * 60       # 5700 bytes, ~0.55 s of line time at 115200
    echo.uart_write(0, data)
    s = echo.stats()["uart"][0]
    assert s["queued"] > 5000
    run_ms(echo, 800, step_ms=8)
    assert echo.uart_read(0) == data
    s = echo.stats()["uart"][0]
    assert (s["in"], s["out"], s["queued"], s["dropped"]) == (len(data), len(data), 0, 0)
    assert s["xoff"] > 0                    # simavr's 64-byte buffer did fill and pause the pump


def test_motor_readout_follows_commands(echo):
    run_ms(echo, 5)
    np.testing.assert_array_equal(echo.motors_us(), [1000, 1100, 1200, 1300])
    for motor, us in ((1, 1500), (4, 1988), (3, 1000)):
        echo.uart_write(0, bytes([0xA5, motor, us & 0xFF, us >> 8]))
    run_ms(echo, 5)
    np.testing.assert_array_equal(echo.motors_us(), [1500, 1100, 1000, 1988])


def test_motor_order_follows_motor_outputs(fw):
    with Emulator(fw["echo"], motor_outputs=["3A", "3B", "3C", "4A"]) as emu:
        run_ms(emu, 5)
        np.testing.assert_array_equal(emu.motors_us(), [1100, 1300, 1000, 1200])


def test_motors_zero_before_the_timers_are_set_up(echo):
    np.testing.assert_array_equal(echo.motors_us(), np.zeros(4))


def test_step_with_input(echo):
    run_ms(echo, 5)
    mot = echo.step_with_input(5 * MS, 0, bytes([0xA5, 2, 0x20, 0x06]))    # 1568 us
    mot = echo.step_with_input(5 * MS, 0, b"")
    np.testing.assert_array_equal(mot, [1000, 1568, 1200, 1300])
    assert echo.uart_read(0) == bytes([0xA5, 2, 0x20, 0x06])
    mot[0] = -1                             # a copy: the next step does not overwrite it
    assert echo.step_with_input(MS, 0)[0] == 1000


def test_stats(echo):
    run_ms(echo, 96, step_ms=8)
    s = echo.stats()
    assert s["cycles"] == echo.cycle
    assert s["emulated_s"] == pytest.approx(0.096, abs=1e-6)
    assert 0.5 < s["sleep_fraction"] < 1        # the firmware idles between interrupts
    assert 90 <= s["heartbeat"] <= 96           # qh_tick_count at 1 kHz
    assert s["resets"] == 0 and s["wall_s"] > 0 and s["realtime_factor"] > 1
    assert len(s["uart"]) == 4


def test_bad_port(echo):
    with pytest.raises(EmulatorError, match="UART7"):
        echo.uart_write(7, b"x")
    with pytest.raises(EmulatorError, match="UART4"):
        echo.uart_read(4)


def test_closed_emulator_refuses_calls(fw):
    emu = Emulator(fw["echo"])
    emu.close()
    emu.close()
    with pytest.raises(EmulatorError, match="closed"):
        emu.step(MS)
    with pytest.raises(EmulatorError, match="closed"):
        emu.step_with_input(MS)


def test_default_motor_outputs_come_from_protocol_toml():
    from quadhil import protocol
    from quadhil.emulator import default_motor_outputs
    assert default_motor_outputs() == protocol.load().raw["board"]["motor_outputs"]
