"""A pilot on the RC sticks (setpoint_source rc) in the emulated loop: the emulated PPM receiver
driven by an rc_schedule, the runner's own QH_ARM skipped (arm="none"). The firmware's stick
commands (firmware/README.md): throttle low + yaw right held 1 s arms, + yaw left disarms,
AUX1 high arms; the throttle maps 1000..2000 us to altitude 0..2.5 m; losing RC while it is
the setpoint source is a failsafe."""

import numpy as np

from quadhil.analysis import metrics
from quadhil import protocol, scenario
from quadhil.loop.lockstep import LockstepRun

P = protocol.load()
RC = P.raw["rc"]
FLAGS = P.enum("flags")
MOTOR_MIN = P.raw["board"]["motor_min_us"]
LOW, MID, HIGH = 1000, 1500, 2000
ALT = 1.0                                           # m, commanded by the throttle
THROTTLE = round(1000 + 1000 * ALT / (RC["alt_max"] / 1000))   # 1400 us


def channels(roll=MID, pitch=MID, yaw=MID, throttle=LOW, aux1=LOW):
    return [roll, pitch, yaw, throttle, aux1, LOW, LOW, LOW]


def fly(elf, tmp_path, duration, rc_schedule):
    log = tmp_path / "rc.csv"
    result = LockstepRun(elf, scenario.hover(duration), log, setpoint_source="rc", arm="none",
                         rc_schedule=rc_schedule).run()
    t, z = metrics.load_trace(log, value_col="z_m")
    motors = np.column_stack([metrics.load_trace(log, value_col=f"m{i}_us")[1]
                              for i in range(1, 5)])
    tf, flags = metrics.load_trace(log, value_col="fw_flags")
    return result, t, z, motors, tf, flags.astype(int)


def test_stick_arm_climb_and_stick_disarm(elf, tmp_path):
    def sticks(t):
        if 0.5 <= t < 2.0:
            return channels(yaw=HIGH)                # arm: throttle low, yaw right, > 1 s
        if 2.5 <= t < 13.0:
            return channels(throttle=THROTTLE)       # climb to ALT
        if 14.0 <= t < 15.5:
            return channels(yaw=LOW)                 # disarm: throttle low, yaw left, > 1 s
        return channels()

    result, t, z, motors, tf, flags = fly(elf, tmp_path, 17.0, sticks)
    armed = (flags >> FLAGS["armed"]) & 1
    assert not armed[tf < 1.4].any(), "armed before the 1 s hold"
    assert armed[(tf > 1.6) & (tf < 14.0)].all()
    assert np.all(motors[t < 1.4] <= MOTOR_MIN)
    assert np.all(motors[(t > 1.6) & (t < 14.0)] > MOTOR_MIN)
    # climbed to the commanded altitude (z down): within 5 cm from 9.5 s after the throttle
    sel = (t >= 12.0) & (t < 13.0)
    assert np.max(np.abs(-z[sel] - ALT)) <= 0.05, f"altitude {-z[sel].min():.3f} m"
    # the disarm hold: motors at minimum from 1 s (+ a control period) after it began, to the end
    assert np.all(motors[t >= 15.1] <= MOTOR_MIN)
    assert not armed[tf >= 15.1].any()
    assert not result.telemetry["flags"] & 1 << FLAGS["failsafe"]
    assert result.telemetry["setpoint_source"] == P.enum("setpoint_source")["rc"]


def test_rc_loss_in_flight_is_a_failsafe(elf, tmp_path):
    loss_at = 4.0

    def sticks(t):
        if t >= loss_at:
            return None                              # the receiver's signal is gone
        if t < 0.5:
            return channels()
        return channels(aux1=HIGH, throttle=LOW if t < 1.0 else THROTTLE)   # AUX1 arms

    result, t, z, motors, tf, flags = fly(elf, tmp_path, 6.0, sticks)
    armed = (flags >> FLAGS["armed"]) & 1
    assert armed[(tf > 0.7) & (tf < loss_at)].all(), "AUX1 high should arm"
    assert -z[t < loss_at].min() > 0.3, "it should be climbing when the signal goes"
    at_min = np.all(motors <= MOTOR_MIN, axis=1) & (t >= loss_at)
    first = t[np.argmax(at_min)]
    assert at_min.any() and first - loss_at <= RC["loss_ms"] / 1000 + 0.150, \
        f"motors at minimum {first - loss_at:.3f} s after the loss"
    assert np.all(at_min[t >= first])
    failsafe = (flags >> FLAGS["failsafe"]) & 1
    assert failsafe[tf >= first + 0.05].all() and not failsafe[tf < loss_at].any()
    assert not result.telemetry["flags"] & 1 << FLAGS["armed"]
    assert result.telemetry["failsafe_count"] == 1
