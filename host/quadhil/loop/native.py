"""The lockstep loop's fast path: ClosedLoop.run's per-step sequence in native code
(quadhil._dynamics.LockstepKernel, host/dynamics/src/lockstep_kernel.cpp), called once per
segment of steps between the events Python must see, not once per step.

A run takes it when no step needs a Python hook (`general_path_reason` is None): no live view,
no on_step callback, no pacing, no RC schedule, no HIL frame drops or jitter (their seeded
draws are numpy's, one at a time between other draws), no gusts (likewise). Link latency, a
link cut and the board's own sensors fed from the plant (the MPU-6050 and MS5611 of the mocap /
onboard sources: their models' arithmetic in host/dynamics/src/onboard_sensors.cpp, their
noise drawn from the models' own generators a segment at a time) are done natively. A segment ends at every
setpoint change, after every progress report's step (one a second of emulated time, so the log
still reaches the disk at least once per wall second) and at the end of the run. Everything
the kernel writes is what the general path writes, byte for byte (tests/closed_loop/
test_native_loop.py flies both and compares the logs); everything it is given comes from
protocol.toml through the Python objects the general path uses."""

from __future__ import annotations

import math
import struct
from typing import TYPE_CHECKING

import numpy as np

from quadhil import _dynamics, protocol
from quadhil.board.msp import request_frame
from quadhil.loop import telemetry
from quadhil.loop.runlog import csv_cells
from quadhil.vehicle import sensors
from quadhil.vehicle.sensors import BaroModel, ImuModel

if TYPE_CHECKING:
    from quadhil.loop.core import ClosedLoop
    from quadhil.loop.links import EmulatorLink
    from quadhil.vehicle.plant import SimPlant

Stop = _dynamics.KernelStop


def general_path_reason(*, live, on_step, pace, rc_schedule, disturbances,
                        jitter_cycles: int, probe=None) -> str | None:
    """Why a lockstep run needs Python on every step, or None when it can take the fast path."""
    d = disturbances
    for reason, needed in (("live view", live is not None), ("on_step", on_step is not None),
                           ("paced", bool(pace)), ("state probe", probe is not None),
                           ("RC schedule", rc_schedule is not None), ("HIL frame drops", bool(d.drop)),
                           ("HIL jitter", jitter_cycles != 0), ("gusts", bool(d.gust_std))):
        if needed:
            return reason
    return None


def change_steps(schedule, dt: float, n: int) -> set[int]:
    """The steps 0 < k < n at which the setpoint schedule may change: the first k with
    t0 <= k * dt, the very comparison Scenario.setpoint_at makes, for each entry's t0."""
    out = set()
    for t0, _ in schedule:
        k = max(0, math.ceil(t0 / dt))
        while k > 0 and t0 <= (k - 1) * dt:
            k -= 1
        while t0 > k * dt:
            k += 1
        if 0 < k < n:
            out.add(k)
    return out


def telemetry_layout(msg) -> tuple[list[tuple[int, str]], list[tuple[list[int], float | None]]]:
    """QH_TELEMETRY's scalar fields as (offset, struct code) and telemetry.COLUMNS as (field
    indices, scale): the kernel's copy of the table the general path reads."""
    fields, index, offset = [], {}, 0
    for f in msg.out.fields:
        code = protocol.TYPE_CODES[f.type]
        if f.count == 1:
            index[f.name] = len(fields)
            fields.append((offset, code))
        offset += struct.calcsize("<" + code) * f.count
    scale = protocol.load().scale
    columns = [([index[name] for name in names], scale[s] if s else None)
               for names, s in telemetry.COLUMNS]
    return fields, columns


def imu_params(imu: ImuModel) -> dict:
    """The IMU model's parameters for the kernel (its measure() arithmetic's inputs)."""
    return {"mount": sensors.R_MOUNT.ravel().tolist(), "gravity_n": sensors.G_N.tolist(),
            "bias_gyro": imu.bias_gyro.tolist(), "bias_acc": imu.bias_acc.tolist(),
            "noise_gyro": imu.noise_gyro, "noise_acc": imu.noise_acc, "temp_c": imu.temp_c}


def baro_params(baro: BaroModel) -> dict:
    """The barometer model's, with the standard atmosphere's constants."""
    return {"p0_pa": sensors.ISA_P0_PA, "t0_k": sensors.ISA_T0_K,
            "lapse_k_per_m": sensors.ISA_LAPSE_K_PER_M, "exponent": sensors.ISA_EXPONENT,
            "field_elevation_m": baro.field_elevation_m, "noise_pa": baro.noise_pa,
            "temp_c": baro.temp_c}


def noise_draws(imu: ImuModel | None, baro: BaroModel | None, steps: int) -> tuple[bytes, bytes]:
    """The standard normal draws `steps` calls of the models' measure() would make, from their
    generators, in their order: the same values (numpy's generator fills an array as it draws
    one value after another)."""
    def draw(rng, per_step: int) -> bytes:
        return rng.standard_normal(steps * per_step).tobytes() if per_step else b""
    return (draw(imu.rng, 3 * bool(imu.noise_gyro) + 3 * bool(imu.noise_acc)) if imu else b"",
            draw(baro.rng, int(bool(baro.noise_pa))) if baro else b"")


