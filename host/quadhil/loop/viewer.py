"""A closed loop's side of the live view. Each step the loop asks it for the viewers' commands
as MSP bytes (and reads its setpoint override), and hands it the step's sample; it routes the
board's replies back to the viewers through the link's ReplyMatcher and records on request.
It never touches the run itself."""

from __future__ import annotations

import collections
import time
from dataclasses import replace
from pathlib import Path

from quadhil import protocol
from quadhil.board.gains import GAIN_KEYS, LOOPS
from quadhil.board.msp import request_frame
from quadhil.board.replies import Reply, ReplyMatcher
from quadhil.loop import runlog
from quadhil.loop.hil_frame import HilFrameEncoder
from quadhil.loop.live import Command, LiveChannel
from quadhil.scenario import Setpoint
from quadhil.errors import InputError


class ViewerLink:
    def __init__(self, channel: LiveChannel, matcher: ReplyMatcher, log: runlog.RunLog,
                 encoder: HilFrameEncoder, initial: Setpoint) -> None:
        self.ch = channel
        self.matcher = matcher
        self.log = log                  # the run's log: recordings go beside it, with its meta
        self.encoder = encoder
        self.initial = initial
        self.override: Setpoint | None = None   # a viewer's setpoint replaces the schedule's
        self.record: runlog.RunLog | None = None
        self.last_frame: dict | None = None
        # One QH_GAINS request in flight at a time: six replies at once overflow the board's
        # 128-byte TX ring, and the firmware drops a reply that does not fit (as MultiWii does).
        self.gain_reads: collections.deque = collections.deque()    # (command, loops left, got)
        self.gain_reply: Reply | None = None

    def outgoing(self) -> bytes:
        data = b""
        for cmd in self.ch.drain():
            try:
                data += self._command(cmd)
            except (ValueError, KeyError, TypeError, OSError) as e:
                self.ch.reply(cmd, False, error=str(e))
        if self.gain_reads and (self.gain_reply is None or self.gain_reply.done):
            cmd, loops, got = self.gain_reads[0]
            ask = {"loop": loops.pop(0)}
            self.gain_reply = self.matcher.expect(
                "QH_GAINS", lambda r, cmd=cmd, got=got: self._gains_read(cmd, got, r), ask)
            data += request_frame("QH_GAINS", ask)
            if not loops:
                self.gain_reads.popleft()
        return data

    def _answer(self, cmd: Command):
        """A reply callback that answers the viewer's command."""
        def done(r: Reply) -> None:
            if r.ok:
                self.ch.reply(cmd, True, **(r.value or {}))
            else:
                self.ch.reply(cmd, False, error=r.error)
        return done

    def _gains_read(self, cmd: Command, got: list, r: Reply) -> None:
        if not r.ok:
            self.ch.reply(cmd, False, error=r.error)
            return
        got.append(r.value)
        if len(got) == len(LOOPS):
            self.ch.reply(cmd, True, gains={LOOPS[g["loop"]]: {k: g[k] for k in GAIN_KEYS}
                                            for g in got})

    def _command(self, cmd: Command) -> bytes:
        a = cmd.args
        if cmd.kind in ("arm", "disarm"):
            self.matcher.expect("QH_ARM", self._answer(cmd))
            return request_frame("QH_ARM", {"arm": int(cmd.kind == "arm")})
        if cmd.kind == "setpoint":
            base = self.override or self.initial
            sp = replace(base, **{k: (v if k == "mode" else float(v)) for k, v in a.items()})
            sp.msp()                # out of the wire range: refuse here, not in the step loop
            self.override = sp
            self.ch.reply(cmd, True, setpoint=vars(sp))
            return b""
        if cmd.kind == "get_gains":
            self.gain_reads.append((cmd, list(range(len(LOOPS))), []))
            return b""
        if cmd.kind == "set_gains":
            i = protocol.load().loop_index(a["loop"])
            self.matcher.expect("QH_SET_GAINS", self._answer(cmd))
            out = request_frame("QH_SET_GAINS", {"loop": i, **{k: float(a[k]) for k in GAIN_KEYS}})
            return out + (request_frame("EEPROM_WRITE") if a.get("save") else b"")
        if cmd.kind == "save_gains":
            self.matcher.expect("EEPROM_WRITE", self._answer(cmd))
            return request_frame("EEPROM_WRITE")
        if cmd.kind == "record_start":
            if self.record is not None:
                raise InputError(f"already recording to {self.record.path}")
            path = Path(a.get("path") or self.log.path.with_name(
                f"record-{time.strftime('%Y%m%d-%H%M%S')}.csv"))
            self.record = runlog.RunLog(path, {**self.log.meta, "kind": "recording"})
            self.ch.reply(cmd, True, path=str(path))
            return b""
        if cmd.kind == "record_stop":
            if self.record is None:
                raise InputError("not recording")
            path = self.record.path
            self.close()
            self.ch.reply(cmd, True, path=str(path))
            return b""
        raise InputError(f"unhandled command {cmd.kind}")

    def incoming(self, row: list, sent) -> None:
        if self.record is not None:
            self.record.row(row)
        if sent is not None:
            self.last_frame = dict(zip(self.encoder.names, self.encoder.raw(sent).tolist()))
        self.ch.publish({"row": row, "columns": runlog.COLUMNS, "telemetry": self.matcher.latest,
                         "frame": self.last_frame, "wall": time.time()})

    def close(self) -> None:
        if self.record is not None:
            self.record.close()
            self.record = None
