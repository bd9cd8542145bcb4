"""The one place where the board's MSP replies are matched to what was asked.

Every conversation with a board (the CLI's requests, a closed loop's set-up, the live view's
commands, the telemetry poll) feeds the received bytes to a ReplyMatcher. A reply goes to the
oldest waiter for its message id whose request it answers: a reply carrying a field of the
request (QH_GAINS' loop, QH_TRAJ_POINT's index) must carry the value asked for, so a reply to
another client's request on a shared link is never taken for this one's. QH_TELEMETRY replies
become `latest` telemetry; anything else is kept in a short `unmatched` history (for
diagnostics) and otherwise ignored."""

from __future__ import annotations

import collections
from dataclasses import dataclass
from typing import Callable

from quadhil import protocol
from quadhil.board.msp import FrameParser


@dataclass
class Reply:
    """One awaited reply. `done` once the board answered: `ok` with `value` (the unpacked
    payload; None for an ack; text for a text reply), or refused (`$M!`) or garbled with
    `error` saying which."""
    name: str
    on_done: Callable[["Reply"], None] | None = None
    done: bool = False
    ok: bool = False
    value: object = None
    error: str | None = None
    failure: str | None = None      # "refused" ($M!), "checksum" or "layout" when not ok
    match: dict | None = None       # reply fields that must equal the request's

    def _finish(self, ok: bool, value=None, error: str | None = None,
                failure: str | None = None) -> None:
        self.done, self.ok, self.value, self.error, self.failure = True, ok, value, error, failure
        if self.on_done:
            self.on_done(self)


def echoed_fields(m) -> tuple[str, ...]:
    """The request fields a reply to m repeats (QH_GAINS: loop), which say whose reply it is."""
    if not m.inp or not m.out:
        return ()
    out = {f.name for f in m.out.fields}
    return tuple(f.name for f in m.inp.fields if f.name in out and f.count == 1)


class ReplyMatcher:
    def __init__(self) -> None:
        self.proto = protocol.load()
        self.parser = FrameParser()
        self.telemetry = self.proto["QH_TELEMETRY"]
        self.latest: dict | None = None     # the newest QH_TELEMETRY reply, unpacked
        self.fresh = False
        self.waiting: collections.deque[tuple[int, Reply]] = collections.deque()
        self.unmatched: collections.deque[tuple[str, int, bytes]] = collections.deque(maxlen=32)

    def expect(self, name: str, on_done: Callable[[Reply], None] | None = None,
               request: dict | None = None) -> Reply:
        """A Reply that the next answer to message `name` completes; with the request's values,
        only an answer echoing the request's index fields (those in both layouts) does."""
        m = self.proto[name]
        keys = echoed_fields(m) if request else ()
        reply = Reply(name, on_done, match={k: request[k] for k in keys if k in request} or None)
        self.waiting.append((m.id, reply))
        return reply

    def cancel(self, reply: Reply) -> None:
        self.waiting = collections.deque(w for w in self.waiting if w[1] is not reply)

    def feed(self, data: bytes) -> None:
        for direction, cmd, payload in self.parser.feed(data):
            self._route(direction, cmd, payload)

    def take_telemetry(self) -> dict | None:
        """The telemetry that arrived since the last call, else None."""
        if not self.fresh:
            return None
        self.fresh = False
        return self.latest

    def _route(self, direction: str, cmd: int, payload: bytes) -> None:
        if direction == ">" and cmd == self.telemetry.id and not self._waiting_for(cmd):
            self.latest = self.telemetry.out.unpack(payload)
            self.fresh = True
            return
        for i, (want, reply) in enumerate(self.waiting):
            if want == cmd and direction != "<" and self._answers(reply, direction, payload):
                del self.waiting[i]
                self._complete(reply, direction, payload)
                return
        self.unmatched.append((direction, cmd, payload))

    def _answers(self, reply: Reply, direction: str, payload: bytes) -> bool:
        """Whether a reply's payload carries the request's index fields (a refusal or a garbled
        reply carries none: it goes to the oldest waiter)."""
        if not reply.match or direction != ">":
            return True
        try:
            got = self.proto[reply.name].out.unpack(payload)
        except ValueError:
            return True     # completed as a layout failure
        return all(got[k] == v for k, v in reply.match.items())

    def _waiting_for(self, cmd: int) -> bool:
        return any(want == cmd for want, _ in self.waiting)

    def _complete(self, reply: Reply, direction: str, payload: bytes) -> None:
        m = self.proto[reply.name]
        if direction == "bad":
            return reply._finish(False, error=f"reply to {m.name} failed its checksum",
                                 failure="checksum")
        if direction == "!":
            return reply._finish(False, error=f"board refused {m.name} (id {m.id})",
                                 failure="refused")
        if m.reply == "ack":
            return reply._finish(True)
        if m.text is not None:
            return reply._finish(True, payload.decode("ascii", "replace"))
        try:
            reply._finish(True, m.out.unpack(payload))
        except ValueError as e:
            reply._finish(False, error=f"{m.name} reply: {e}", failure="layout")
