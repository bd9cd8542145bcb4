"""SIGTERM during `sweep --jobs 2`: nothing more is dispatched, the runs in flight stop and
their records say interrupted, sweep.json says the sweep was interrupted and which runs never
started, and the command exits 143 within 5 s."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

VALUES = "kx=1,1.1,1.2,1.3,1.4,1.5,1.6,1.7,1.8,1.9"


def test_sigterm_stops_a_sweep_and_its_runs_in_flight(tmp_path):
    out = tmp_path / "sweep"
    p = subprocess.Popen([str(Path(sys.executable).with_name("quadhil")), "sweep", VALUES,
                          "--axis", "x", "--window", "60", "--jobs", "2", "--quiet",
                          "--no-plot", "--factory", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not list(out.glob("kx-*.json")) and time.monotonic() < deadline:
        time.sleep(0.05)                        # the first runs are flying
    time.sleep(0.3)
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=30)
    took = time.monotonic() - t0
    assert p.returncode == 143 and "interrupted (SIGTERM)" in err
    assert took < 5.0
    manifest = json.loads((out / "sweep.json").read_text())
    assert (manifest["status"], manifest["reason"]) == ("interrupted", "SIGTERM")
    status = {r["name"]: r["status"] for r in manifest["runs"]}
    assert set(status.values()) <= {"completed", "interrupted", "not started"}
    assert "interrupted" in status.values() and "not started" in status.values(), status
    for r in manifest["runs"]:                  # the records agree with the manifest
        sidecar = out / r["log"].replace(".csv", ".json")
        if r["status"] == "not started":
            assert not sidecar.exists()
        else:
            record = json.loads(sidecar.read_text())
            assert record["status"] == r["status"]
            if r["status"] == "interrupted":
                assert record["reason"] == "SIGTERM"
