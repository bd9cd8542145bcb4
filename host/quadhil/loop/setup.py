"""The set-up conversation of a closed loop, before the flight: boot, gains, configuration,
first setpoint, arming and rotor spool-up. The HIL state keeps streaming every step meanwhile
(the firmware's link-loss failsafe needs it), so each request rides along with a state frame and
its reply is awaited a bounded number of steps."""

from __future__ import annotations

from typing import Callable

from quadhil import protocol
from quadhil.board import config, gains
from quadhil.board.msp import request_frame
from quadhil.board.replies import Reply
from quadhil.loop.core import BoardLink, Clock, RunError

REPLY_TIMEOUT_S = 0.2   # a set-up reply (QH_SET_CONFIG acks in ~17 ms)
ARM_TIMEOUT_S = 0.5     # the arm acknowledgement


class SetupSession:
    def __init__(self, link: BoardLink, clock: Clock, dt: float,
                 keepalive: Callable[[], bytes]) -> None:
        self.link, self.clock, self.dt = link, clock, dt
        self.keepalive = keepalive          # the step's HIL state frame
        self.proto = protocol.load()

    def stream(self, steps: int, requests: list[bytes] = (), first: int = 0) -> None:
        """`steps` steps of the HIL stream; requests[i] rides along on step first + i."""
        for k in range(steps):
            extra = requests[k - first] if 0 <= k - first < len(requests) else b""
            self.link.exchange(extra + self.keepalive())
            self.clock.idle()

    def ask(self, name: str, values: dict | None = None,
            timeout: float = REPLY_TIMEOUT_S) -> dict:
        """One request and its reply (an ack gives {})."""
        reply = self.link.matcher.expect(name, request=values)
        req = request_frame(name, values)
        for i in range(round(timeout / self.dt)):
            self.link.exchange((req if i == 0 else b"") + self.keepalive())
            self.clock.idle()
            if reply.done:
                if not reply.ok:
                    raise RunError(f"{self.link.name}: {reply.error} {values or ''}".rstrip())
                return reply.value or {}
        self.link.matcher.cancel(reply)
        raise RunError(f"{self.link.name}: no reply to {name} within {timeout} s")

    def boot(self, overrides: dict[str, dict]) -> dict[str, dict]:
        """Stream through the firmware's boot; once it answers MSP, write the gain overrides
        and read every loop's gains back, one request per step (the board's TX ring holds 128
        bytes: a burst of replies would not fit, and the firmware drops a reply that does not).
        With no override the first step is left empty, as it always was: the logs of such runs
        stay byte-identical. Returns the gains flown."""
        loops = self.proto.loops
        requests = [request_frame("QH_SET_GAINS", {"loop": self.proto.loop_index(n), **g})
                    for n, g in overrides.items()] or [b""]
        requests += [request_frame("QH_GAINS", {"loop": i}) for i in range(len(loops))]
        expected = [self.link.matcher.expect("QH_SET_GAINS") for _ in overrides]
        read: list[Reply] = [self.link.matcher.expect("QH_GAINS", request={"loop": i})
                             for i in range(len(loops))]
        self.stream(round(self.proto.boot_s / self.dt), requests,
                    first=round(self.proto.msp_ready_s / self.dt))
        for r in expected + read:
            self.link.matcher.cancel(r)
            if r.failure == "refused":
                try:
                    locked = self.ask("QH_LOCK", {"lock": self.proto.enum("lock")["status"],
                                                  "key": 0})["locked"]
                except RunError:        # a firmware without the lock
                    locked = False
                raise RunError(f"the firmware refused {r.name} during set-up" + (
                    ": the board's config lock is on (`quadhil lock off` to allow it)"
                    if locked else ""))
        flown = [r.value for r in read if r.ok]
        if len(flown) != len(loops):
            raise RunError(f"the firmware answered {len(flown)} of {len(loops)} gain requests "
                           "during set-up")
        return {loops[g["loop"]]["name"]: {k: g[k] for k in gains.GAIN_KEYS} for g in flown}

    def configure(self, source: str | None, setpoint_source: str | None) -> tuple[dict, dict]:
        """QH_CONFIG, QH_SET_CONFIG with the chosen sources (None: unchanged), QH_CONFIG again
        to verify. Returns (before, after)."""
        before = self.ask("QH_CONFIG")
        want = config.with_choices(before, source=source, setpoint_source=setpoint_source)
        if want != before:
            self.ask("QH_SET_CONFIG", want)
        after = self.ask("QH_CONFIG")
        if after != want:
            raise RunError(f"the board reports config {after} after QH_SET_CONFIG {want}")
        return before, after

    def arm(self, setpoint_msp: dict) -> None:
        """The first setpoint, then QH_ARM; the board must report itself armed."""
        self.ask("QH_SETPOINT", setpoint_msp)
        if self.ask("QH_ARM", {"arm": 1}, ARM_TIMEOUT_S)["armed"] != 1:
            raise RunError("the firmware refused to arm")
