"""Flight-performance tests for a quadhil firmware: copy this file into your project's tests.

The fixtures and assert_flight come from the pytest plugin that installing quadhil registers;
the firmware is the built ELF (`quadhil build`). Limits are maxima in SI units (s, rad, m)."""

from quadhil import scenario
from quadhil.pytest_plugin import assert_flight


def test_pitch_step_meets_its_spec(closed_loop):
    # on the single-axis stand, the default pitch rig: at most the 15 % overshoot of the paper's
    # HIL pitch trials (flown: 13.7 %, settled in 2.2 s, rise 0.18 s, 0.10 deg off at the end)
    flight = closed_loop(scenario.step("pitch"))
    assert_flight(flight, overshoot_pct=15.0, settling_time_s=2.5, rise_time_s=0.25,
                  final_error=0.003)


def test_altitude_step_meets_its_spec(closed_loop):
    assert_flight(closed_loop(scenario.step("z")), overshoot_pct=5.0, settling_time_s=2.0)


def test_gains_saved_on_the_board_are_flown(emulated_board, closed_loop):
    kp = emulated_board.gains()["pitch"]["kp"]
    emulated_board.set_gains("pitch", kp=kp / 2)
    emulated_board.save()
    soft = closed_loop(scenario.step("pitch"), board=emulated_board)
    stiff = closed_loop(scenario.step("pitch"))
    assert soft.metrics().rise_time_s > stiff.metrics().rise_time_s
