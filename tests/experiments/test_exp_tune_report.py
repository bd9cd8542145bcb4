"""What a tuning reports, on the model of the loop: the before/after table in the user's units
and tune.json in SI with the unit in each key, the bound warning exactly when a gain ends within
5 % of its bound, the warning for a scenario that ends worse, gains.json as --gains reads it,
one progress count over every stage, the variation set documented, the 10-90 % rise time."""

import json
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

import fakeloop
from quadhil.analysis.metrics import rise_time
from quadhil.board import gain_file
from quadhil.cli import experiments as ce
from quadhil.cli import main as cli_main
from quadhil import experiments as ex
from quadhil.experiments.tune_report import bound_warnings, regression_warnings

PITCH = ex.default_gains()["pitch"]
KD = PITCH["kd"]
DETUNED = f"kp={PITCH['kp'] / 3:g},kd={3 * KD:g}"
DETUNED_KD_INSIDE = f"kp={PITCH['kp'] / 3:g},kd={1.2 * KD:g}"


@pytest.fixture(autouse=True)
def fake(monkeypatch):
    monkeypatch.setattr(ce, "RUNNER", fakeloop.fake_runner)


def tune_cli(capsys, tmp_path, *argv, name="t"):
    rc = cli_main(["tune", "--no-write", "--factory", "-j", "1", "-q", "--window", "2",
                   "--out", str(tmp_path / name), *argv])
    out = capsys.readouterr().out
    assert rc == 0, out
    return out, json.loads((tmp_path / name / "tune.json").read_text())


def row_of(text: str, scenario: str, which: str) -> list[str]:
    """The cells of a table line (two or more spaces apart)."""
    lines = text.splitlines()
    i = next(i for i, line in enumerate(lines) if re.match(rf"{scenario}\s+start\s", line))
    line = lines[i] if which == "start" else lines[i + 1]
    return re.split(r"\s{2,}", line.strip())


def test_table_in_display_units_and_json_in_si(tmp_path, capsys):
    text, doc = tune_cli(capsys, tmp_path, "--axis", "x", "--loops", "pitch,pos_x",
                         "--budget", "4")
    assert "scenario  gains" in text and "rise 10-90" in text and "RMSE to step" in text
    assert "settling: from the step command, within the band; rise: 10-90 % of the step" in text
    assert [r["scenario"] for r in doc["scenarios"]] == ["pitch", "x"]
    for r, unit, show, scale in ((doc["scenarios"][0], "rad", "deg", 180 / math.pi),
                                 (doc["scenarios"][1], "m", "m", 1.0)):
        for which in ("start", "tuned"):
            m = r[which]
            assert set(m) == {"cost", "overshoot_pct", "settling_time_s", f"settling_band_{unit}",
                              "rise_time_s", f"final_error_{unit}", f"rmse_{unit}",
                              f"oscillation_{unit}", "oscillating"}
            cells = row_of(text, r["scenario"], which)
            digits = 3 if show == "deg" else 4
            assert cells[-4] == f"{m[f'settling_band_{unit}'] * scale:.{digits}f} {show}"
            err = float(cells[-2].split()[0])
            assert cells[-2].endswith(f" {show}")
            assert err == pytest.approx(m[f"final_error_{unit}"] * scale, abs=0.0006)
            assert float(cells[-1].split()[0]) == pytest.approx(m[f"rmse_{unit}"] * scale,
                                                                abs=0.0006)
            assert cells[-6] == f"{m['overshoot_pct']:.2f} %"
    assert (tmp_path / "t" / "pitch" / "tune.png").exists()
    assert (tmp_path / "t" / "x" / "tuned.csv").exists()
    assert doc["plots"] == {"pitch": "pitch/tune.png", "x": "x/tune.png"}


def test_gain_file_holds_every_loop_and_is_the_next_start(tmp_path, capsys):
    _, first = tune_cli(capsys, tmp_path, "--axis", "pitch", "--start", DETUNED,
                        "--budget", "6", name="a")
    saved = gain_file.read(tmp_path / "a" / "gains.json")
    assert set(saved) == set(ex.default_gains())
    assert saved["pitch"] == first["best"]["pitch"] != first["start"]["pitch"]
    assert saved["roll"] == ex.default_gains()["roll"]
    rc = cli_main(["tune", "--no-write", "--gains", str(tmp_path / "a" / "gains.json"),
                   "--axis", "pitch", "--budget", "2", "-j", "1", "-q", "--window", "2",
                   "--out", str(tmp_path / "b")])
    assert rc == 0
    again = json.loads((tmp_path / "b" / "tune.json").read_text())
    assert again["start"]["pitch"] == first["best"]["pitch"]


