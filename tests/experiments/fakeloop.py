"""A stand-in for the firmware-in-the-loop run: a deterministic PID loop on a drag-damped double
integrator, written as a real run log (runlog.COLUMNS + JSON sidecar). It depends on the task's
gains for the axis's loop and on the drag parameter of the axis, the way the real loop does, so
sweeps show a trend and tuning has something to find; it needs no firmware and runs in ms."""

from __future__ import annotations

import math

from quadhil import protocol
from quadhil.experiments import AXIS_LOOP, PARAM_AXIS, plant_defaults
from quadhil.loop.runlog import AXIS_COLUMNS, COLUMNS, RunLog

# Natural frequency of the loop at the default kp (rad/s): attitude loops fast, position slow.
WN0 = {"roll": 6.0, "pitch": 6.0, "yaw": 4.0, "z": 1.6, "x": 1.2, "y": 1.2}
DRAG_OF = {axis: name for name, axis in PARAM_AXIS.items() if name[0] in "kc"}


def fake_runner(task, log_path):
    sc = task.scenario
    axis = sc.step_axis
    loop = AXIS_LOOP[axis]
    lp = protocol.load().loops[protocol.load().loop_index(loop)]
    g = {k: float(lp[k]) for k in ("kp", "ki", "kd", "i_limit", "out_limit")}
    g.update(task.gains.get(loop, {}))
    defaults = plant_defaults()
    drag_name = DRAG_OF[axis]
    drag = task.plant_params.get(drag_name, defaults[drag_name])
    a = WN0[axis] ** 2 / lp["kp"]                   # plant gain: default kp -> WN0
    damp = 2.0 * drag / defaults[drag_name] if defaults[drag_name] else 0.0
    state_col, sp_col = AXIS_COLUMNS[axis]
    dt = task.dt
    n = round(sc.duration / dt)
    y = v = integ = 0.0
    meta = {"kind": "fake", "scenario": sc.name, "step_axis": axis, "step_size": sc.step_size,
            "duration_s": sc.duration, "seed": sc.seed, "dt_s": dt,
            "plant_overrides": dict(task.plant_params), "gain_overrides": dict(task.gains)}
    with RunLog(log_path, meta) as log:
        for k in range(n):
            t = k * dt
            sp = sc.setpoint_at(t)
            target = sp.z if axis == "z" else getattr(sp, axis)
            e = target - y
            integ = min(max(integ + e * dt, -g["i_limit"] / max(g["ki"], 1e-9)),
                        g["i_limit"] / max(g["ki"], 1e-9))
            u = g["kp"] * e + g["ki"] * integ - g["kd"] * v
            u = min(max(u, -g["out_limit"] * 4), g["out_limit"] * 4)
            acc = a * u - damp * v
            v += acc * dt
            y += v * dt
            if not math.isfinite(y):
                raise RuntimeError("fake loop diverged")
            row = dict.fromkeys(COLUMNS, 0.0)
            row.update({c: None for c in COLUMNS if c.startswith("fw_")})
            spr = dict(zip(["sp_mode", "sp_x_m", "sp_y_m", "sp_z_m", "sp_roll_rad",
                            "sp_pitch_rad", "sp_yaw_rad"], sp.row()))
            row.update(spr)
            row["t_s"] = t + dt
            row[state_col] = y
            log.row([row[c] for c in COLUMNS])
    return {"sim_s": n * dt}


def broken_runner(task, log_path):
    """Fails for one value, like a run the firmware refuses."""
    if task.plant_params.get("kx") == 5.0:
        raise RuntimeError("the firmware refused to arm")
    return fake_runner(task, log_path)

