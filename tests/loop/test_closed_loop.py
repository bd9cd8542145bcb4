"""ClosedLoop's per-step sequence against fakes: a board link that records what it is sent and
answers as a scripted board would, a vehicle whose state is a known function of the step, and a
lockstep clock. No firmware boots, so each test takes milliseconds; what the loop sends is read
back with the host's own MSP parser and decoded with protocol.toml's layouts."""

from __future__ import annotations

import csv
from dataclasses import replace

import numpy as np
import pytest

from quadhil import protocol, scenario
from quadhil.board.msp import FrameParser, encode
from quadhil.board.replies import ReplyMatcher
from quadhil.loop.core import ClosedLoop
from quadhil.loop.hil_frame import HilFrameEncoder, StateOutOfRange
from quadhil.loop.runlog import COLUMNS, RunLog

DT = 0.008
P = protocol.load()
HIL, SETPOINT, TELEMETRY = (P[n] for n in ("QH_HIL_STATE", "QH_SETPOINT", "QH_TELEMETRY"))
MOTORS = np.array([1500.0, 1510.0, 1520.0, 1530.0])


class FakeLink:
    """Records each step's bytes; answers a telemetry request in the same exchange, as the
    board does within a step."""
    name = "fake"

    def __init__(self) -> None:
        self.matcher = ReplyMatcher()
        self.sent: list[list[tuple[int, bytes]]] = []
        self.telemetry = {f.name: 0 if f.count == 1 else [0] * f.count
                          for f in TELEMETRY.out.fields}

    def exchange(self, data: bytes, t: float = 0.0) -> np.ndarray:
        frames = [(cmd, payload) for _, cmd, payload in FrameParser().feed(data)]
        self.sent.append(frames)
        if any(cmd == TELEMETRY.id for cmd, _ in frames):
            self.telemetry["hil_frames"] = len(self.sent)
            reply = encode(TELEMETRY.id, TELEMETRY.out.pack(self.telemetry), direction=b">")
            self.matcher.feed(reply)
        return MOTORS


class RampVehicle:
    """x = 0.01 m per step taken; everything else at rest."""

    def __init__(self) -> None:
        self.state = np.zeros(12)
        self.wrench = np.zeros(6)
        self.steps = 0

    def before_exchange(self, t: float, dt: float) -> None:
        pass

    def after_exchange(self, motors_us, dt: float) -> None:
        self.steps += 1
        self.state = self.state.copy()
        self.state[0] = 0.01 * self.steps


class StepClock:
    def start(self) -> None:
        pass

    def idle(self) -> None:
        pass

    def begin(self, k: int) -> float:
        return k * DT

    def end(self, k: int) -> None:
        pass


def fly(tmp_path, sc: scenario.Scenario, steps: int, **kw):
    link, vehicle = FakeLink(), RampVehicle()
    log = RunLog(tmp_path / "run.csv", {})
    loop = ClosedLoop(link=link, vehicle=vehicle, clock=StepClock(), scenario=sc, log=log,
                      encoder=HilFrameEncoder(), dt=DT, telemetry_every=kw.pop("telemetry_every", 5),
                      rng=np.random.default_rng(kw.pop("seed", 0)), **kw)
    try:
        loop.run(steps)
    finally:
        log.close()
    with (tmp_path / "run.csv").open() as f:
        rows = list(csv.DictReader(f))
    return link, rows


def hil_frames(link: FakeLink) -> list[dict | None]:
    """Per step: the HIL frame's fields (x in m), or None when the step sent none."""
    out = []
    for frames in link.sent:
        hil = [HIL.inp.unpack(p) for cmd, p in frames if cmd == HIL.id]
        assert len(hil) <= 1
        out.append(hil[0] if hil else None)
    return out


def x_of(frame: dict) -> float:
    unit = next(f.unit for f in HIL.inp.fields if f.name == "x")
    return frame["x"] * P.scale[unit]


