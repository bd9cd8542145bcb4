"""The time base of a closed loop. Lockstep: time is the step count, the emulator is advanced by
exactly one step per exchange, so nothing waits (optionally paced for a human watching). Wall
clock: each step starts at its due time, and late starts and overruns are counted."""

from __future__ import annotations

import time

import numpy as np


class LockstepClock:
    def __init__(self, dt: float, pace: float | None = None) -> None:
        self.dt = dt
        self.pace = pace            # None: as fast as possible; else x real time
        self.wall0 = time.perf_counter()

    def start(self) -> None:
        self.wall0 = time.perf_counter()

    def idle(self) -> None:
        """Between set-up steps: nothing to wait for."""

    def begin(self, k: int) -> float:
        return k * self.dt

    def end(self, k: int) -> None:
        if self.pace:
            ahead = (k * self.dt + self.dt) / self.pace - (time.perf_counter() - self.wall0)
            if ahead > 0:
                time.sleep(ahead)

    @property
    def wall_s(self) -> float:
        return time.perf_counter() - self.wall0


class WallClock:
    def __init__(self, period: float, steps: int) -> None:
        self.period = period
        self.starts = np.zeros(steps)   # start-time error of each step vs its schedule, s
        self.overruns = 0               # steps whose work took longer than the period
        self.steps = 0
        self.t0 = self.due = time.perf_counter()

    def start(self) -> None:
        self.t0 = time.perf_counter()

    def idle(self) -> None:
        """Between set-up steps: one period."""
        time.sleep(self.period)

    def begin(self, k: int) -> float:
        self.due = self.t0 + k * self.period
        while (now := time.perf_counter()) < self.due:
            time.sleep(min(self.due - now, 0.001))
        self.starts[k] = now - self.due
        self.steps = k + 1
        return k * self.period

    def end(self, k: int) -> None:
        if time.perf_counter() - self.due > self.period:
            self.overruns += 1

    def jitter_us(self) -> dict:
        """Start-time error of the steps flown: mean, p99, max, in us."""
        j = self.starts[:max(self.steps, 1)] * 1e6
        return {"mean": float(j.mean()), "p99": float(np.percentile(j, 99)),
                "max": float(j.max())}
