"""`quadhil identify` and `quadhil verify` end to end, and their one-line refusals (exit 2)."""

import csv
import json

import pytest

from quadhil.cli import main
from quadhil.experiments.costs import step_scenario
from quadhil.loop.lockstep import LockstepRun
from ident_logs import HIDDEN, quadhil


def test_identify_json_gives_estimates_intervals_and_the_closed_loop_table(sim_log, tmp_path):
    r = quadhil("identify", sim_log, "--params", "kx,ky,Mass", "--start", "kx=2", "--axis", "x", "--json",
                "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    p = out["parameters"]
    assert set(p) == {"kx", "ky", "mass"} and p["kx"]["start"] == 2
    for name in p:
        assert p[name]["identifiable"] and p[name]["ci95"][0] < p[name]["value"] < p[name]["ci95"][1]
    assert abs(p["mass"]["value"] / HIDDEN["mass"] - 1) < 0.01
    runs = out["closed_loop"]["runs"]
    assert runs["identified"]["rmse"] < runs["start"]["rmse"]
    for f in ("identify.json", "identify.md", "residuals.png", "confirm-start.csv",
              "confirm-identified.csv"):
        assert (tmp_path / f).is_file(), f
    sidecar = json.loads(sim_log.with_suffix(".json").read_text())
    assert out["closed_loop_gains"].startswith(f"the log's gains ({sidecar['gains_source']['kind']}")
    assert "holds no gains" not in r.stderr


def test_identify_says_when_the_log_records_no_gains(sim_log, tmp_path):
    log = tmp_path / "bare.csv"
    log.write_bytes(sim_log.read_bytes())
    meta = json.loads(sim_log.with_suffix(".json").read_text())
    meta.pop("gains")
    log.with_suffix(".json").write_text(json.dumps(meta))
    r = quadhil("identify", log, "--params", "kx", "--axis", "x", "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    assert "the log's record holds no gains: the closed-loop check flies the firmware's factory" \
        in r.stderr
    assert "closed loop flew: the firmware's factory gains (the log's record holds none)" \
        in r.stdout


def test_verify_writes_the_tables_layout_from_a_reference_trace(elf, tmp_path):
    flown = tmp_path / "flown.csv"
    LockstepRun(elf, step_scenario("x", None, 10.0, 0), flown, plant_params={"kx": 1.6}).run()
    ref = tmp_path / "measured.csv"
    with open(flown) as f, open(ref, "w", newline="") as g:
        w = csv.writer(g)
        w.writerow(["t_s", "x_m"])
        w.writerows([row["t_s"], row["x_m"]] for row in csv.DictReader(f))
    r = quadhil("verify", ref, "--axis", "x", "--sweep", "kx=1,1.6", "--html", "--out",
                tmp_path / "v")
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_path / "v" / "verify.json").read_text())
    assert [row["trial"] for row in summary["rows"]][0] == "default"
    assert summary["best"].startswith("kx") and "1.6" in next(
        row["coefficient"] for row in summary["rows"] if row["trial"] == summary["best"])
    md = (tmp_path / "v" / "verify.md").read_text()
    assert "RMSE (m)" in md and "f_med (Hz)" in md and "overlay.png" in md
    assert (tmp_path / "v" / "verify.html").is_file()
    # The flights fly the board it is told, as every run does, and the run's record says so.
    gains = tmp_path / "g.json"
    assert quadhil("pid", "save", gains, "--eeprom", tmp_path / "blank.bin").returncode == 0
    r = quadhil("verify", ref, "--axis", "x", "--gains", gains, "--out", tmp_path / "w")
    assert r.returncode == 0, r.stderr
    assert f"gains:    file {gains}" in r.stdout
    record = json.loads((tmp_path / "w" / "hil-default.json").read_text())
    assert record["gains_source"]["kind"] == "file"
    assert record["gains_source"]["path"] == str(gains)


def bad_log(tmp_path, name, rows, header=None):
    from quadhil import state
    from quadhil.loop.runlog import MOTOR_COLUMNS
    cols = header or ["t_s", *state.COLUMNS, *MOTOR_COLUMNS]
    path = tmp_path / name
    path.write_text(",".join(cols) + "\n" + "".join(
        f"{t:g}," + ",".join(["0"] * (len(cols) - 1)) + "\n" for t in rows))
    return path


@pytest.mark.parametrize("case,expect", [
    ("missing", "missing columns vx_mps"), ("short", "need at least"),
    ("backwards", "does not increase"), ("unknown", "unknown parameter 'kq'"),
    ("rotor_from_wrench", "tau: act on the rotors")])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, case, expect):
    from quadhil import state
    times = [0.008 * k for k in range(1, 61)]
    params = "kx"
    if case == "missing":
        log = bad_log(tmp_path, "m.csv", times,
                      ["t_s", *(c for c in state.COLUMNS if c != "vx_mps"), "m1_us"])
    elif case == "short":
        log = bad_log(tmp_path, "s.csv", times[:10])
    elif case == "backwards":
        log = bad_log(tmp_path, "b.csv", times[:30] + [0.1] + times[31:])
    elif case == "unknown":
        log, params = bad_log(tmp_path, "u.csv", times), "kx,kq"
    else:
        log = bad_log(tmp_path, "w.csv", times,
                      ["t_s", *state.COLUMNS, "fx_N", "fy_N", "fz_N", "mx_Nm", "my_Nm", "mz_Nm"])
        params = "kx,tau"
    code = main(["identify", str(log), "--params", params, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and expect in err, err


def test_verify_with_identify_flies_the_identified_plant_closer_to_the_measurement(z_log,
                                                                                   tmp_path):
    r = quadhil("verify", z_log, "--axis", "z", "--window", "4", "--identify", "mass,kz",
                "--json", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    rmse = {row["trial"]: row["rmse"] for row in out["rows"]}
    assert rmse["identified"] < rmse["default"]
    assert out["best"] == "identified"
    assert abs(out["identified"]["mass"]["value"] / HIDDEN["mass"] - 1) < 0.01
