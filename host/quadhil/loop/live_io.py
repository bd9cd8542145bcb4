"""A closed loop's side of the live view: turns viewer commands into MSP requests at step
boundaries, routes the board's replies back, records on request, publishes each step's sample.
Used by the lockstep runner when a LiveChannel is attached; without one nothing here runs."""

from __future__ import annotations

import collections
import time
from dataclasses import replace
from pathlib import Path

from quadhil.board import msp
from quadhil import protocol
from quadhil.loop import runlog
from quadhil.loop.live import Command, LiveChannel

GAIN_KEYS = protocol.load().gain_keys


class LiveIO:
    def __init__(self, channel: LiveChannel) -> None:
        self.ch = channel
        self.proto = protocol.load()
        self.waiting: collections.deque = collections.deque()  # (msp id, command, collector)
        self.record: runlog.RunLog | None = None
        self.last_frame: dict | None = None
        self.gain_reads: collections.deque = collections.deque()  # (command, collector, loops)


    def _expect(self, name: str, cmd: Command, collector: list | None = None) -> None:
        self.waiting.append((self.proto[name].id, cmd, collector))

    def outgoing(self, run, t: float) -> bytes:
        data = b""
        for cmd in self.ch.drain():
            try:
                data += self._command(run, cmd)
            except (ValueError, KeyError, TypeError, OSError) as e:
                self.ch.reply(cmd, False, error=str(e))
        # One QH_GAINS request at a time: six replies at once overflow the board's 64-byte TX
        # buffer, and the firmware drops a reply that does not fit (as MultiWii does).
        gains_id = self.proto["QH_GAINS"].id
        if self.gain_reads and not any(w[0] == gains_id for w in self.waiting):
            cmd, collector, loops = self.gain_reads[0]
            self._expect("QH_GAINS", cmd, collector)
            data += msp.request_frame("QH_GAINS", {"loop": loops.pop(0)})
            if not loops:
                self.gain_reads.popleft()
        return data

    def _command(self, run, cmd: Command) -> bytes:
        a = cmd.args
        if cmd.kind in ("arm", "disarm"):
            self._expect("QH_ARM", cmd)
            return msp.request_frame("QH_ARM", {"arm": int(cmd.kind == "arm")})
        if cmd.kind == "setpoint":
            base = run.override or run.sc.setpoint_at(0.0)
            sp = replace(base, **{k: (v if k == "mode" else float(v)) for k, v in a.items()})
            sp.msp()                # out of the wire range: refuse here, not in the step loop
            run.override = sp
            self.ch.reply(cmd, True, setpoint=vars(run.override))
            return b""
        if cmd.kind == "get_gains":
            self.gain_reads.append((cmd, [], list(range(len(self.proto.loops)))))
            return b""
        if cmd.kind == "set_gains":
            i = self.proto.loop_index(a["loop"])
            g = {k: float(a[k]) for k in GAIN_KEYS}
            self._expect("QH_SET_GAINS", cmd)
            out = msp.request_frame("QH_SET_GAINS", {"loop": i, **g})
            if a.get("save"):
                out += msp.request_frame("EEPROM_WRITE")
            return out
        if cmd.kind == "save_gains":
            self._expect("EEPROM_WRITE", cmd)
            return msp.request_frame("EEPROM_WRITE")
        if cmd.kind == "record_start":
            if self.record is not None:
                raise ValueError(f"already recording to {self.record.path}")
            path = Path(a.get("path") or run.log.path.with_name(
                f"record-{time.strftime('%Y%m%d-%H%M%S')}.csv"))
            self.record = runlog.RunLog(path, {**run.log.meta, "kind": "recording"})
            self.ch.reply(cmd, True, path=str(path))
            return b""
        if cmd.kind == "record_stop":
            if self.record is None:
                raise ValueError("not recording")
            path = self.record.path
            self.record.close()
            self.record = None
            self.ch.reply(cmd, True, path=str(path))
            return b""
        raise ValueError(f"unhandled command {cmd.kind}")

    def _route_replies(self, run) -> None:
        replies = run.tele.replies
        while replies and self.waiting:
            direction, cmd_id, payload = replies.popleft()
            for i, (want, cmd, collector) in enumerate(self.waiting):
                if want == cmd_id:
                    del self.waiting[i]
                    break
            else:
                continue
            m = self.proto.by_id(cmd_id)
            if direction != ">":
                self.ch.reply(cmd, False, error=f"board refused {m.name}")
            elif collector is not None:
                collector.append(m.out.unpack(payload))
                if len(collector) == len(self.proto.loops):
                    self.ch.reply(cmd, True, gains={
                        self.proto.loops[g["loop"]]["name"]: {k: g[k] for k in GAIN_KEYS}
                        for g in collector})
            else:
                self.ch.reply(cmd, True, **(m.out.unpack(payload) if m.out else {}))

    def incoming(self, run, row: list, sent) -> None:
        self._route_replies(run)
        if self.record is not None:
            self.record.row(row)
        if sent is not None:
            self.last_frame = dict(zip(run.encoder.names, run.encoder.raw(sent).tolist()))
        self.ch.publish({"row": row, "columns": runlog.COLUMNS, "telemetry": run.tele.latest,
                         "frame": self.last_frame, "wall": time.time()})

    def close(self) -> None:
        if self.record is not None:
            self.record.close()
            self.record = None

