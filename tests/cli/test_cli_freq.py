"""`quadhil freq` on the firmware's pitch loop: the figures, the Bode plot and the JSON, and the
direction physics demands (twice the derivative gain: more phase margin, a lower sensitivity
peak); bad chirps exit 2. The estimator itself is checked against a closed form in
tests/analysis/test_freq.py."""

import json

import pytest

from quadhil.board import gain_file
from quadhil.board.gains import default_gains
from quadhil.cli import main


def freq(capsys, out, *argv):
    assert main(["freq", "--loop", "pitch", "--out", str(out), "--json", *argv]) == 0
    return json.loads(capsys.readouterr().out)


def test_the_pitch_loop_margins_and_more_damping(tmp_path, capsys):
    g = freq(capsys, tmp_path / "factory", "--factory")
    lo, hi = g["trusted_hz"]
    assert lo < g["crossover_hz"] < g["bandwidth_hz"] < hi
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
    gains["pitch"]["kd"] *= 2
    stiff = gain_file.write(tmp_path / "kd2.json", gains)
    g2 = freq(capsys, tmp_path / "kd2", "--gains", str(stiff), "--no-plot")
    assert g2["phase_margin_deg"] > g["phase_margin_deg"] + 5
    assert g2["sensitivity_peak_db"] < g["sensitivity_peak_db"]


@pytest.mark.parametrize("argv, says", [
    (["--f0", "2", "--f1", "1"], "0 < f0 < f1"),
    (["--f1", "40"], "a quarter of the HIL rate"),
    (["--f0", "0.05", "--duration", "60"], "too short"),
])
def test_a_chirp_that_cannot_be_resolved_exits_2(capsys, argv, says):
    assert main(["freq", "--loop", "pitch", *argv]) == 2
    assert says in capsys.readouterr().err


def test_tune_judges_the_margins_of_its_result(tmp_path, capsys):
    """A budget-2 tuning keeps the factory pitch gains: their phase margin (~39 deg) meets 30,
    their gain margin (~34 dB) breaks 40: NOT MET, exit 1, each named with start and tuned."""
    code = main(["tune", "--axis", "pitch", "--factory", "--no-write", "--budget", "2", "-q",
                 "--min-phase-margin", "30", "--min-gain-margin", "40",
                 "--out", str(tmp_path / "t")])
    out = capsys.readouterr().out
    assert code == 1, out
    pm = next(ln for ln in out.splitlines() if "phase_margin_deg >= 30.0 deg" in ln)
    gm = next(ln for ln in out.splitlines() if "gain_margin_db >= 40.0 dB" in ln)
    assert pm.startswith("constraint pitch loop:") and pm.endswith(", met")
    assert gm.endswith(", NOT MET")
    doc = json.loads((tmp_path / "t" / "tune.json").read_text())
    rows = {c["figure"]: c for c in doc["constraints"]}
    assert rows["phase_margin_deg"]["tuned"] > 30 and not rows["gain_margin_db"]["met"]
    assert (tmp_path / "t" / "freq-pitch-tuned" / "bode.png").exists()
