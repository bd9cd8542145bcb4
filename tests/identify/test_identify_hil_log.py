"""`quadhil identify` on a log that `quadhil hil` recorded from the emulated board over its pty,
in real time (so the module runs alone in a parallel suite)."""

import json

import pytest

from ident_logs import quadhil

pytestmark = pytest.mark.realtime


def test_a_hil_log_over_the_emulated_pty_gives_back_the_rigs_body(emulated_rig, tmp_path):
    """`quadhil hil` integrates the default rigid body from the emulated load cell: from
    starts 40 % off, the wrench replay (on the pitch stand, as the run's sidecar says) finds the
    defaults again."""
    link, loadcell = emulated_rig
    r = quadhil("hil", "--target", link, "--loadcell", loadcell, "--axis", "pitch",
                "--window", "3", "--yes", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    log = tmp_path / "hil-step-pitch.csv"
    assert json.loads(log.with_suffix(".json").read_text())["free_dof"] == "p"
    r = quadhil("identify", log, "--params", "cy,iyy,mass", "--start", "cy=0.231",
                "--start", "iyy=0.0157", "--start", "mass=1.68", "--no-confirm", "--json",
                "--out", tmp_path / "id")
    assert r.returncode == 0, r.stderr
    p = json.loads(r.stdout)
    assert p["input"] == "wrench"
    truth = {"cy": 0.165, "iyy": 0.0112, "mass": 1.2}
    for name, v in truth.items():
        assert abs(p["parameters"][name]["value"] / v - 1) < 0.02, (name, p["parameters"][name])
