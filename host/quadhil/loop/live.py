"""The meeting point of a running closed loop and its viewers (the live web view).

The loop publishes its latest sample each step, overwriting the previous one: viewers sample at
their own rate and never make the loop wait or queue. Viewers queue commands (arm, setpoint,
gains, record); the loop drains them at step boundaries and answers through `replies`."""

from __future__ import annotations

import collections
import threading
from dataclasses import dataclass, field

from quadhil.errors import InputError

COMMANDS = ("arm", "disarm", "setpoint", "get_gains", "set_gains", "save_gains",
            "record_start", "record_stop")


@dataclass
class Command:
    kind: str
    args: dict = field(default_factory=dict)
    id: int = 0

    def __post_init__(self) -> None:
        if self.kind not in COMMANDS:
            raise InputError(f"unknown command {self.kind!r}; known: {', '.join(COMMANDS)}")


class LiveChannel:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._sample: dict | None = None
        self._seq = 0
        self._commands: collections.deque[Command] = collections.deque()
        self._replies: collections.deque[dict] = collections.deque(maxlen=256)
        self._next_id = 1
        self.meta: dict = {}            # run description, set once by the loop

    # --- loop side ---
    def publish(self, sample: dict) -> None:
        with self._lock:
            self._sample = sample
            self._seq += 1

    def drain(self) -> list[Command]:
        with self._lock:
            out = list(self._commands)
            self._commands.clear()
            return out

    def reply(self, command: Command, ok: bool, **data) -> None:
        with self._lock:
            self._replies.append({"id": command.id, "kind": command.kind, "ok": ok, **data})

    # --- viewer side ---
    def snapshot(self) -> tuple[int, dict | None]:
        with self._lock:
            return self._seq, self._sample

    def submit(self, kind: str, **args) -> int:
        cmd = Command(kind, args)
        with self._lock:
            cmd.id = self._next_id
            self._next_id += 1
            self._commands.append(cmd)
        return cmd.id

    def take_replies(self) -> list[dict]:
        with self._lock:
            out = list(self._replies)
            self._replies.clear()
            return out
