"""The step record (metrics.step_response) on traces worked out by hand: the step command is the
row before the setpoint changes, the figures are kept at one precision, and a response still
swinging at the end is reported as oscillating however it sits in the band."""

import math

import numpy as np
import pytest

from quadhil.analysis import metrics

DT = 0.008
STEP = math.radians(15.0)


def pitch_step(response, seconds=7.0, lead=1.0):
    """Rows every DT from DT; the setpoint steps in the row after `lead` (the command went out
    at lead); response(tau) for tau >= 0 after the command."""
    t = np.round(np.arange(1, round(seconds / DT) + 1) * DT, 9)
    sp = np.where(t > lead + 1e-9, STEP, 0.0)
    tau = t - lead
    return t, np.where(tau > 0, response(np.clip(tau, 0, None)), 0.0), sp


def test_the_step_command_is_the_row_before_the_setpoint_changes():
    t, _, sp = pitch_step(lambda tau: STEP + 0 * tau)
    t_cmd, k = metrics.step_command(t, sp)
    assert t_cmd == pytest.approx(1.0) and t[k] == pytest.approx(1.008)


def test_a_first_order_step_hand_figures():
    tc = 0.2                    # settles within 1 deg of 15 deg after tc ln(15) = 0.5416 s
    rec = metrics.step_response(*pitch_step(lambda tau: STEP * (1 - np.exp(-tau / tc))), "pitch")
    assert rec["overshoot_pct"] == 0.0
    # the first row inside the band: tau > 0.5416, at t = 1.544 (rows every 8 ms)
    assert rec["settling_time_s"] == 0.544
    # 10 % at tau = 0.0211 (row 1.024), 90 % at tau = 0.4605 (row 1.464): 0.44 s
    assert rec["rise_time_s"] == 0.44
    assert rec["oscillating"] is False and rec["oscillation_rad"] < 1e-6
    assert rec["final_error_rad"] == round(-STEP * math.exp(-6.0 / tc), 6)


def test_a_swing_inside_the_band_is_oscillating_though_settled():
    swing = math.radians(0.5)   # +-0.5 deg at 2 Hz: inside the +-1 deg band, 1 deg p-p
    rec = metrics.step_response(*pitch_step(
        lambda tau: STEP * (1 - np.exp(-tau / 0.1)) + swing * np.sin(4 * math.pi * tau)
        * (tau > 0.5)), "pitch")
    assert rec["settling_time_s"] is not None
    assert rec["oscillating"] is True
    # about the trend: the straight line fitted through two whole periods tilts with the sine
    # (slope -A / (pi f T) for T = 1 s of it), which adds ~12 % to its peak-to-peak
    assert 2 * swing <= rec["oscillation_rad"] <= 1.15 * 2 * swing
    deg = math.degrees(rec["oscillation_rad"])
    assert metrics.settling_shown("pitch", rec) == \
        f"{rec['settling_time_s']:.3f} s, still oscillating {deg:.3f} deg p-p"


def test_a_slow_creep_to_the_goal_is_not_oscillating():
    # 1 deg still to go, closing at 0.5 deg/s: moves 0.5 deg in the last second, all trend
    rec = metrics.step_response(*pitch_step(
        lambda tau: STEP - math.radians(1.0) * np.exp(-tau / 2.0)), "pitch")
    assert rec["oscillating"] is False and rec["oscillation_rad"] < math.radians(0.01)


def test_the_threshold_is_two_percent_of_the_step():
    for amp, oscillating in ((0.008, False), (0.012, True)):      # half p-p, fraction of step
        rec = metrics.step_response(*pitch_step(
            lambda tau, amp=amp: STEP + amp * STEP * np.sin(2 * math.pi * 3 * tau)), "pitch")
        assert rec["oscillating"] is oscillating, amp
