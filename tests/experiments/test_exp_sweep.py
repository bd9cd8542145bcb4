"""Sweeps: the paper-style table and its files, reference handling, failures."""

import csv
import json
import math

import pytest

import fakeloop
from quadhil import experiments as ex
from quadhil.pio import FirmwareNotFound


def sweep(tmp_path, text="kx=0.65,1.25,2", name="sw", **kw):
    kw.setdefault("runner", fakeloop.fake_runner)
    kw.setdefault("executor", ex.SerialExecutor())
    kw.setdefault("window", 2.0)
    kw.setdefault("progress", False)
    return ex.run_sweep(ex.parse_sweep_spec(text), out_dir=tmp_path / name, **kw)


# --- the table ----------------------------------------------------------------------------

def test_sweep_against_default_run(tmp_path):
    res = sweep(tmp_path)
    assert res.axis == "x"                          # kx -> the x step, as in Table 5
    assert res.runs == 3                             # 1.25 is the default: no extra run
    assert "default kx = 1.25" in res.reference_note and "HIL Sim #2" in res.reference_note
    # The default run is the reference line, not a trial compared with itself.
    assert [r.trial for r in res.rows] == ["HIL Sim #1", "HIL Sim #3"]
    assert all(r.comparison is not None and r.error is None for r in res.rows)
    lines = res.table_text.splitlines()
    assert lines[0].split() == ["Trial", "Coefficient", "RMSE", "(m)", "R", "O", "(%)",
                                "f_med", "(Hz)"]
    assert lines[-2].startswith("Default kx=1.25")
    best = res.best
    assert sum("*" in line.split("  ")[0] for line in lines[2:-1]) == 1
    assert next(line for line in lines if line.startswith(best.trial)).split()[3] == "*"
    assert f"**{best.trial}**" in res.table_markdown
    # Files: per-run logs with sidecars naming the sweep, table as Markdown and CSV, plot.
    for v in ("0.65", "1.25", "2"):
        meta = json.loads((tmp_path / "sw" / f"kx-{v}.json").read_text())
        assert meta["name"] == f"kx={v}" and meta["experiment"]["parameter"] == "kx"
        assert meta["plant_overrides"] == {"kx": float(v)}
    md = (tmp_path / "sw" / "sweep.md").read_text()
    assert "| Trial | Coefficient | RMSE (m) |" in md and "overlay.png" in md
    rows = list(csv.DictReader(open(tmp_path / "sw" / "sweep.csv")))
    assert [r["trial"] for r in rows] == ["HIL Sim #1", "HIL Sim #3", "Default kx=1.25"]
    assert [r["best"] for r in rows] == [str(int(r.trial == best.trial)) for r in res.rows] + ["0"]
    assert float(rows[0]["rmse"]) == res.rows[0].comparison.rmse          # full precision
    assert (tmp_path / "sw" / "overlay.png").stat().st_size > 1000
    manifest = json.loads((tmp_path / "sw" / "sweep.json").read_text())
    assert manifest["best"] == best.trial and manifest["axis"] == "x"


def test_default_value_not_swept_adds_a_reference_run(tmp_path):
    res = sweep(tmp_path, "kx=0.65,2")
    assert res.runs == 3 and (tmp_path / "sw" / "kx-default.csv").exists()
    assert [r.trial for r in res.rows] == ["HIL Sim #1", "HIL Sim #2"]
    assert "kx-default.csv" in res.reference_note


def test_angles_in_degrees_and_trend(tmp_path):
    res = sweep(tmp_path, "cy=0.1,0.165,0.3,0.6", axis=None)
    assert res.axis == "pitch" and "RMSE (deg)" in res.table_text
    rmse = [r.comparison.rmse for r in res.rows]    # rad; farther from 0.165 -> larger
    assert rmse[0] < rmse[2] and rmse[1] < rmse[2]
    assert all(math.isfinite(r.comparison.fmed_a_hz) for r in res.rows)


def test_measured_reference_and_previous_run_log(tmp_path):
    first = sweep(tmp_path, "kx=1.5", name="first")
    measured = tmp_path / "measured.csv"
    t_x = [(i * 0.01, 0.75 * min(1.0, max(0.0, i * 0.01 - 1.0) / 2.0)) for i in range(1200)]
    measured.write_text("time,x\n" + "".join(f"{t:.2f},{x:.5f}\n" for t, x in t_x))
    res = sweep(tmp_path, "kx=1,1.25,2", name="m", reference=measured)
    assert res.runs == 3 and len(res.rows) == 3    # every value is a trial
    assert res.reference_label == "Measured (measured)"
    assert res.table_text.splitlines()[-2].startswith("Measured (measured)")
    assert first.rows[0].log == str(tmp_path / "first" / "kx-1.5.csv")
    prev = sweep(tmp_path, "kx=1,2", name="p", reference=first.rows[0].log)
    assert prev.reference_label.startswith("Reference run")


def test_bad_reference_and_params(tmp_path):
    with pytest.raises(ex.ExperimentError, match=r"--reference: .*no such file|No such file"):
        sweep(tmp_path, reference=tmp_path / "missing.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x\n0,0\n1,oops\n")
    with pytest.raises(ex.ExperimentError, match=r"--reference: .*line 3: column 'x'"):
        sweep(tmp_path, reference=bad)
    with pytest.raises(ex.ExperimentError, match="--param kx is the swept parameter"):
        sweep(tmp_path, fixed={"kx": 1.0})
    with pytest.raises(ex.ExperimentError, match="unknown plant parameter 'drag'"):
        sweep(tmp_path, fixed={"drag": 1.0})


def test_a_failed_run_is_reported_not_fatal(tmp_path):
    res = sweep(tmp_path, "kx=1,1.25,5", runner=fakeloop.broken_runner)
    assert [r.error is None for r in res.rows] == [True, False]
    assert "refused to arm" in res.rows[1].error
    assert any("kx=5" in f and "refused to arm" in f for f in res.failures)
    assert "HIL Sim #3" not in res.table_text
    assert "Failures:" in (tmp_path / "sw" / "sweep.md").read_text()


def test_missing_firmware_is_a_clear_error(tmp_path):
    with pytest.raises(FirmwareNotFound, match="firmware ELF .* not found"):
        ex.run_sweep(ex.parse_sweep_spec("kx=1,2"), out_dir=tmp_path, elf=tmp_path / "no.elf",
                     executor=ex.SerialExecutor(), progress=False)
