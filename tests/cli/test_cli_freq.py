"""`quadhil freq` on the firmware's pitch loop: the figures, the Bode plot and the JSON, and
what linearity demands: with every pitch gain doubled the loop gain is 6.02 dB higher at every
frequency, so the gain margin falls by that and the phase crossover stays; bad chirps exit 2.
The estimator itself is checked against a closed form in tests/analysis/test_freq.py."""

import json

import numpy as np
import pytest

from quadhil.board import gain_file
from quadhil.board.gains import default_gains
from quadhil.cli import main

DOUBLE_DB = 20 * np.log10(2.0)


def freq(capsys, out, *argv):
    assert main(["freq", "--loop", "pitch", "--out", str(out), "--json", *argv]) == 0
    return json.loads(capsys.readouterr().out)


def test_the_pitch_loop_margins_and_twice_the_gains(tmp_path, capsys):
    g = freq(capsys, tmp_path / "factory", "--factory")
    lo, hi = g["trusted_hz"]
    assert lo < g["crossover_hz"] < hi and lo < g["bandwidth_hz"] < hi
    assert 20 < g["phase_margin_deg"] < 60 and g["gain_margin_db"] > 6
    assert g["sensitivity_peak_db"] > 0
    doc = json.loads((tmp_path / "factory" / "freq.json").read_text())
    assert doc["figures"] == g and set(doc["responses"]) == {
        "setpoint to state T_r", "loop gain L", "sensitivity S"}
    r = doc["responses"]["loop gain L"]
    assert len(r["f_hz"]) == len(r["magnitude_db"]) == len(r["phase_deg"]) == \
        len(r["coherence"])
    assert (tmp_path / "factory" / "bode.png").stat().st_size > 20_000

    gains = default_gains()
    gains["pitch"] = {k: v * (2 if k in ("kp", "ki", "kd") else 1)
                      for k, v in gains["pitch"].items()}
    stiff = gain_file.write(tmp_path / "x2.json", gains)
    g2 = freq(capsys, tmp_path / "x2", "--gains", str(stiff), "--no-plot")
    assert g2["gain_margin_db"] == pytest.approx(g["gain_margin_db"] - DOUBLE_DB, abs=0.5)
    assert g2["phase_crossover_hz"] == pytest.approx(g["phase_crossover_hz"], rel=0.02)
    assert g2["phase_margin_deg"] < g["phase_margin_deg"]
    r2 = json.loads((tmp_path / "x2" / "freq.json").read_text())["responses"]["loop gain L"]
    ok = (np.array(r["coherence"]) >= 0.8) & (np.array(r2["coherence"]) >= 0.8)
    ratio = np.array(r2["magnitude_db"])[ok] - np.array(r["magnitude_db"])[ok]
    assert np.median(ratio) == pytest.approx(DOUBLE_DB, abs=0.3)


@pytest.mark.parametrize("argv, says", [
    (["--f0", "2", "--f1", "1"], "0 < f0 < f1"),
    (["--f1", "40"], "a quarter of the HIL rate"),
    (["--f0", "0.05", "--duration", "60"], "too short"),
])
def test_a_chirp_that_cannot_be_resolved_exits_2(capsys, argv, says):
    assert main(["freq", "--loop", "pitch", *argv]) == 2
    assert says in capsys.readouterr().err


def test_tune_judges_the_margins_of_its_result(tmp_path, capsys):
    """A budget-2 tuning from the factory pitch gains: their phase margin (~35 deg) and gain
    margin (~26 dB) are the start's; each margin of the result is met exactly when it reaches
    its limit, and a gain margin of 40 dB, which neither reaches, is NOT MET: exit 1."""
    code = main(["tune", "--axis", "pitch", "--factory", "--no-write", "--budget", "2", "-q",
                 "--min-phase-margin", "30", "--min-gain-margin", "40",
                 "--out", str(tmp_path / "t")])
    out = capsys.readouterr().out
    assert code == 1, out
    doc = json.loads((tmp_path / "t" / "tune.json").read_text())
    rows = {c["figure"]: c for c in doc["constraints"]}
    assert rows["phase_margin_deg"]["start"] > 30 and rows["gain_margin_db"]["start"] < 40
    for c in rows.values():
        assert c["met"] == (c["tuned"] >= c["limit"])
        line = next(ln for ln in out.splitlines()
                    if ln.startswith(f"constraint pitch loop: {c['figure']} >= "))
        assert line.endswith(", met" if c["met"] else ", NOT MET"), line
    assert not rows["gain_margin_db"]["met"] and "result: NOT MET" in out
    assert (tmp_path / "t" / "freq-pitch-tuned" / "bode.png").exists()


def test_a_margin_limit_steers_the_search(tmp_path, capsys):
    """Tightening the factory pitch step to 12 % overshoot, budget 12: alone, the search buys it
    with kp (~1500) and leaves a phase margin under 30 deg; with --min-phase-margin 30 every
    candidate flies the probe too, and the result keeps the margin."""
    argv = ["tune", "--axis", "pitch", "--factory", "--no-write", "--budget", "12", "-q",
            "--max-overshoot", "12"]
    assert main([*argv, "--out", str(tmp_path / "free")]) == 0
    capsys.readouterr()
    free = freq(capsys, tmp_path / "free-freq", "--gains", str(tmp_path / "free" / "gains.json"),
                "--no-plot")
    assert free["phase_margin_deg"] < 30
    assert main([*argv, "--min-phase-margin", "30", "--out", str(tmp_path / "kept")]) == 0
    out = capsys.readouterr().out
    assert "(12 candidates, 24 runs)" in out and "result: every constraint met" in out
    rows = {c["figure"]: c for c in json.loads((tmp_path / "kept" / "tune.json").read_text())[
        "constraints"]}
    assert rows["phase_margin_deg"]["tuned"] >= 30 and rows["overshoot_pct"]["tuned"] <= 12
