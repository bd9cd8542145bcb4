"""Acceptance of the emulated closed loop (lockstep, default parameters): the flight firmware's
ELF under the emulator, the virtual load cell and the dynamics, flown through the paper's
scenarios."""

import math
import time

import numpy as np
import pytest

from quadhil.analysis import metrics
from quadhil import scenario
from quadhil.cli import main as cli_main
from quadhil.loop.lockstep import LockstepRun


def fly(elf, tmp_path, sc):
    log = tmp_path / f"{sc.name}.csv"
    result = LockstepRun(elf, sc, log).run()
    return result, log


def trace(log, col):
    return metrics.load_trace(log, value_col=col)


def settled_after(t, y, target, tol, t_from):
    """True when |y - target| <= tol for every sample at or after t_from."""
    sel = t >= t_from
    assert sel.any()
    return float(np.max(np.abs(y[sel] - target)))


def test_hover_holds_position_within_5cm_for_10s(elf, tmp_path):
    _, log = fly(elf, tmp_path, scenario.hover(10.0))
    for col in ("x_m", "y_m", "z_m"):
        t, y = trace(log, col)
        assert t[-1] >= 9.99
        assert np.max(np.abs(y)) <= 0.05, f"{col} strayed {np.max(np.abs(y)):.3f} m"


@pytest.mark.parametrize("axis, col, by, tol", [
    ("pitch", "pitch_rad", 3.0, math.radians(1.0)),
    ("yaw", "yaw_rad", 5.0, math.radians(2.0)),
    ("z", "z_m", 10.0, 0.05),
    ("x", "x_m", 10.0, 0.05),
])
def test_step_settles_within_tolerance(elf, tmp_path, axis, col, by, tol):
    sc = scenario.step(axis)
    lead = sc.schedule[1][0]
    target = -sc.step_size if axis == "z" else sc.step_size
    _, log = fly(elf, tmp_path, sc)
    t, y = trace(log, col)
    worst = settled_after(t, y, target, tol, lead + by)
    assert worst <= tol, f"{axis}: {worst:.4f} off target {by} s after the step (tol {tol:.4f})"
    # and it actually moved there, not a trace of a vehicle that never left
    assert abs(y[-1] - target) <= tol


def test_hil_stream_cut_drops_motors_to_minimum_within_150ms(elf, tmp_path):
    cut = 2.0
    sc = scenario.hover(3.0, disturbances=scenario.Disturbances(hil_cut=cut))
    _, log = fly(elf, tmp_path, sc)
    t, _ = trace(log, "x_m")
    motors = np.column_stack([trace(log, f"m{i}_us")[1] for i in range(1, 5)])
    assert np.all(motors[t < cut] > 1000.0), "motors should spin while the stream is alive"
    at_min = np.all(motors <= 1000.0 + 1.0, axis=1) & (t >= cut)
    first = t[np.argmax(at_min)]
    assert at_min.any() and first - cut <= 0.150, f"motors at minimum {first - cut:.3f} s after cut"
    assert np.all(at_min[t >= first]), "motors must stay at minimum (disarmed)"


def test_two_runs_give_byte_identical_logs(elf, tmp_path):
    sc = scenario.step("pitch", window=2.0,
                       disturbances=scenario.Disturbances(gust_std=0.3, loadcell_noise=0.05,
                                                          jitter=0.001, drop=0.05), seed=7)
    a = LockstepRun(elf, sc, tmp_path / "a.csv").run()
    b = LockstepRun(elf, sc, tmp_path / "b.csv").run()
    assert a.log.read_bytes() == b.log.read_bytes()
    assert len(a.log.read_bytes()) > 10_000


@pytest.mark.parametrize("target", ["/dev/ttyNOPE", "socket://127.0.0.1:9"])
def test_bad_target_gives_clear_error_within_3s(target, capsys):
    t0 = time.monotonic()
    code = cli_main(["pid", "get", "--target", target])
    assert time.monotonic() - t0 < 3.0
    assert code == 3
    assert target.split("//")[-1] in capsys.readouterr().err


def test_wrong_device_gives_clear_error_within_3s(capsys):
    # loop:// echoes requests back: a device that is not a MultiWii board.
    t0 = time.monotonic()
    code = cli_main(["pid", "get", "--target", "loop://", "--timeout", "0.3"])
    assert time.monotonic() - t0 < 3.0
    assert code == 3
    assert "no reply" in capsys.readouterr().err
