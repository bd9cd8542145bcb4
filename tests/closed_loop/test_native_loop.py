"""The lockstep loop's native fast path (loop/native.py) against the general Python path: the
same run flown both ways writes the same log byte for byte and the same sidecar (but for the
wall-clock figures), ends the same way and leaves the same state; runs that need a Python hook
on every step take the general path; the pieces the kernel duplicates (cell format, setpoint
change steps, telemetry table) agree with the Python they mirror."""

import json
import math
import struct

import numpy as np
import pytest

from quadhil import _dynamics, protocol, scenario
from quadhil.loop import native, telemetry
from quadhil.loop.hil_frame import StateOutOfRange
from quadhil.loop.lockstep import LockstepRun
from quadhil.vehicle import sensors
from quadhil.vehicle.sensors import BaroModel, ImuModel


def sensors_acc_at_rest():
    """The level chip at rest: +1 g on its z axis."""
    return sensors.R_MOUNT @ (-sensors.G_N)


def isa(z):
    return sensors.isa_pressure_pa(sensors.FIELD_ELEVATION_M - z)

WALL_KEYS = {"wall_s", "realtime_factor", "started_at"}   # the wall clock's, not the flight's


def without_wall(meta):
    if isinstance(meta, dict):
        return {k: without_wall(v) for k, v in meta.items() if k not in WALL_KEYS}
    return meta


def fly_both(elf, tmp_path, sc, **kw):
    """(path taken, result or error, log bytes, sidecar) for native and general runs."""
    out = []
    for on in (True, False):
        log = tmp_path / f"{'native' if on else 'general'}.csv"
        progress: list[tuple[int, int]] = []
        run = LockstepRun(elf, sc, log, native=on, progress=lambda k, n, p=progress: p.append((k, n)),
                          **kw)
        try:
            result = run.run()
        except Exception as e:      # noqa: BLE001 -- the two paths must end alike
            result = e
        meta = json.loads(log.with_suffix(".json").read_text())
        out.append((run.general_path_reason, result, log.read_bytes(), meta, progress))
    return out


def assert_same(a, b, tmp_path):
    (_, ra, log_a, meta_a, prog_a), (_, rb, log_b, meta_b, prog_b) = a, b
    assert log_a == log_b
    # The sidecar names its own log (the two runs write different files).
    meta_b = json.loads(json.dumps(meta_b).replace("general.csv", "native.csv"))
    assert without_wall(meta_a) == without_wall(meta_b)
    assert prog_a == prog_b
    if isinstance(ra, Exception):
        assert type(ra) is type(rb) and str(ra) == str(rb).replace("general.csv", "native.csv")
    else:
        assert ra.steps == rb.steps
        np.testing.assert_array_equal(ra.final_state, rb.final_state)
        assert ra.telemetry == rb.telemetry
        assert ra.emulator["cycles"] == rb.emulator["cycles"]
        assert ra.emulator["uart"] == rb.emulator["uart"]


def test_x_step_native_and_general_paths_write_the_same_log(elf, tmp_path):
    a, b = fly_both(elf, tmp_path, scenario.step("x"))
    assert a[0] is None and b[0] == "native off"
    assert_same(a, b, tmp_path)
    assert a[1].breakdown["dynamics"] > 0 and a[1].breakdown["emulator"] > 0


def test_latency_cut_wind_and_load_cell_noise_on_the_native_path(elf, tmp_path):
    sc = scenario.step("pitch")
    sc = sc.with_(seed=5, disturbances=sc.disturbances.__class__(
        **{**vars(sc.disturbances), "latency": 0.024, "hil_cut": 3.5, "wind": (0.4, -0.2, 0.0),
           "loadcell_noise": 0.02, "loadcell_bias": (0.01, 0, 0, 0, 0.002, 0)}))
    a, b = fly_both(elf, tmp_path, sc)
    assert a[0] is None
    assert_same(a, b, tmp_path)
    header, *rows = a[2].decode().splitlines()
    hil = header.split(",").index("fw_hil_frames")
    frames = [int(r.split(",")[hil]) for r in rows if r.split(",")[hil]]
    assert frames[-1] == frames[-2] > 0         # the cut stopped the stream


def test_mocap_with_noise_and_biases_native_and_general_write_the_same_log(elf, tmp_path):
    """The MPU-6050 and MS5611 fed from the plant natively: the same doubles as the Python
    models, their noise drawn from the same generators in the same order."""
    imu = dict(noise_gyro=0.005, noise_acc=0.05, bias_gyro=(0.002, -0.001, 0.003),
               bias_acc=(0.05, -0.02, 0.1), seed=4, temp_c=31.0)
    out = []
    for on in (True, False):
        log = tmp_path / f"{'native' if on else 'general'}.csv"
        run = LockstepRun(elf, scenario.step("x"), log, native=on, source="mocap",
                          imu=ImuModel(**imu), baro=BaroModel(noise_pa=2.0, seed=9))
        out.append((run.general_path_reason, run.run(), log.read_bytes(),
                    json.loads(log.with_suffix(".json").read_text()), []))
    assert out[0][0] is None and out[1][0] == "native off"
    assert_same(*out, tmp_path)
    header, *rows = out[0][2].decode().splitlines()     # the whole flight
    assert len(rows) == round(scenario.step("x").duration / 0.008)


def test_onboard_z_step_native_and_general_write_the_same_log(elf, tmp_path):
    a, b = fly_both(elf, tmp_path, scenario.step("z").with_(seed=2), source="onboard")
    assert a[0] is None
    assert_same(a, b, tmp_path)