def test_bound_warning_when_a_gain_ends_at_its_bound_and_not_otherwise(tmp_path, capsys):
    """The model's pitch loop wants more D than 2x the default: budget 20 takes kd to that upper
    bound; budget 3 only flies the start and its simplex, all inside the bounds."""
    bounds = ("--tune", "kp,kd", "--start", DETUNED_KD_INSIDE, "--bounds", "kd=0.25:2")
    text, doc = tune_cli(capsys, tmp_path, "--axis", "pitch", *bounds, "--budget", "20",
                         name="edge")
    line = (f"warning: pitch.kd = {2 * KD:g} ended within 5 % of its upper bound {2 * KD:g} (5 % "
            f"of the log-space search range {KD / 4:g}..{2 * KD:g}): the best gain may lie "
            f"beyond it; widen it, e.g. --bounds pitch.kd=0.25:4 (factors of {KD:g})")
    assert line in text.splitlines() and doc["warnings"][0] == line
    assert doc["best"]["pitch"]["kd"] == 2 * KD
    text, doc = tune_cli(capsys, tmp_path, "--axis", "pitch", *bounds, "--budget", "3",
                         name="inside")
    assert not any(" bound " in w for w in doc["warnings"])
    assert not any(x.startswith("warning: pitch.") for x in text.splitlines())


@pytest.mark.parametrize("share, side", [(0.04, "lower"), (0.0, "lower"), (0.06, None),
                                         (0.94, None), (0.96, "upper"), (1.0, "upper")])
def test_bound_warning_edge_is_5_percent_of_the_log_range(share, side):
    lo, hi = 0.25, 4.0                   # factors of the default: 4 octaves
    x = math.log2(lo) + share * (math.log2(hi) - math.log2(lo))
    plan = SimpleNamespace(params=(("pitch", "kd"),), lo_x=[math.log2(lo)],
                           hi_x=[math.log2(hi)], defaults={"pitch": {"kd": 9.0}},
                           abs_bounds={"pitch.kd": (9.0 * lo, 9.0 * hi)})
    out = bound_warnings(plan, {"pitch": {"kd": 9.0 * 2 ** x}})
    assert (out == []) if side is None else (len(out) == 1 and f"its {side} bound" in out[0])


def test_regression_warning_when_a_scenario_ends_worse_than_it_started():
    rows = [{"scenario": "pitch", "start": {"cost": 0.11}, "tuned": {"cost": 0.05}},
            {"scenario": "x", "start": {"cost": 0.0757}, "tuned": {"cost": 0.0953}},
            {"scenario": "y", "start": {"error": "the run failed"}, "tuned": {"cost": 1.0}}]
    assert regression_warnings(rows) == [
        "warning: x: the tuned gains fly it worse than the start (cost 0.0757 -> 0.0953)"]


def test_one_progress_count_over_the_stages_and_checks(tmp_path, capsys):
    res = ex.tune_gains("x", loops=("pos_x", "pitch"), budget=5, window=2.0,
                        runner=fakeloop.fake_runner, executor=ex.SerialExecutor(),
                        out_dir=tmp_path / "p", report=lambda s: None)
    lines = [x for x in capsys.readouterr().err.splitlines() if x.startswith("tune: ")]
    # pitch (the inner loop) first, then pos_x; the start on x and the result on pitch are
    # the two runs outside the searches
    assert [st.loops for st in res.stages] == [("pitch",), ("pos_x",)]
    assert res.runs == len(lines) == sum(st.runs for st in res.stages) + 2
    assert all(x.split()[1].endswith(f"/{5 + 5 + 2}") for x in lines)


def test_robust_variation_set_in_help_and_tune_json(tmp_path, capsys):
    names = [v.name for v in ex.VARIATIONS]
    assert names == ["nominal", "light-low-drag", "heavy-high-drag", "gusts", "load-cell-noise"]
    with pytest.raises(SystemExit):
        cli_main(["tune", "--help"])
    helptext = capsys.readouterr().out
    for v in ex.VARIATIONS:
        assert f"{v.name}: {v.about}" in helptext
    _, doc = tune_cli(capsys, tmp_path, "--axis", "pitch", "--robust", "--budget", "3")
    assert doc["robust"]["aggregate"] == "max"
    assert [v["name"] for v in doc["robust"]["variations"]] == names
    nominal, robust = doc["stages"]
    assert (nominal["kind"], nominal["shown"], robust["kind"]) == ("nominal", False, "robust")
    assert robust["start"] == nominal["best"]           # the worst case from the optimum
    light = next(f for f in robust["flights"] if f["name"] == "pitch:light-low-drag")
    assert light["plant"]["kx"] == pytest.approx(0.65) and light["plant"]["mass"] == \
        pytest.approx(1.08)
    assert [r["scenario"] for r in doc["scenarios"]] == [f"pitch:{n}" for n in names]


def test_rise_time_10_to_90_percent():
    """A ramp from 1 s to 3 s sampled every 1/8 s: the first samples past 10 % and 90 % are
    at 1.25 s and 2.875 s."""
    t = np.arange(0, 4.0, 0.125)
    y = np.clip((t - 1.0) / 2.0, 0, 1) * 2.0
    assert rise_time(t, y, 0.0, 2.0, 1.0) == 1.625
    assert rise_time(t, -y, 0.0, -2.0, 1.0) == 1.625                  # a step down
    assert rise_time(t, 0.5 * y, 0.0, 2.0, 1.0) is None                # never reaches 90 %
    with pytest.raises(ValueError, match="target != start"):
        rise_time(t, y, 1.0, 1.0, 0.5)
