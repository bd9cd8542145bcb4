"""Step-response metrics against cases worked out by hand, and load_trace's CSV errors."""

import math

import numpy as np
import pytest

from quadhil.analysis import metrics
from quadhil.analysis.metrics import Comparison
from quadhil.analysis.sweep_table import sweep_table


def second_order_step(t, zeta=0.5, wn=2 * math.pi):
    """Unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2), 0 for t < 0."""
    t = np.asarray(t, dtype=float)
    wd = wn * math.sqrt(1 - zeta ** 2)
    y = 1 - np.exp(-zeta * wn * t) / math.sqrt(1 - zeta ** 2) * np.sin(wd * t + math.acos(zeta))
    return np.where(t < 0, 0.0, y)


def write(tmp_path, text, name="trace.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


# --- RMSE and Pearson R ---------------------------------------------------------------------

def test_rmse_hand_cases():
    assert metrics.rmse([0, 0, 0, 0], [1, -1, 1, -1]) == 1.0
    assert metrics.rmse([0, 0], [3, 4]) == pytest.approx(math.sqrt(12.5))  # (9 + 16) / 2


def test_rmse_of_constant_offset_is_the_offset():
    a = np.sin(np.linspace(0, 10, 500))
    assert metrics.rmse(a, a + 0.3) == pytest.approx(0.3)


def test_rmse_rejects_unequal_lengths():
    with pytest.raises(ValueError, match="equal shapes"):
        metrics.rmse([1, 2], [1, 2, 3])


def test_pearson_r_hand_cases():
    a = np.array([1.0, 2.0, 3.0])
    # Deviations (-1, 0, 1) and (-1, 1, 0): sum of products 1, norms sqrt(2) each -> 1/2.
    assert metrics.pearson_r(a, [1, 3, 2]) == pytest.approx(0.5)
    assert metrics.pearson_r(a, 3 * a + 2) == pytest.approx(1.0)
    assert metrics.pearson_r(a, -a) == pytest.approx(-1.0)


def test_pearson_r_of_constant_trace_is_an_error():
    with pytest.raises(ValueError, match="constant"):
        metrics.pearson_r([1, 2, 3], [5, 5, 5])


# --- overshoot ------------------------------------------------------------------------------

def test_overshoot_hand_cases():
    assert metrics.overshoot([0, 0.5, 1.2, 0.9, 1.0], 0, 1) == pytest.approx(20.0)
    # Negative step 2 -> 1: the peak 0.7 is 0.3 beyond the target, 30 % of |step| = 1.
    assert metrics.overshoot([2, 1.5, 0.7, 1.1], 2, 1) == pytest.approx(30.0)


def test_first_order_step_has_no_overshoot():
    t = np.linspace(0, 5, 501)
    assert metrics.overshoot(1 - np.exp(-t / 0.3), 0, 1) == 0.0


def test_second_order_overshoot_matches_closed_form():
    zeta = 0.5
    t = np.arange(0, 5, 1e-4)
    expected = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))  # 16.303 %
    assert expected == pytest.approx(16.303, abs=1e-3)
    y = second_order_step(t, zeta)
    assert metrics.overshoot(y, 0, 1) == pytest.approx(expected, abs=1e-3)
    # The same response as a step from 0.2 down to -0.5 rad.
    assert metrics.overshoot(0.2 - 0.7 * y, 0.2, -0.5) == pytest.approx(expected, abs=1e-3)


def test_overshoot_needs_a_step():
    with pytest.raises(ValueError, match="target != start"):
        metrics.overshoot([1, 1], 1, 1)


# --- median power frequency -----------------------------------------------------------------

def test_median_power_frequency_of_a_sinusoid_is_its_frequency():
    t = np.arange(500) / 100.0  # 5 s at 100 Hz: bins every 0.2 Hz, 2 Hz is bin 10
    assert metrics.median_power_frequency(np.sin(2 * math.pi * 2 * t), 100) == 2.0
    # The mean is removed first, so an offset does not pull f_med to 0 Hz.
    assert metrics.median_power_frequency(5 + np.sin(2 * math.pi * 2 * t), 100) == 2.0


