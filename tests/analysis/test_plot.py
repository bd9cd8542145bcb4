"""Plots of a synthetic run log: PNGs are written without a display, errors are clear."""

import math

import numpy as np
import pytest
from matplotlib.image import imread

from quadhil.analysis import plot
from quadhil.loop.runlog import COLUMNS, RunLog

STEP_AT_S = 1.0


def response(t):
    """A zeta = 0.5, 1 Hz second-order unit step response starting at STEP_AT_S."""
    s = np.clip(t - STEP_AT_S, 0, None)
    wn, zeta = 2 * math.pi, 0.5
    wd = wn * math.sqrt(1 - zeta ** 2)
    y = 1 - np.exp(-zeta * wn * s) / math.sqrt(1 - zeta ** 2) * np.sin(wd * s + math.acos(zeta))
    return np.where(t < STEP_AT_S, 0.0, y)


def write_log(path, name="pitch-step", gain=1.0):
    """6 s at 125 Hz: a 15 deg pitch step and a 1.25 m climb (z from -1 to -2.25) at 1 s."""
    t = np.arange(750) / 125.0
    step = response(t) * gain
    with RunLog(path, {"name": name}) as log:
        for ti, si in zip(t, step):
            row = dict.fromkeys(COLUMNS, 0.0)
            row.update({c: None for c in COLUMNS if c.startswith("fw_")})
            up = ti >= STEP_AT_S
            row.update(t_s=ti, sp_mode=1, pitch_rad=math.radians(15) * si,
                       sp_pitch_rad=math.radians(15) if up else 0.0,
                       z_m=-1.0 - 1.25 * si, sp_z_m=-2.25 if up else -1.0)
            log.row([row[c] for c in COLUMNS])
    return path


def assert_png(path):
    assert path.exists()
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = imread(path)
    assert img.shape[:2] == (450, 800)
    # A blank canvas has one colour; axes, text and three traces give hundreds.
    assert len(np.unique(img.reshape(-1, img.shape[2]), axis=0)) > 100


@pytest.fixture
def log(tmp_path):
    return write_log(tmp_path / "runs" / "pitch.csv")


def test_step_plot_writes_png(log, tmp_path):
    assert_png(plot.step_plot(log, "pitch", tmp_path / "out" / "pitch.png"))


def test_step_plot_with_reference_and_altitude(log, tmp_path):
    # A measured trace with its own time base: the climb starts 2.5 s into the recording.
    ref = tmp_path / "vicon.csv"
    t = np.arange(0, 8, 0.01)
    z = -1.0 - 1.25 * response(t - 1.5) * 0.9
    ref.write_text("time,z\n" + "".join(f"{a:.2f},{b:.5f}\n" for a, b in zip(t, z)))
    assert_png(plot.step_plot(log, "z", tmp_path / "z.png", reference=ref))


def test_overlay_plot_of_a_sweep(tmp_path):
    runs = [(f"c = {g}", write_log(tmp_path / f"run{i}.csv", gain=g))
            for i, g in enumerate((0.8, 1.0, 1.2))]
    assert_png(plot.overlay_plot(runs, "pitch", tmp_path / "sweep.png"))


def test_plot_log_columns(log, tmp_path):
    out = plot.plot_log(log, ["pitch_rad", "z_m", "m1_us"], tmp_path / "cols.png")
    assert out.exists() and out.stat().st_size > 10_000


def test_bad_axis_is_a_clear_error(log, tmp_path):
    with pytest.raises(ValueError, match="unknown axis 'altitude'; expected one of roll, pitch"):
        plot.step_plot(log, "altitude", tmp_path / "bad.png")
    with pytest.raises(ValueError, match="unknown axis 'Z'"):
        plot.overlay_plot([("a", log)], "Z", tmp_path / "bad.png")
    assert not (tmp_path / "bad.png").exists()


def test_bad_column_names_file_and_column(log, tmp_path):
    with pytest.raises(ValueError, match=r"pitch\.csv: line 1: no column 'pitch_deg'"):
        plot.plot_log(log, ["pitch_deg"], tmp_path / "bad.png")


def test_a_still_run_cannot_be_aligned(log, tmp_path):
    still = write_log(tmp_path / "still.csv", gain=0.0)
    with pytest.raises(ValueError, match=r"still\.csv: cannot align traces: trace never moves"):
        plot.overlay_plot([("a", log), ("b", still)], "pitch", tmp_path / "bad.png")


def test_display_units():
    assert plot.display("pitch", [math.pi / 12]) == pytest.approx([15.0])
    assert plot.display("z", [-2.25]) == pytest.approx([2.25])
    assert plot.display("x", [0.75]) == pytest.approx([0.75])
    assert [plot.axis_label(a) for a in ("yaw", "z", "y")] == ["yaw (deg)", "altitude (m)",
                                                               "y (m)"]


def test_run_name_from_sidecar_or_stem(log, tmp_path):
    assert plot.run_name(log) == "pitch-step"
    bare = tmp_path / "bare.csv"
    bare.write_text("t_s,x_m\n0,0\n1,1\n")
    assert plot.run_name(bare) == "bare"
