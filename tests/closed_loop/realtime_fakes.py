"""What the real-time tests fly against besides the emulated board: a load cell at hover
thrust, and the board's armed flag."""

import time

import numpy as np


class FakeCell:
    """A load cell at hover thrust with chosen noise, that can go silent."""

    def __init__(self, noise=0.0, silent_after=None):
        self.rng = np.random.default_rng(1)
        self.noise = noise
        self.silent_after = silent_after
        self.t0 = time.monotonic()
        self.last = None
        self.reads = 0

    def read(self):
        self.reads += 1
        now = time.monotonic()
        if self.silent_after is None or now - self.t0 < self.silent_after:
            w = np.array([0, 0, -1.2 * 9.80665, 0, 0, 0]) + self.noise * self.rng.standard_normal(6)
            self.last = (w, now)
        return self.last

    def close(self):
        pass


def armed(client):
    return bool(client.request("STATUS")["flags"] & 1)