def test_median_power_frequency_splits_power_in_halves():
    t = np.arange(500) / 100.0
    # Powers 1 : 4 at 1 Hz and 3 Hz: the cumulative area passes one half at 3 Hz.
    y = np.sin(2 * math.pi * 1 * t) + 2 * np.sin(2 * math.pi * 3 * t)
    assert metrics.median_power_frequency(y, 100) == 3.0
    assert metrics.median_power_frequency(2 * np.sin(2 * math.pi * 1 * t)
                                          + np.sin(2 * math.pi * 3 * t), 100) == 1.0


def test_median_power_frequency_of_constant_is_an_error():
    with pytest.raises(ValueError, match="constant"):
        metrics.median_power_frequency(np.ones(100), 100)


# --- onset, window, resample ----------------------------------------------------------------

def test_resample_of_a_ramp_is_exact():
    t = np.array([0.0, 0.013, 0.05, 0.071, 0.1])
    tr, yr = metrics.resample(t, 2 * t + 1, 100)
    assert tr == pytest.approx(np.arange(11) / 100)
    assert yr == pytest.approx(2 * tr + 1)


def test_resample_counts_time_from_the_first_sample():
    tr, yr = metrics.resample([3.0, 3.5], [0.0, 1.0], 10)
    assert tr == pytest.approx(np.arange(6) / 10)
    assert yr == pytest.approx([0, 0.2, 0.4, 0.6, 0.8, 1.0])


def test_onset_of_a_delayed_first_order_step():
    t = np.arange(301) / 100.0
    y = np.where(t < 1.0, 0.0, 1 - np.exp(-(t - 1.0) / 0.2))
    # 2 % of the step is crossed 0.2 * ln(1/0.98) = 4 ms after 1.00 s: first sample 1.01 s
    # (y = 1 - exp(-0.05) = 0.049); the same with the step size given and with its default.
    assert metrics.motion_onset(t, y, step=1.0) == pytest.approx(1.01)
    assert metrics.motion_onset(t, y) == pytest.approx(1.01)
    # An absolute threshold of 0.2: 1 - exp(-(t - 1)/0.2) > 0.2 after 44.6 ms -> 1.05 s.
    assert metrics.motion_onset(t, y, threshold=0.2) == pytest.approx(1.05)


def test_onset_counts_only_motion_in_the_step_direction():
    t = np.arange(301) / 100.0
    y = np.where(t < 1.0, 0.0, 1 - np.exp(-(t - 1.0) / 0.2))
    y[50] = -0.1  # a 0.1 dip the wrong way at 0.5 s
    assert metrics.motion_onset(t, y, step=1.0) == pytest.approx(1.01)
    assert metrics.motion_onset(t, -y, step=-1.0) == pytest.approx(1.01)
    assert metrics.motion_onset(t, y) == pytest.approx(0.5)


def test_onset_after_the_command_ignores_a_wander_before_it():
    t = np.arange(301) / 100.0
    y = np.where(t < 1.0, 0.0, 1 - np.exp(-(t - 1.0) / 0.2))
    y = y + np.where(t < 1.0, 0.05 * t, 0.05)   # a hold drifting 5 % of the step by the command
    assert metrics.motion_onset(t, y, step=1.0) < 1.0             # the drift trips y[0]'s 2 %
    # from the command on, motion counts from the 0.05 the trace holds there
    assert metrics.motion_onset(t, y, step=1.0, commanded_at=1.0) == pytest.approx(1.01)
    with pytest.raises(ValueError, match="ends at 3 s, before the step command at 4 s"):
        metrics.motion_onset(t, y, step=1.0, commanded_at=4.0)


