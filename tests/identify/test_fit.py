"""Identification on synthetic logs: the hidden parameters come back within the tolerances
measured for each log (docs/identify.md), and what a log cannot determine is flagged."""

import pytest

from quadhil.identify import SEGMENT_S, fit, flightlog, replay
from ident_logs import HIDDEN


def run(path, names, kind=None, segment_s=SEGMENT_S):
    """Fit `names` from the defaults; the other hidden parameters are known (given)."""
    log = flightlog.load(path)
    rp = replay.Replay(log, log.input_kind(kind), segment_s)
    known = {k: v for k, v in HIDDEN.items() if k not in names}
    return fit.identify(rp, names, {**replay.defaults(), **known})


def errors(result, truth):
    return {e.name: abs(e.value / truth[e.name] - 1) for e in result.estimates}


def test_motor_pulses_of_a_sim_log_recover_drag_mass_inertia_and_tau(sim_log):
    names = ["kx", "ky", "kz", "cx", "cy", "mass", "iyy", "tau"]
    res = run(sim_log, names, "motors")
    tol = {"kx": 0.05, "ky": 0.05, "kz": 0.05, "cx": 0.05, "cy": 0.05, "mass": 0.01,
           "iyy": 0.05, "tau": 0.05}
    err = errors(res, {**HIDDEN, "tau": 0.05})
    assert all(err[n] < tol[n] for n in names), err
    assert all(e.identifiable for e in res.estimates), res.warnings
    assert res.rms_after.sum() < 0.5 * res.rms_before.sum()


def test_the_wrench_of_a_sim_log_recovers_every_body_parameter(sim_log):
    res = run(sim_log, list(HIDDEN), "wrench")
    err = errors(res, HIDDEN)
    assert max(err.values()) < 0.01, err


def test_a_motion_capture_log_with_noisy_states_recovers_drag_and_mass(mocap_log):
    names = ["kx", "ky", "kz", "mass", "cy"]
    # Noisy segment starts: longer segments average the noise out (docs/identify.md).
    res = run(mocap_log, names, segment_s=1.0)
    assert res.kind == "motors"
    err = errors(res, HIDDEN)
    tol = {"kx": 0.05, "ky": 0.05, "kz": 0.05, "mass": 0.01, "cy": 0.05}
    assert all(err[n] < tol[n] for n in names), err
    for e in res.estimates:          # the interval is finite and holds the estimate
        lo, hi = e.ci95
        assert lo < e.value < hi


def test_inertia_from_a_pure_z_step_is_flagged_not_returned(z_log):
    res = run(z_log, ["mass", "kz", "ixx", "izz"], "wrench")
    by = {e.name: e for e in res.estimates}
    assert not by["ixx"].identifiable and not by["izz"].identifiable
    assert any("ixx" in w for w in res.warnings)
    assert by["mass"].identifiable and by["kz"].identifiable
    assert abs(by["mass"].value / HIDDEN["mass"] - 1) < 0.01
    assert abs(by["kz"].value / HIDDEN["kz"] - 1) < 0.05


def test_mass_thrust_and_drag_from_pulses_alone_are_one_flat_direction(z_log):
    # Scaling mass, kt and kz together leaves every acceleration unchanged.
    res = run(z_log, ["mass", "kt", "kz"], "motors")
    assert not any(e.identifiable for e in res.estimates)
    assert res.flat and set(res.flat[0]["loadings"]) == {"mass", "kt", "kz"}


@pytest.mark.parametrize("name", ["Ixx", "KX", "tau"])
def test_parameter_names_are_taken_in_any_case(name):
    assert replay.canonical(name) in replay.PARAMS
