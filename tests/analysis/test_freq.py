"""The frequency-response estimator against a closed form: a plant 1 / (J s^2 + b s) under a PID
whose derivative acts on the measured rate, behind a delay, probed at its measurement exactly as
quadhil freq probes the board (scenario.Probe: the chirp on the angle and its derivative on the
rate). L(s) = (kp + ki / s + kd s) / (J s^2 + b s) e^(-s tau) is known, so are its margins:
the estimate lands within 1 dB and 3 deg of them."""

import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq

from quadhil.analysis import freq
from quadhil.scenario import Probe

J, B = 0.02, 0.02                   # kg m^2, N m s
KP, KI, KD = 1.2, 0.8, 0.12         # N m / rad, N m / (rad s), N m / (rad / s)
DT, DELAY = 0.001, 20               # 1 kHz; the controller's output acts 20 steps late
TAU = (DELAY + 0.5) * DT            # and held for a step: half a step more on average


def loop_gain(w):
    s = 1j * w
    return (KP + KI / s + KD * s) / (J * s * s + B * s) * np.exp(-s * TAU)


def closed_form_margins():
    mag = lambda w: abs(loop_gain(w)) - 1.0                                    # noqa: E731
    wc = brentq(mag, 1.0, 200.0)
    # phase: the PID and plant's own, minus the delay's, unwrapped by construction
    phase = lambda w: (np.angle((KP + KI / (1j * w) + KD * 1j * w) /           # noqa: E731
                                (J * (1j * w) ** 2 + B * 1j * w)) - w * TAU)
    wp = brentq(lambda w: phase(w) + math.pi, wc, 2000.0)
    return (wc / (2 * math.pi), 180.0 + math.degrees(phase(wc)), wp / (2 * math.pi),
            -20 * math.log10(abs(loop_gain(wp))))


def simulate(probe: Probe, seconds: float):
    """The loop at DT: the plant exact over each held step (matrix exponential), the PID on the
    probed angle and rate with a trapezoidal integral. Returns (t, angle, probe)."""
    a = np.array([[0.0, 1.0], [0.0, -B / J]])
    m = expm(np.block([[a, np.array([[0.0], [1.0 / J]])], [np.zeros((1, 3))]]) * DT)
    ad, bd = m[:2, :2], m[:2, 2]
    x = np.zeros(2)
    integ, e_prev = 0.0, 0.0
    queue = [0.0] * DELAY
    k = round(seconds / DT)
    t = np.arange(k) * DT
    n, dn = probe.value(t)
    angle = np.empty(k)
    for i in range(k):
        angle[i] = x[0]
        e = -(x[0] + n[i])
        integ += 0.5 * (e + e_prev) * DT
        e_prev = e
        queue.append(KP * e + KI * integ - KD * (x[1] + dn[i]))
        x = ad @ x + bd * queue.pop(0)
    return t, angle, n


@pytest.fixture(scope="module")
def estimated():
    probe = Probe("pitch", amplitude=0.01, f0=0.2, f1=40.0, start=0.0, duration=120.0)
    t, y, n = simulate(probe, 120.0)
    return freq.probe_responses(t, y, n, 1.0 / DT)


def test_margins_within_1_db_and_3_deg_of_the_closed_form(estimated):
    loop, sens, _ = estimated
    fc, pm, fp, gm = closed_form_margins()
    m = freq.margins(loop)
    assert m.crossover_hz == pytest.approx(fc, rel=0.03)
    assert m.phase_margin_deg == pytest.approx(pm, abs=3.0)
    assert m.phase_crossover_hz == pytest.approx(fp, rel=0.03)
    assert m.gain_margin_db == pytest.approx(gm, abs=1.0)
    assert min(loop.coherence[loop.trusted]) >= freq.COHERENCE


def test_the_loop_and_sensitivity_follow_the_closed_form_across_the_band(estimated):
    loop, sens, comp = estimated
    ok = loop.trusted & (loop.f > 0.3) & (loop.f < 30)
    want = loop_gain(2 * math.pi * loop.f[ok])
    assert np.max(np.abs(20 * np.log10(np.abs(loop.h[ok]) / np.abs(want)))) < 1.0
    assert np.max(np.abs(np.degrees(np.angle(loop.h[ok] / want)))) < 3.0
    s_want = 1 / (1 + want)
    peak, _ = freq.sensitivity_peak(sens)
    assert peak == pytest.approx(20 * math.log10(np.max(np.abs(s_want))), abs=1.0)
    # S + T = 1 from the same run
    np.testing.assert_allclose((sens.h + comp.h)[ok], 1.0, atol=0.02)


def test_bandwidth_is_the_minus_3_db_point():
    f = np.geomspace(0.1, 50, 400)
    wn = 2 * math.pi * 2.0                          # first order at 2 Hz: -3 dB at 2 Hz
    r = freq.Response(f, 1 / (1 + 1j * 2 * math.pi * f / wn), np.ones_like(f))
    assert freq.bandwidth(r) == pytest.approx(2.0, rel=0.01)
