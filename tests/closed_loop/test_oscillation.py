"""A sustained oscillation is never reported as simply settled: the pitch step with kp 200, ki
250 and kd 10 (the issue's "kp halved, kd 10" of the earlier factory 400 / 250 / 25) swings ~0.9
deg p-p at ~1 Hz to the end of its run, inside the 1 deg band, so the band alone calls it
settled after 1.1 s; the record, the summary and assert_flight say it still oscillates. The
factory pitch step does not."""

import pytest

from quadhil import scenario
from quadhil.board import gain_file
from quadhil.board.gains import default_gains
from quadhil.cli import main as cli_main
from quadhil.pytest_plugin import assert_flight

SOFT = {**default_gains()["pitch"], "kp": 200.0, "ki": 250.0, "kd": 10.0}


def test_a_swing_inside_the_band_is_reported(closed_loop, tmp_path, capsys):
    soft = closed_loop(scenario.step("pitch"), gains={"pitch": SOFT})
    m = soft.metrics()
    assert m.settling_time_s is not None and m.oscillating
    assert m.oscillation > 0.02 * scenario.step("pitch").step_size
    with pytest.raises(AssertionError, match="still oscillating"):
        assert_flight(soft, settling_time_s=5.0)

    gains = gain_file.write(tmp_path / "soft.json", {**default_gains(), "pitch": SOFT})
    assert cli_main(["step", "pitch", "--gains", str(gains), "--no-plot",
                     "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    settling = next(ln for ln in out.splitlines() if ln.startswith("settling time:"))
    assert ", still oscillating " in settling, out


def test_the_factory_pitch_step_is_not_oscillating(closed_loop):
    m = closed_loop(scenario.step("pitch")).metrics()
    assert not m.oscillating