def test_a_run_leaving_the_frame_range_stops_alike(elf, tmp_path):
    a, b = fly_both(elf, tmp_path, scenario.hover(6.0), plant_params={"mass": 10.0})
    assert a[0] is None
    assert isinstance(a[1], StateOutOfRange)
    assert_same(a, b, tmp_path)
    assert a[3]["status"] == "failed" and a[3]["rows"] < 750


def test_a_schedule_with_setpoint_changes_off_the_step_grid(elf, tmp_path):
    sp = scenario.hover(1.0).schedule[0][1]
    sc = scenario.hover(4.0).with_(schedule=[(0.0, sp), (0.9973, sp.__class__(
        **{**vars(sp), "z": sp.z - 0.3})), (2.0, sp), (2.5 + 1e-9, sp.__class__(
            **{**vars(sp), "yaw": 0.2}))])
    a, b = fly_both(elf, tmp_path, sc)
    assert a[0] is None
    assert_same(a, b, tmp_path)


@pytest.mark.parametrize("kw, reason", [
    ({"live": object()}, "live view"), ({"on_step": print}, "on_step"), ({"pace": 2.0}, "paced"),
    ({"rc_schedule": print}, "RC schedule"),
    ({"drop": 0.1}, "HIL frame drops"), ({"jitter_cycles": 7}, "HIL jitter"),
    ({"gust": 0.5}, "gusts")])
def test_runs_with_a_per_step_hook_take_the_general_path(kw, reason):
    d = scenario.step("x").disturbances
    hooked = d.__class__(**{**vars(d), "drop": kw.pop("drop", 0.0),
                            "gust_std": kw.pop("gust", 0.0)})
    args = dict(live=None, on_step=None, pace=None, rc_schedule=None, disturbances=d,
                jitter_cycles=0)
    assert native.general_path_reason(**args) is None
    assert native.general_path_reason(**{**args, "disturbances": hooked, **kw}) == reason


def test_mocap_runs_are_native_and_rc_schedule_runs_general(elf, tmp_path):
    run = LockstepRun(elf, scenario.step("x"), tmp_path / "m.csv", source="mocap")
    assert run.general_path_reason is None and run.loop.native.imu is run.imu
    run.emu.close()
    run.log.close()
    run = LockstepRun(elf, scenario.step("x"), tmp_path / "r.csv", rc_schedule=lambda t: None)
    assert run.general_path_reason == "RC schedule" and run.loop.native is None
    run.emu.close()
    run.log.close()


def test_noise_drawn_a_segment_at_a_time_is_what_measure_draws():
    a, b = ImuModel(noise_gyro=0.01, noise_acc=0.1, seed=3), ImuModel(noise_gyro=0.01,
                                                                       noise_acc=0.1, seed=3)
    baro_a, baro_b = BaroModel(seed=5), BaroModel(seed=5)
    imu_bytes, baro_bytes = native.noise_draws(a, baro_a, 7)
    drawn = np.frombuffer(imu_bytes).reshape(7, 6)
    q = np.array([1.0, 0.0, 0.0, 0.0])
    for k in range(7):
        gyro, acc = b.measure((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), q)
        np.testing.assert_array_equal(gyro, 0.01 * drawn[k, :3])
        np.testing.assert_array_equal(acc, sensors_acc_at_rest() + 0.1 * drawn[k, 3:])
        assert baro_b.measure(0.0) == isa(0.0) + baro_b.noise_pa * np.frombuffer(baro_bytes)[k]
    assert native.noise_draws(ImuModel(), None, 5) == (b"", b"")


def test_cells_are_formatted_as_python_formats_them():
    rng = np.random.default_rng(3)
    values = list(rng.standard_normal(2000) * 10.0 ** rng.integers(-12, 12, 2000))
    values += [0.0, -0.0, 1.0, 0.5, 2.5, 1e-5, 123456.5, 1234565.0, 9.999995, 9.9999949,
               1e16, 1e-320, 5e-324, 1.7976931348623157e308, math.inf, -math.inf, math.nan,
               -math.nan, 0.1 + 0.2, 11.000000000000002, 0.008 * 1375 + 0.008]
    for v in values:
        assert _dynamics.format_cell(v, 6) == f"{v:.6g}", v
        assert _dynamics.format_cell(v, 10) == f"{v:.10g}", v


def test_change_steps_are_the_steps_where_setpoint_at_changes():
    rng = np.random.default_rng(1)
    sp = scenario.hover(1.0).schedule[0][1]
    for dt in (0.008, 0.004, 1 / 125, 0.01):
        times = sorted(rng.uniform(0, 5, 6)) + [2 * dt, 3.0, 10 * dt]
        sched = [(0.0, sp)] + [(t, sp.__class__(**{**vars(sp), "z": -float(i)}))
                               for i, t in enumerate(times)]
        sc = scenario.hover(5.0).with_(schedule=sched)
        n = round(5.0 / dt)
        got = native.change_steps(sched, dt, n)
        changes = {k for k in range(1, n) if sc.setpoint_at(k * dt) != sc.setpoint_at((k - 1) * dt)}
        assert changes <= got
        assert all(0 < k < n for k in got)


def test_the_telemetry_table_reads_the_fields_the_python_row_reads():
    msg = protocol.load()["QH_TELEMETRY"]
    fields, columns = native.telemetry_layout(msg)
    rng = np.random.default_rng(2)
    scalars = [f for f in msg.out.fields if f.count == 1]
    for _ in range(50):
        payload = rng.integers(0, 256, msg.out.size, dtype=np.uint8).tobytes()
        values = msg.out.unpack(payload)
        direct = [struct.unpack_from("<" + code, payload, off)[0] for off, code in fields]
        assert direct == [values[f.name] for f in scalars]
        from_table = [sum(direct[i] for i in idx) * s if s is not None else
                      sum(direct[i] for i in idx) for idx, s in columns]
        assert from_table == telemetry.telemetry_row(values)