def test_compare_from_the_command_aligns_runs_of_one_schedule():
    t = np.arange(1000) / 100.0
    a = (t, second_order_step(t - 1.0) + np.where(t < 1.0, 0.04 * t, 0.04))  # wanders, then steps
    b = (t, second_order_step(t - 1.0))
    wandered = metrics.compare(a, b, "pitch", target=1.0)
    c = metrics.compare(a, b, "pitch", target=1.0, commanded_at=1.0)
    assert wandered.onset_a_s < 1.0 and wandered.r < c.r
    assert c.onset_a_s == c.onset_b_s and 1.0 < c.onset_a_s < 1.1
    assert c.rmse == pytest.approx(0.04, abs=1e-3)       # a's step sits 0.04 higher
    # each overshoot from its own value at the command: a's step is 0.96 to the target 1.0
    assert c.overshoot_b_pct == pytest.approx(16.3, abs=0.05)
    assert c.overshoot_a_pct == pytest.approx((1.04 + 0.163 - 1.0) / 0.96 * 100, abs=0.1)


def test_onset_of_a_still_trace_is_an_error():
    with pytest.raises(ValueError, match="never moves"):
        metrics.motion_onset([0, 1, 2], [3, 3, 3])


def test_window_keeps_length_from_start():
    t = np.arange(1001) / 100.0
    tw, yw = metrics.window(t, t, 2.0, metrics.WINDOW_S["pitch"])
    assert (tw[0], tw[-1], len(tw)) == (0.0, pytest.approx(4.99), 500)
    assert yw[0] == pytest.approx(2.0)


def test_window_lengths_follow_the_design():
    assert metrics.WINDOW_S == {"yaw": 5.0, "pitch": 5.0, "roll": 5.0, "z": 14.0, "x": 10.0,
                                "y": 10.0}


# --- compare and sweep_table ----------------------------------------------------------------

def test_compare_aligns_traces_by_onset():
    t = np.arange(1000) / 100.0
    a = (t, second_order_step(t - 0.5))
    b = (t, second_order_step(t - 1.3))  # the same response, 0.8 s later
    c = metrics.compare(a, b, "pitch", target=1.0)
    assert (c.onset_b_s - c.onset_a_s) == pytest.approx(0.8)
    assert c.duration_s == pytest.approx(5.0)
    assert c.rmse == pytest.approx(0.0, abs=1e-12)
    assert c.r == pytest.approx(1.0)
    assert c.overshoot_a_pct == pytest.approx(16.3, abs=0.05)
    assert c.overshoot_b_pct == pytest.approx(c.overshoot_a_pct)
    assert c.fmed_a_hz == c.fmed_b_hz


def test_compare_resamples_different_rates():
    ta = np.arange(1000) / 100.0
    tb = np.arange(1250) / 125.0
    c = metrics.compare((ta, second_order_step(ta - 0.5)), (tb, second_order_step(tb - 2.0)),
                        "yaw", target=1.0)
    # Onsets land on different sample grids (10 ms vs 8 ms), so the traces are up to 8 ms
    # apart; at the peak slope of ~3.6 /s that bounds the error by ~0.03.
    assert c.rmse < 0.02
    assert c.r > 0.999


def test_compare_without_target_has_no_overshoot():
    t = np.arange(1000) / 100.0
    c = metrics.compare((t, second_order_step(t - 0.5)), (t, 2 * second_order_step(t - 0.5)),
                        "pitch")
    assert c.overshoot_a_pct is None and c.overshoot_b_pct is None
    assert c.r == pytest.approx(1.0)
    assert c.to_row()["unit"] == "rad"


def test_compare_rejects_unknown_axis():
    t = np.arange(10.0)
    with pytest.raises(ValueError, match="unknown axis 'pich'"):
        metrics.compare((t, t), (t, t), "pich")


def comparison(axis, rmse, r=0.9, oa=5.0):
    return Comparison(axis=axis, onset_a_s=0.0, onset_b_s=0.0, duration_s=5.0, rmse=rmse,
                      r=r, overshoot_a_pct=oa, overshoot_b_pct=23.86, fmed_a_hz=1.6,
                      fmed_b_hz=1.8)


