"""The emulated closed loop, in deterministic lockstep (DESIGN.md, "Lockstep").

One 8 ms step: queue the HIL state frame (and any setpoint / telemetry request) on the emulated
UART0, advance the emulator by exactly the step's cycles, read the four pulse widths from the
timer registers, let the virtual load cell and the 6-DOF dynamics take the step. The host owns
time: no wall clock and no threads, so equal inputs give byte-identical logs."""

from __future__ import annotations

import collections
import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from quadhil.board import msp
from quadhil import protocol
from quadhil.loop import runlog
from quadhil.emulator import Emulator
from quadhil.loop.hil_frame import HilFrameEncoder
from quadhil.loop.live_io import LiveIO
from quadhil.vehicle.plant import make_plant, plant_meta
from quadhil.scenario import Scenario
from quadhil.vehicle.sensors import ImuModel

BOOT_S = 0.3            # firmware start-up (Arduino init, serial, config load) before arming
BOOT_READY_S = 0.1      # the firmware answers MSP from here on
SPOOL_S = 0.5           # after arming the vehicle stays clamped while the rotors spin up
GAIN_KEYS = protocol.load().gain_keys
ARM_TIMEOUT_S = 0.5     # emulated time allowed for the arm acknowledgement
REPLY_TIMEOUT_S = 0.2   # emulated time allowed for a set-up reply (QH_SET_CONFIG acks in ~17 ms)
ARM_MODES = ("host", "none")    # QH_ARM from the runner, or none (the pilot arms by RC)


class RunError(RuntimeError):
    pass


@dataclass
class RunResult:
    log: Path
    steps: int
    sim_s: float
    wall_s: float
    breakdown: dict[str, float]     # wall seconds per part of the step
    emulator: dict
    final_state: np.ndarray
    telemetry: dict = field(default_factory=dict)

    @property
    def realtime_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("inf")


class TelemetryReader:
    """Collects replies from the board's UART0 byte stream."""

    def __init__(self) -> None:
        self.parser = msp.FrameParser()
        self.proto = protocol.load()
        self.tele_id = self.proto["QH_TELEMETRY"].id
        self.latest: dict | None = None
        self.fresh = False
        self.replies: collections.deque = collections.deque(maxlen=32)

    def feed(self, data: bytes) -> None:
        for direction, cmd, payload in self.parser.feed(data):
            if direction == ">" and cmd == self.tele_id:
                self.latest = self.proto["QH_TELEMETRY"].out.unpack(payload)
                self.fresh = True
            else:
                self.replies.append((direction, cmd, payload))

    def take(self) -> dict | None:
        if not self.fresh:
            return None
        self.fresh = False
        return self.latest


def telemetry_row(t: dict | None) -> list:
    if t is None:
        return [None] * len(runlog.FIRMWARE_COLUMNS)
    s = protocol.load().scale
    return [t["flags"], t["roll_sp"] * s["angle"], t["pitch_sp"] * s["angle"],
            t["yaw_sp"] * s["angle"], t["z_sp"] * s["pos"], t["uy"], t["up"], t["ur"], t["uz"],
            t["cycle_us"], t["cycle_max_us"], t["hil_frames"],
            t["rx_bad_crc"] + t["rx_bad_size"] + t["rx_bad_value"]]


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