class NativeSteps:
    """The fast path of one LockstepRun: its emulator, plant, HIL encoder and the board's
    sensors fed from the plant."""

    def __init__(self, link: EmulatorLink, vehicle: SimPlant, imu: ImuModel | None = None,
                 baro: BaroModel | None = None) -> None:
        self.link, self.vehicle = link, vehicle
        self.imu, self.baro = imu, baro

    def _kernel(self, loop: ClosedLoop) -> _dynamics.LockstepKernel:
        enc, matcher = loop.encoder, self.link.matcher
        # The kernel writes the frame as a sequence byte and twelve int16 LSBs.
        assert enc.fmt.format == "<B" + "h" * len(enc.wire_index), enc.fmt.format
        fields, columns = telemetry_layout(matcher.telemetry)
        handle, step_io, uart_read, mpu6050_set, ms5611_set = self.link.emu.native_entry()
        dist = loop.sc.disturbances
        kernel = _dynamics.LockstepKernel(
            plant=self.vehicle.plant, handle=handle, step_io=step_io, uart_read=uart_read,
            cycles=self.link.cycles, dt=loop.dt, telemetry_every=loop.telemetry_every,
            telemetry_request=request_frame("QH_TELEMETRY"),
            delay_steps=round(dist.latency / loop.dt),
            cut_t=None if dist.hil_cut is None else float(dist.hil_cut),
            motor_min_us=float(self.vehicle.motor_min), hil_id=enc.id,
            hil_wire_index=enc.wire_index, hil_inv_lsb=enc.inv_lsb,
            telemetry_id=matcher.telemetry.id, telemetry_size=matcher.telemetry.out.size,
            telemetry_fields=fields, telemetry_columns=columns, state=self.vehicle.state,
            seq=enc.seq, resting=self.vehicle.resting,
            telemetry=(matcher.telemetry.out.pack(matcher.latest)
                       if matcher.latest is not None else None),
            fresh=matcher.fresh,
            imu=imu_params(self.imu) if self.imu else None,
            baro=baro_params(self.baro) if self.baro else None,
            mpu6050_set=mpu6050_set, ms5611_set=ms5611_set)
        kernel.parser_buffer = bytes(matcher.parser.buf)
        kernel.bad_checksums = matcher.parser.bad_checksums
        return kernel

    def run(self, loop: ClosedLoop, n: int) -> np.ndarray:
        """ClosedLoop.run(n) on the fast path."""
        per_second = max(1, round(1.0 / loop.dt))
        ends = sorted({min(k + 1, n) for k in range(0, n, per_second)}
                      | change_steps(loop.sc.schedule, loop.dt, n) | {n})
        kernel = self._kernel(loop)
        self._handed = 0            # the kernel's rows already in the log
        sp_prev = None
        k0 = 0
        loop.clock.start()
        try:
            for k1 in ends:
                if k1 <= k0:
                    continue
                sp = loop.sc.setpoint_at(loop.clock.begin(k0))
                first = b""
                if sp != sp_prev:
                    first = request_frame("QH_SETPOINT", sp.msp())
                    sp_prev = sp
                kernel.set_noise(*noise_draws(self.imu, self.baro, k1 - k0))
                stop = kernel.run(k0, k1, first, csv_cells(sp.row()))
                self._hand_over(kernel, loop)
                if stop != Stop.done:
                    self._raise(stop, kernel, loop)
                if loop.progress and (k1 - 1) % per_second == 0:
                    loop.progress(k1 - 1, n)
                k0 = k1
        finally:
            self._hand_over(kernel, loop)
            self._sync(kernel, loop)
        if loop.progress:
            loop.progress(n, n)
        return self.vehicle.state

    def _hand_over(self, kernel, loop: ClosedLoop) -> None:
        """The rows and the frames other than telemetry the kernel collected so far."""
        rows, self._handed = kernel.rows - self._handed, kernel.rows
        if rows:
            loop.log.rows_text(kernel.take_rows(), rows, kernel.last_t)
        self.link.matcher.unmatched.extend(kernel.take_unmatched())
        loop.steps = kernel.steps

    def _sync(self, kernel, loop: ClosedLoop) -> None:
        """Back into the Python objects: what the general path would have left in them."""
        matcher = self.link.matcher
        self.vehicle.state = kernel.state
        self.vehicle.resting = kernel.resting
        loop.encoder.seq = kernel.seq
        matcher.parser.buf = bytearray(kernel.parser_buffer)
        matcher.parser.bad_checksums = kernel.bad_checksums
        if kernel.telemetry is not None:
            matcher.latest = matcher.telemetry.out.unpack(kernel.telemetry)
        matcher.fresh = kernel.fresh
        loop.board_s += kernel.board_s
        loop.vehicle_s += kernel.vehicle_s

    def _raise(self, stop, kernel, loop: ClosedLoop) -> None:
        """The error the general path raises at the step the kernel stopped at."""
        t = loop.clock.begin(kernel.steps)
        if stop == Stop.out_of_range:
            loop._encode(kernel.sent, t)
        elif stop == Stop.emulator_error:
            self.link.emu.check_status(kernel.emulator_status)
        elif stop == Stop.bad_telemetry:
            self.link.matcher.telemetry.out.unpack(kernel.bad_payload)
        raise AssertionError(f"the native loop stopped ({stop}) where the general path goes on")