def test_sweep_table_text_marks_lowest_rmse_in_degrees():
    rows = [("HIL Sim #1", 0.10, comparison("pitch", math.radians(3.17))),
            ("HIL Sim #2", 0.165, comparison("pitch", math.radians(1.96), r=0.84))]
    lines = sweep_table(rows).splitlines()
    assert lines[0].split() == ["Trial", "Coefficient", "RMSE", "(deg)", "R", "O", "(%)",
                                "f_med", "(Hz)"]
    assert lines[2].split() == ["HIL", "Sim", "#1", "0.1", "3.17", "0.90", "5.00", "1.60"]
    assert lines[3].split() == ["HIL", "Sim", "#2", "*", "0.165", "1.96", "0.84", "5.00", "1.60"]
    assert lines[4].split() == ["Experimental", "-", "-", "-", "23.86", "1.80"]
    assert lines[-1] == "* lowest RMSE"
    assert len({len(line) for line in lines[:5]}) == 1  # aligned columns


def test_sweep_table_markdown_in_metres():
    rows = [("kz", 0.10, comparison("z", 0.07, oa=None)),
            ("kz", 0.20, comparison("z", 0.14))]
    md = sweep_table(rows, markdown=True).splitlines()
    assert md[0] == "| Trial | Coefficient | RMSE (m) | R | O (%) | f_med (Hz) |"
    assert md[1] == "| --- | --- | --- | --- | --- | --- |"
    assert md[2] == "| **kz** | **0.1** | **0.07** | **0.90** | **-** | **1.60** |"
    assert md[3] == "| kz | 0.2 | 0.14 | 0.90 | 5.00 | 1.60 |"
    assert md[-1] == "Bold: lowest RMSE."


def test_sweep_table_rejects_mixed_axes():
    with pytest.raises(ValueError, match="mix axes"):
        sweep_table([("a", 1, comparison("z", 1)), ("b", 2, comparison("x", 1))])


# --- load_trace -----------------------------------------------------------------------------

def test_load_trace_defaults_and_named_columns(tmp_path):
    p = write(tmp_path, "t_s,x_m,pitch_rad,fw_flags\n0,1,0.1,\n0.01,2,0.2,3\n0.02,3,0.3,\n")
    t, y = metrics.load_trace(p)
    assert list(t) == [0, 0.01, 0.02] and list(y) == [1, 2, 3]
    assert list(metrics.load_trace(p, axis="pitch")[1]) == [0.1, 0.2, 0.3]
    # Blank cells of a sparse column are skipped rather than errors.
    with pytest.raises(ValueError, match="1 rows with a value"):
        metrics.load_trace(p, value_col="fw_flags")


def test_load_trace_of_user_csv(tmp_path):
    p = write(tmp_path, "frame,Time,yaw\n1,0.0,0.5\n2,0.5,0.25\n")
    t, y = metrics.load_trace(p, axis="yaw")  # no yaw_rad column: first non-time column
    assert list(t) == [0.0, 0.5] and list(y) == [1, 2]
    assert list(metrics.load_trace(p, value_col="yaw")[1]) == [0.5, 0.25]
    assert list(metrics.load_trace(p, time_col="frame", value_col="Time")[0]) == [1, 2]


@pytest.mark.parametrize("text, kwargs, message", [
    ("", {}, "line 1: empty file"),
    ("t_s,x_m\n0,1\n0.1,oops\n", {}, "line 3: column 'x_m': 'oops' is not a finite number"),
    ("t_s,x_m\n0,1\n0.1,nan\n", {}, "line 3: column 'x_m': 'nan' is not a finite number"),
    ("t_s,x_m\n0,1\n0.1\n", {}, "line 3: column 'x_m': missing cell"),
    ("t_s,x_m\n0,1\n0.1,2\n", {"value_col": "z_m"}, "line 1: no column 'z_m'"),
    ("a,b\n0,1\n1,2\n", {}, "line 1: no time column"),
    ("t_s,x_m\n0,1\n0.2,2\n\n0.2,3\n", {}, "line 5: column 't_s': time 0.2 does not increase"),
    ("t_s,x_m\n0,1\n", {}, "line 2: column 'x_m': 1 rows with a value, need at least 2"),
    ("t_s\n0\n1\n", {}, "only the time column"),
])
def test_load_trace_errors_name_file_line_and_column(tmp_path, text, kwargs, message):
    p = write(tmp_path, text, "bad run.csv")
    with pytest.raises(ValueError) as e:
        metrics.load_trace(p, **kwargs)
    assert str(e.value).startswith(str(p) + ": ")
    assert message in str(e.value)
