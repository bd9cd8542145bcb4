"""The progress display of a batch of runs on stderr.

Hand-written rather than a progress library's bar: the mode that matters is the plain one (one
line per completed run, naming it and whether it failed), which CI logs and tests read and which
no bar library prints; the terminal bar beside it is a few lines."""

from __future__ import annotations

import sys
import time

BAR_WIDTH = 24


class Progress:
    """Completed runs of a batch: one updating line with an ETA on stderr when it is a terminal,
    plain lines otherwise."""

    def __init__(self, total: int, label: str, stream=None, tty: bool | None = None,
                 enabled: bool = True) -> None:
        self.total = total
        self.label = label
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.enabled = enabled
        self.done = 0
        self.t0 = time.monotonic()
        self._drawn = False

    def update(self, what: str = "", failed: bool = False) -> None:
        self.done += 1
        if not self.enabled:
            return
        elapsed = time.monotonic() - self.t0
        if self.tty:
            self._draw(elapsed)
        else:
            status = "FAILED" if failed else "done"
            self.stream.write(f"{self.label}: {self.done}/{self.total} {status}"
                              f"{' ' + what if what else ''} ({elapsed:.1f} s)\n")
        self.stream.flush()

    def _draw(self, elapsed: float) -> None:
        filled = round(BAR_WIDTH * self.done / max(self.total, 1))
        eta = elapsed / self.done * (self.total - self.done)
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (BAR_WIDTH - filled)}] "
                          f"{self.done}/{self.total}  {elapsed:6.1f} s  eta {eta:5.1f} s\x1b[K")
        self._drawn = True
        if self.done >= self.total:
            self.stream.write("\n")
            self._drawn = False

    def close(self) -> None:
        """End the bar's line if the batch stopped short of its total (a tuning that
        converged before its budget)."""
        self._leave_line("\n")

    def clear(self) -> None:
        """Erase the bar before other output; the next update redraws it."""
        self._leave_line("\r\x1b[K")

    def _leave_line(self, text: str) -> None:
        if self.enabled and self.tty and self._drawn:
            self.stream.write(text)
            self.stream.flush()
            self._drawn = False
