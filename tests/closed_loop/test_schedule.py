"""A waypoint list flown in position mode from a CSV schedule (`quadhil sim --schedule`)."""

import math

import pytest

from quadhil.analysis import metrics
from quadhil import scenario
from quadhil.cli import main
from quadhil.loop.lockstep import LockstepRun


def test_waypoint_list_is_flown(elf, tmp_path):
    f = tmp_path / "wps.csv"
    f.write_text("t_s,mode,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg\n"
                 "0,position,0,0,0,0,0,0\n1,position,0.5,0,-0.5,0,0,0\n"
                 "4,position,0.5,0.5,-0.5,0,0,30\n")
    sc = scenario.from_csv(f)
    assert sc.duration == 9.0 and len(sc.schedule) == 3
    log = LockstepRun(elf, sc, tmp_path / "wps-run.csv").run().log
    final = {c: metrics.load_trace(log, value_col=c)[1][-1] for c in ("x_m", "y_m", "z_m",
                                                                     "yaw_rad")}
    assert abs(final["x_m"] - 0.5) < 0.05 and abs(final["y_m"] - 0.5) < 0.05
    assert abs(final["z_m"] + 0.5) < 0.05
    assert abs(final["yaw_rad"] - math.radians(30)) < math.radians(2)


@pytest.mark.parametrize("body, needle", [
    ("0,position,0,0,0,0,0,0\n1,hover,0,0,0,0,0,0\n", "line 2: setpoint mode"),
    ("0,position,0,0,0,0,0,0\n0,position,1,0,0,0,0,0\n", "line 2: time 0.0 does not increase"),
    ("0,position,0,0\n", "line 1: too few columns"),
    ("0,position,99,0,0,0,0,0\n", "outside the wire range"),
])
def test_bad_schedule_names_the_line(body, needle, tmp_path, capsys):
    f = tmp_path / "bad.csv"
    f.write_text(body)
    assert main(["sim", "--schedule", str(f), "--out", str(tmp_path)]) == 2
    assert needle in capsys.readouterr().err