class LockstepRun:
    def __init__(self, elf: str | Path, scenario: Scenario, log_path: str | Path,
                 dt: float = 0.008, telemetry_hz: float = 25.0, plant_params: dict | None = None,
                 eeprom_path: str | Path | None = None, gains: dict[str, dict] | None = None,
                 progress=None, live=None, pace: float | None = None,
                 on_step=None, imu: ImuModel | None = None, rc_schedule=None,
                 source: str | None = None, setpoint_source: str | None = None,
                 arm: str = "host") -> None:
        """source / setpoint_source (protocol enums; None: leave the board's config alone): set
        with QH_SET_CONFIG during boot and verified by a QH_CONFIG read-back; source mocap or
        onboard needs the MPU-6050 (imu, default ImuModel()). arm "host": the runner arms with
        QH_ARM after boot; "none": it does not (the rc_schedule's sticks or AUX1 arm)."""
        self.elf = Path(elf)
        if not self.elf.exists():
            raise RunError(f"firmware ELF {self.elf} not found: build it with `quadhil build`")
        self.sc = scenario
        self.dt = dt
        self.proto = protocol.load()
        if source is not None and source not in self.proto.enum("source"):
            raise ValueError(f"source must be one of {sorted(self.proto.enum('source'))}, "
                             f"got {source!r}")
        if setpoint_source is not None and setpoint_source not in self.proto.enum("setpoint_source"):
            raise ValueError("setpoint_source must be one of "
                             f"{sorted(self.proto.enum('setpoint_source'))}, got {setpoint_source!r}")
        if arm not in ARM_MODES:
            raise ValueError(f"arm must be one of {ARM_MODES}, got {arm!r}")
        if source in ("mocap", "onboard") and imu is None:
            imu = ImuModel()
        self.source, self.setpoint_source, self.arm = source, setpoint_source, arm
        self.emu = Emulator(str(self.elf), eeprom_path=str(eeprom_path) if eeprom_path else None,
                            mpu6050=imu is not None)
        self.imu = imu                  # the board's MPU-6050, fed from the plant every step
        self.rc_schedule = rc_schedule  # t -> 8 RC pulses [us], None: signal lost; t = 0 pre-flight
        self.cycles = round(dt * self.emu.frequency)
        self.plant = make_plant(scenario, dt, plant_params or {})
        self.encoder = HilFrameEncoder()
        self.tele = TelemetryReader()
        self.tele_every = max(1, round(1.0 / (telemetry_hz * dt)))
        self.rng = np.random.default_rng(scenario.seed)
        self.progress = progress
        self.pace = pace                # None: as fast as possible; else x real time
        self.override = None            # a setpoint from a live viewer replaces the schedule
        self.on_step = on_step          # called with the run after every step (benchmarks)
        self.live_io = LiveIO(live) if live is not None else None
        # Partial overrides complete with the protocol's defaults: QH_SET_GAINS sets all five.
        self.gains = {}
        for name, g in (gains or {}).items():
            lp = self.proto.loops[self.proto.loop_index(name)]
            unknown = set(g) - set(GAIN_KEYS)
            if unknown:
                raise ValueError(f"unknown gain(s) {sorted(unknown)} for loop {name}")
            self.gains[name] = {k: float(g.get(k, lp[k])) for k in GAIN_KEYS}
        self.log = runlog.RunLog(log_path, self._meta(plant_params or {}))

    def _meta(self, plant_params: dict) -> dict:
        from quadhil import __version__
        return {"kind": "lockstep", "scenario": self.sc.name, "step_axis": self.sc.step_axis,
                "step_size": self.sc.step_size, "duration_s": self.sc.duration,
                "schedule": [[t, vars(sp)] for t, sp in self.sc.schedule],
                "free_dof": self.sc.free_dof, "disturbances": vars(self.sc.disturbances),
                "seed": self.sc.seed, "dt_s": self.dt, "firmware": str(self.elf),
                "firmware_sha256": file_sha256(self.elf), "plant": plant_meta(self.plant),
                "gain_overrides": self.gains, "imu": self.imu.meta() if self.imu else None,
                "rc_schedule": self.rc_schedule is not None,
                "source": self.source, "setpoint_source": self.setpoint_source, "arm": self.arm,
                "quadhil_version": __version__, "numpy_version": np.__version__}


    def _onboard_inputs(self, t: float, at_rest: bool = True) -> None:
        """The board's own sensors for the coming step: the MPU-6050 sample from the plant state
        (on the stand only gravity acts) and the RC receiver's pulses at t."""
        if self.imu:
            gyro, acc = self.imu.from_state(self.plant.plant.state, at_rest)
            self.emu.mpu6050_set(gyro, acc, self.imu.temp_c)
        if self.rc_schedule:
            channels = self.rc_schedule(t)
            if channels is not None:
                self.emu.set_rc(channels)
            self.emu.rc_enable(channels is not None)

    def _boot_and_arm(self, state: np.ndarray) -> None:
        """Stream the resting state while the firmware boots, apply the gain overrides and read
        every loop's gains back (one request per step: the board's TX ring holds 128 bytes),
        then set the first setpoint and arm. The vehicle sits clamped on the stand meanwhile."""
        requests = [b"".join(msp.request_frame("QH_SET_GAINS", {"loop": self.proto.loop_index(n), **g})
                             for n, g in self.gains.items())]
        requests += [msp.request_frame("QH_GAINS", {"loop": i}) for i in range(len(self.proto.loops))]
        first = round(BOOT_READY_S / self.dt)
        for k in range(round(BOOT_S / self.dt)):
            extra = requests[k - first] if 0 <= k - first < len(requests) else b""
            self._onboard_inputs(0.0)
            self.emu.step_with_input(self.cycles, 0, extra + self.encoder.encode(state))
            self.tele.feed(self.emu.uart_read(0))
        gains = self.proto["QH_GAINS"]
        for direction, cmd, payload in self.tele.replies:
            if direction == "!":
                raise RunError(f"the firmware refused {self.proto.by_id(cmd).name} during set-up")
        flown = [gains.out.unpack(p) for d, c, p in self.tele.replies if c == gains.id]
        if len(flown) != len(self.proto.loops):
            raise RunError(f"the firmware answered {len(flown)} of {len(self.proto.loops)} "
                           "gain requests during set-up")
        self.log.meta["gains"] = {self.proto.loops[g["loop"]]["name"]:
                                  {k: g[k] for k in GAIN_KEYS} for g in flown}
        self.tele.replies.clear()
        if self.source is not None or self.setpoint_source is not None:
            self._configure(state)
        self.log.write_sidecar()
        if self.arm == "none":
            return
        self._ask("QH_SETPOINT", self.sc.schedule[0][1].msp(), state)
        if self._ask("QH_ARM", {"arm": 1}, state, ARM_TIMEOUT_S)["armed"] != 1:
            raise RunError("the firmware refused to arm")

    def _ask(self, name: str, values: dict | None, state: np.ndarray,
             timeout: float = REPLY_TIMEOUT_S) -> dict:
        """One set-up request and its reply, the resting state streaming meanwhile."""
        m = self.proto[name]
        req = msp.request_frame(name, values)
        for i in range(round(timeout / self.dt)):
            self._onboard_inputs(0.0)
            self.emu.step_with_input(self.cycles, 0, (req if i == 0 else b"")
                                     + self.encoder.encode(state))
            self.tele.feed(self.emu.uart_read(0))
            for direction, cmd, payload in self.tele.replies:
                if cmd == m.id:
                    self.tele.replies.clear()
                    if direction == "!":
                        raise RunError(f"the firmware refused {name} {values or ''}")
                    return m.out.unpack(payload) if m.out else {}
        raise RunError(f"no reply to {name} from the firmware within {timeout} s (emulated); "
                       f"UART0 stats: {self.emu.stats()['uart'][0]}")

    def _configure(self, state: np.ndarray) -> None:
        """QH_CONFIG, QH_SET_CONFIG with the chosen source / setpoint_source, QH_CONFIG again
        to verify; both reads go into the sidecar (config_before, config)."""
        before = self._ask("QH_CONFIG", None, state)
        want = dict(before)
        if self.source is not None:
            want["source"] = self.proto.enum("source")[self.source]
        if self.setpoint_source is not None:
            want["setpoint_source"] = self.proto.enum("setpoint_source")[self.setpoint_source]
        if want != before:
            self._ask("QH_SET_CONFIG", want, state)
        after = self._ask("QH_CONFIG", None, state)
        self.log.meta["config_before"] = before
        self.log.meta["config"] = after
        if after != want:
            raise RunError(f"the board reports config {after} after QH_SET_CONFIG {want}")

    def _spool_up(self, state: np.ndarray) -> None:
        """Armed on the stand: the rotors follow the firmware's commands while the body is held
        at rest, then released at t = 0 (the paper's runs start when the vehicle is let go)."""
        for _ in range(round(SPOOL_S / self.dt)):
            self._onboard_inputs(0.0)
            motors = self.emu.step_with_input(self.cycles, 0, self.encoder.encode(state))
            self.plant.step(motors, self.dt)
            self.plant.plant.body.reset()
        self.tele.feed(self.emu.uart_read(0))

    def run(self) -> RunResult:
        dist = self.sc.disturbances
        n = round(self.sc.duration / self.dt)
        delay = round(dist.latency / self.dt)
        jitter_cycles = round(dist.jitter * self.emu.frequency)
        motor_min = self.proto.raw["board"]["motor_min_us"]
        pending = collections.deque()
        t_emu = t_plant = 0.0
        state = self.plant.state_vector()
        wall0 = time.perf_counter()
        try:
            self._boot_and_arm(state)
            self._spool_up(state)
            wall0 = time.perf_counter()
            sp_prev = None
            resting = True
            for k in range(n):
                t = k * self.dt
                sp = self.override or self.sc.setpoint_at(t)
                data = self.live_io.outgoing(self, t) if self.live_io else b""
                if sp != sp_prev:
                    data += msp.request_frame("QH_SETPOINT", sp.msp())
                    sp_prev = sp
                pending.append(state)
                sent = None
                if dist.hil_cut is not None and t >= dist.hil_cut:
                    pending.clear()
                elif len(pending) > delay:
                    sent = pending.popleft()
                    if dist.drop and self.rng.random() < dist.drop:
                        sent = None
                    else:
                        data += self.encoder.encode(sent)
                poll = k % self.tele_every == 0
                if poll:
                    data += msp.request_frame("QH_TELEMETRY")
                self._onboard_inputs(t, resting)
                a = time.perf_counter()
                if jitter_cycles:
                    j = int(self.rng.integers(0, 2 * jitter_cycles + 1))
                    self.emu.step(j)
                    motors = self.emu.step_with_input(self.cycles - j, 0, data)
                else:
                    motors = self.emu.step_with_input(self.cycles, 0, data)
                self.tele.feed(self.emu.uart_read(0))
                b = time.perf_counter()
                # Disarmed (all four at the minimum command) the vehicle rests on the stand.
                resting = motors.max() <= motor_min
                if not resting:
                    self.plant.step(motors, self.dt)
                    state = self.plant.state_vector()
                c = time.perf_counter()
                t_emu += b - a
                t_plant += c - b
                row = [t + self.dt, *state, *sp.row(), *self.plant.wrench_measured(), *motors,
                       *telemetry_row(self.tele.take())]
                self.log.row(row)
                if self.live_io:
                    self.live_io.incoming(self, row, sent)
                if self.on_step:
                    self.on_step(self)
                if self.pace:
                    ahead = (t + self.dt) / self.pace - (time.perf_counter() - wall0)
                    if ahead > 0:
                        time.sleep(ahead)
                if self.progress and k % 125 == 0:
                    self.progress(k, n)
        finally:
            wall = time.perf_counter() - wall0
            stats = self.emu.stats()
            self.log.close(emulator=stats, wall_s=wall)
            if self.live_io:
                self.live_io.close()
            self.emu.close()
        if self.progress:
            self.progress(n, n)
        return RunResult(self.log.path, n, n * self.dt, wall,
                         {"emulator": t_emu, "dynamics": t_plant,
                          "python": wall - t_emu - t_plant}, stats, state,
                         self.tele.latest or {})