def test_each_step_sends_the_state_the_vehicle_had_before_it(tmp_path):
    link, rows = fly(tmp_path, scenario.hover(1.0), 10)
    frames = hil_frames(link)
    assert [round(x_of(f), 3) for f in frames] == [0.01 * k for k in range(10)]
    assert [f["seq"] for f in frames] == list(range(10))
    assert len(rows) == 10 and list(rows[0]) == COLUMNS
    assert [float(r["t_s"]) for r in rows] == pytest.approx([DT * (k + 1) for k in range(10)])
    assert [float(r["x_m"]) for r in rows] == pytest.approx([0.01 * (k + 1) for k in range(10)])
    assert rows[0]["m1_us"] == "1500" and rows[0]["m4_us"] == "1530"


def test_latency_delays_the_frames_by_whole_steps(tmp_path):
    sc = replace(scenario.hover(1.0), disturbances=scenario.Disturbances(latency=3 * DT))
    frames = hil_frames(fly(tmp_path, sc, 10)[0])
    assert frames[:3] == [None] * 3
    assert [round(x_of(f), 3) for f in frames[3:]] == [0.01 * k for k in range(7)]


def test_a_cut_link_sends_no_frame_from_the_cut_on(tmp_path):
    sc = replace(scenario.hover(1.0), disturbances=scenario.Disturbances(hil_cut=5 * DT))
    frames = hil_frames(fly(tmp_path, sc, 10)[0])
    assert all(f is not None for f in frames[:5]) and frames[5:] == [None] * 5


def test_drops_follow_the_seeded_draws_and_keep_the_sequence(tmp_path):
    sc = replace(scenario.hover(1.0), disturbances=scenario.Disturbances(drop=0.3))
    frames = hil_frames(fly(tmp_path, sc, 200, seed=7)[0])
    rng = np.random.default_rng(7)
    expected_dropped = [rng.random() < 0.3 for _ in range(200)]
    assert [f is None for f in frames] == expected_dropped
    assert [f["seq"] for f in frames if f] == list(range(200 - sum(expected_dropped)))


def test_the_setpoint_is_sent_when_it_changes_and_only_then(tmp_path):
    sc = scenario.step("x", window=0.1)
    link, rows = fly(tmp_path, sc, round(sc.duration / DT))
    sent = [k for k, frames in enumerate(link.sent) if any(c == SETPOINT.id for c, _ in frames)]
    changes = [k for k in range(len(link.sent))
               if k == 0 or sc.setpoint_at(k * DT) != sc.setpoint_at((k - 1) * DT)]
    assert sent == changes and len(sent) == 2
    assert float(rows[-1]["sp_x_m"]) == pytest.approx(sc.schedule[-1][1].x)


def test_telemetry_is_polled_every_n_steps_and_logged_on_the_step_it_came(tmp_path):
    link, rows = fly(tmp_path, scenario.hover(1.0), 12, telemetry_every=4)
    polled = [k for k, frames in enumerate(link.sent) if any(c == TELEMETRY.id for c, _ in frames)]
    assert polled == [0, 4, 8]
    assert [r["fw_hil_frames"] for r in rows] == ["1", "", "", "", "5", "", "", "", "9", "", "",
                                                 ""]


def test_progress_is_reported_once_per_emulated_second_and_at_the_end(tmp_path):
    calls = []
    fly(tmp_path, scenario.hover(3.0), 300, progress=lambda k, n: calls.append((k, n)))
    assert calls == [(0, 300), (125, 300), (250, 300), (300, 300)]


def test_a_state_out_of_range_names_the_time_and_keeps_the_log(tmp_path):
    class Runaway(RampVehicle):
        def after_exchange(self, motors_us, dt):
            super().after_exchange(motors_us, dt)
            self.state[0] = 40.0 if self.steps >= 3 else 0.0

    link, log = FakeLink(), RunLog(tmp_path / "run.csv", {})
    loop = ClosedLoop(link=link, vehicle=Runaway(), clock=StepClock(), scenario=scenario.hover(1.0),
                      log=log, encoder=HilFrameEncoder(), dt=DT, telemetry_every=5,
                      rng=np.random.default_rng(0))
    with pytest.raises(StateOutOfRange, match=r"state x = 40 .* at t = 0\.024 s; .*run\.csv"):
        loop.run(10)
    log.close()
    assert loop.steps == 3
    assert len((tmp_path / "run.csv").read_text().splitlines()) == 1 + 3
