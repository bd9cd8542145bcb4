"""One unit convention (README's table): what a person reads is in deg and m with z as
altitude, options take the display unit or an explicit one, files stay SI, and a reference trace
in the wrong unit is refused naming the mix-up."""

import csv
import json
import math

import pytest

from quadhil import axes
from quadhil.analysis import plot
from quadhil.cli import main


def step(capsys, tmp_path, *argv) -> tuple[str, dict]:
    out = tmp_path / "_".join(a.replace("/", "") for a in argv)
    assert main(["step", *argv, "--factory", "--no-plot", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    sidecar = json.loads(next(out.glob("*.json")).read_text())
    return text, sidecar


def last_row(log) -> dict:
    with open(log) as f:
        return list(csv.DictReader(f))[-1]


def test_z_reads_as_altitude_in_summaries_plots_and_size(capsys, tmp_path):
    text, meta = step(capsys, tmp_path, "z")
    assert "step:           altitude to 1.250 m" in text
    row = last_row(next((tmp_path / "z").glob("*.csv")))
    altitude_error = -(float(row["z_m"]) - float(row["sp_z_m"]))
    assert f"final error:    {altitude_error:+.4f} m" in text
    text, _ = step(capsys, tmp_path, "z", "--size", "-1")
    assert "step:           altitude to -1.000 m" in text           # --size is a climb
    assert plot.axis_label("z") == "altitude (m)"
    assert plot.display("z", [0.5])[0] == -0.5 == axes.get("z").display_value(0.5)


def test_an_angle_takes_deg_or_an_explicit_unit_and_files_stay_si(capsys, tmp_path):
    _, in_rad = step(capsys, tmp_path, "pitch", "--size", "0.2rad")
    _, in_deg = step(capsys, tmp_path, "pitch", "--size", f"{math.degrees(0.2)!r}deg")
    _, plain = step(capsys, tmp_path, "pitch", "--size", f"{math.degrees(0.2)!r}")
    assert in_rad["step_size"] == pytest.approx(0.2, abs=1e-12)
    assert in_deg["step_size"] == pytest.approx(0.2, abs=1e-12) == plain["step_size"]


@pytest.mark.parametrize("argv, message", [
    (["pitch", "--size", "1m"], "--size 1m: pitch is an angle: give deg or rad"),
    (["x", "--size", "15deg"], "--size 15deg: x is a position: give m"),
    (["x", "--size", "fifteen"], "--size must be a finite number, got fifteen (optionally with"),
])
def test_a_unit_of_the_wrong_kind_is_refused(capsys, tmp_path, argv, message):
    assert main(["step", *argv, "--factory", "--no-plot", "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


def degrees_trace(log, out):
    with open(log) as f, open(out, "w", newline="") as g:
        w = csv.writer(g)
        w.writerow(["t_s", "yaw_rad"])
        for r in csv.DictReader(f):
            w.writerow([r["t_s"], math.degrees(float(r["yaw_rad"]))])


def test_a_reference_in_degrees_is_refused_or_read_as_named(capsys, tmp_path):
    step(capsys, tmp_path, "yaw")
    ref = tmp_path / "yaw-deg.csv"
    degrees_trace(next((tmp_path / "yaw").glob("*.csv")), ref)
    argv = ["step", "yaw", "--reference", str(ref), "--factory", "--no-plot", "--json"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert "58 times the 0.5236 rad step: is it in degrees? give --reference-unit deg" in err
    assert not (tmp_path / "a").exists(), "a refused reference still flew"
    assert main([*argv, "--reference-unit", "deg", "--out", str(tmp_path / "b")]) == 0
    vs = json.loads(capsys.readouterr().out)["vs_reference"]
    assert vs["rmse"] < 1e-4 and vs["r"] > 0.9999          # the same flight, read right
    assert main([*argv, "--reference-unit", "m", "--out", str(tmp_path / "c")]) == 2
    assert "--reference-unit m: yaw is an angle" in capsys.readouterr().err


def test_compare_takes_its_setpoint_in_degrees_or_with_a_unit(capsys, tmp_path):
    step(capsys, tmp_path, "yaw")
    log = str(next((tmp_path / "yaw").glob("*.csv")))
    rows = []
    for setpoint in ("30", "30deg", f"{math.radians(30)!r}rad"):
        assert main(["compare", log, log, "--axis", "yaw", "--setpoint", setpoint, "--json"]) == 0
        rows.append(json.loads(capsys.readouterr().out))
    assert rows[0] == rows[1] == rows[2]
