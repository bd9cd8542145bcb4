"""The real-time HIL path end to end without hardware: `quadhil emu` free-running at real time
on a pty, streaming its clamped rig's load-cell wrench over UDP, and `quadhil hil` closing the
loop at 125 Hz against it."""

import csv
import json
import subprocess
import sys
import urllib.request

import numpy as np
import pytest

from quadhil.board.gains import default_gains

pytestmark = pytest.mark.realtime  # paced by the wall clock: runs alone (tests/conftest.py)


def test_realtime_hil_hover_against_free_running_emulator(emulated_rig, tmp_path):
    link, loadcell = emulated_rig
    hil = subprocess.Popen([sys.executable, "-m", "quadhil.cli", "hil", "--target", str(link),
                            "--loadcell", loadcell, "--window", "3", "--yes",
                            "--out", str(tmp_path), "--view", "--no-browser"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    url = hil.stdout.readline().split("live view:")[-1].strip()
    assert url.startswith("http://127.0.0.1:"), url
    with urllib.request.urlopen(url, timeout=5) as page:    # the view serves during the run
        assert page.status == 200
    out, err = hil.communicate(timeout=60)
    assert hil.returncode == 0, err
    assert "overruns" in out
    rows = list(csv.DictReader(open(tmp_path / "hil-hover.csv")))
    assert len(rows) == 375
    z = np.array([float(row["z_m"]) for row in rows])
    fz = np.array([float(row["fz_N"]) for row in rows])
    # The loop really closed: the measured thrust carries the weight and altitude holds.
    assert abs(np.median(fz) + 1.2 * 9.80665) < 0.5
    assert np.max(np.abs(z)) < 0.10
    assert any(row["fw_hil_frames"] for row in rows), "no firmware telemetry came back"
    # The run's record: the board's own gains and firmware, the load cell and its tare.
    record = json.loads((tmp_path / "hil-hover.json").read_text())
    assert {loop: pytest.approx(g, rel=1e-6) for loop, g in default_gains().items()} == \
        record["gains"] and record["gains_source"]["kind"] == "board"     # float32 on the board
    assert record["board"]["build_hash"] and record["quadhil_version"] and record["started_at"]
    assert record["loadcell"]["spec"] == loadcell
    tare = record["loadcell"]["tare"]
    assert len(tare["offset_N_Nm"]) == 6 and tare["samples"] == 100


def test_hil_step_prints_metrics_compares_with_a_reference_and_plots(emulated_rig, tmp_path):
    target = np.radians(15.0)
    t = np.arange(0, 3.0, 0.01)
    ref = np.where(t < 1.0, 0.0, target * (1 - np.exp(-np.clip(t - 1.0, 0, None) / 0.15)))
    np.savetxt(tmp_path / "ref.csv", np.column_stack([t, ref]), delimiter=",",
               header="t_s,pitch_rad", comments="")
    link, loadcell = emulated_rig
    hil = subprocess.run([sys.executable, "-m", "quadhil.cli", "hil", "--target", str(link),
                          "--loadcell", loadcell, "--axis", "pitch", "--duration", "4",
                          "--reference", str(tmp_path / "ref.csv"), "--yes", "--json",
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=90)
    assert hil.returncode == 0, hil.stderr
    s = json.loads(hil.stdout)
    assert s["steps"] == 500 and s["rate_hz"] == 125
    assert s["axis"] == "pitch" and s["target"] == pytest.approx(target, abs=1e-4)  # wire lsb
    assert abs(s["final_error_rad"]) < np.radians(1.5), s     # the step was flown and held
    assert s["settling_time_s"] is not None
    assert s["vs_reference"]["rmse"] < np.radians(5), s["vs_reference"]
    assert (tmp_path / "hil-step-pitch.png").stat().st_size > 10_000
    assert s["plot"] == str(tmp_path / "hil-step-pitch.png")
