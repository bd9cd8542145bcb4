"""Altitude hold on the board's own barometer: in the onboard configuration (attitude from the
MPU-6050, altitude and climb rate from the MS5611 fused with the accelerometer, nothing
telemetered) the paper's z step is flown on the z rig and compared with the HIL configuration.
Measured over seeds 0..3 (the barometer's 1.2 Pa noise seeded): within 3.2..5.7 cm of 1.25 m
from 10 s after the step (RMS 2.0..3.9 cm), final error -0.025..+0.014 m (HIL -0.013 m),
overshoot 2.9..5.0 % (HIL 1.4 %), 10-90 % rise 0.74..0.90 s (HIL 0.80 s); against the HIL
trace from the step command on, RMSE 0.017..0.031 m, R 0.995..0.998. `quadhil step z --source
hil,onboard` prints the paper pipeline's onset-aligned comparison, each onset searched from the
step command on (measured from y[0], the onboard hold's wander before the step tripped its
2.5 cm threshold before the command in seeds 1 and 2: RMSE up to 0.093 m, R 0.962): RMSE
0.017..0.031 m, R 0.994..0.997. A board without a barometer boots, flies attitude mode on the
hover collective and reports no BARO sensor."""

import json

import numpy as np
import pytest

from quadhil import protocol, scenario
from quadhil.analysis import metrics
from quadhil.cli import main as cli_main
from quadhil.loop.lockstep import LockstepRun

P = protocol.load()
HOVER_US = P.raw["controller"]["hover_us"]
BARO_CONVERSIONS_PER_S = 100        # one per 10 ms tick slot (8 pressures, 1 temperature)


def fly(elf, tmp_path, source, seed, **kw):
    sc = scenario.step("z", seed=seed)
    log = tmp_path / f"{source}-{seed}.csv"
    result = LockstepRun(elf, sc, log, source=source, **kw).run()
    return sc, result, metrics.load_trace(log, value_col="z_m")


@pytest.fixture(scope="module")
def hil_trace(elf, tmp_path_factory):
    return fly(elf, tmp_path_factory.mktemp("hil"), "hil", 0)[2]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_onboard_z_step_holds_on_the_barometer(elf, tmp_path, hil_trace, seed):
    sc, result, (t, y) = fly(elf, tmp_path, "onboard", seed)
    lead, target = sc.schedule[1][0], -sc.step_size
    assert result.emulator["ms5611_conversions"] >= 0.9 * BARO_CONVERSIONS_PER_S * sc.duration
    rx = ("rx_bad_crc", "rx_bad_size", "rx_bad_value", "rx_timeout")
    assert {k: result.telemetry[k] for k in rx} == dict.fromkeys(rx, 0)    # set-up lost nothing
    held = t >= lead + 10.0
    assert held.any()
    worst = np.max(np.abs(y[held] - target))
    assert worst <= 0.10, f"{worst:.3f} m off 1.25 m after 10 s"
    hil_t, hil_y = hil_trace
    ht = metrics.rise_time(hil_t, hil_y, 0.0, target, lead)
    rise = metrics.rise_time(t, y, 0.0, target, lead)
    assert rise is not None and abs(rise - ht) <= 0.2, (rise, ht)
    assert metrics.overshoot(y[t >= lead], 0.0, target) <= 10.0
    grid = np.arange(lead, sc.duration, 0.01)
    a, b = np.interp(grid, hil_t, hil_y), np.interp(grid, t, y)
    rmse, r = metrics.rmse(a, b), metrics.pearson_r(a, b)
    assert rmse <= 0.05 and r >= 0.98, (rmse, r)


def test_without_a_barometer_onboard_flies_attitude_on_the_hover_collective(elf, tmp_path):
    sc, result, (t, y) = fly(elf, tmp_path, "onboard", 0, with_baro=False)
    assert result.emulator["ms5611_conversions"] == 0
    assert result.telemetry["uz"] == HOVER_US            # no altitude loop: the feed-forward
    assert abs(result.telemetry["roll"]) < 200 and abs(result.telemetry["pitch"]) < 200
    assert np.max(np.abs(y - (-sc.step_size))) > 0.5       # the step is not flown


def test_the_cli_compares_the_onboard_z_step_from_the_step_command(elf, tmp_path, capsys):
    """Seed 2's hold wanders past 2 % of the step before it is commanded (found from y[0], its
    onset is 0.78 s, before the 1 s command): the onsets are still the step's."""
    assert cli_main(["step", "z", "--source", "hil,onboard", "--seed", "2", "--factory",
                     "--elf", str(elf), "--out", str(tmp_path), "--no-plot", "--json"]) == 0
    c = json.loads(capsys.readouterr().out)["comparison"]["onboard_vs_hil"]
    lead = scenario.step("z").step_time
    assert lead < c["onset_a_s"] < lead + 0.3 and lead < c["onset_b_s"] < lead + 0.3, c
    assert c["r"] >= 0.98 and c["rmse"] <= 0.05, c
