"""The firmware's flat cycle profile per HIL period: the emulator's per-function counters
(Emulator.profile_counts) sampled at every period boundary, reduced to each function's cycles
per period (mean and max), share of the busy cycles, calls and interrupts per period."""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np

from quadhil.errors import InputError

CYCLES, ISR_CYCLES, CALLS, INTERRUPTS = range(4)      # the columns of profile_counts()
F_CPU = 16e6
FORMAT = "quadhil-profile"
VERSION = 2             # 2: the line profile, "lines" (analysis/source_lines.py)


def demangle(names: list[str]) -> list[str]:
    """C++ symbol names as written in the source, through the toolchain's c++filt; unchanged
    where none is installed."""
    tool = shutil.which("avr-c++filt") or shutil.which("c++filt")
    if not tool or not names:
        return list(names)
    out = subprocess.run([tool], input="\n".join(names) + "\n", capture_output=True, text=True)
    lines = out.stdout.splitlines()
    return lines if out.returncode == 0 and len(lines) == len(names) else list(names)


def vector_names() -> dict[int, str]:
    """Interrupt vector number -> avr-libc's name for the ATmega2560 (USART0_RX, ...), from the
    toolchain's own headers; empty where avr-gcc is not installed."""
    tool = shutil.which("avr-gcc")
    if not tool:
        return {}
    out = subprocess.run([tool, "-mmcu=atmega2560", "-E", "-dM", "-x", "c", "-"],
                         input="#include <avr/io.h>\n", capture_output=True, text=True)
    return {int(n): name for name, n in re.findall(r"#define (\w+)_vect_num (\d+)", out.stdout)}


def readable(name: str, vector: int | None, vectors: dict[int, str]) -> str:
    """A handler as its interrupt ("USART0_RX interrupt (__vector_25)"), others unchanged."""
    if vector is None or vector not in vectors or not name.startswith("__vector_"):
        return name
    return f"{vectors[vector]} interrupt ({name})"


class PeriodProfile:
    """Counter samples at period boundaries -> per-period sums and maxima. sample() takes the
    cumulative counters and the emulator's cycle and sleep-cycle totals at one boundary; the
    periods are the spans between consecutive samples."""

    def __init__(self, functions: list[dict]):
        self.functions = functions
        n = len(functions)
        self.total = np.zeros((n, 4), dtype=np.uint64)
        self.max_cycles = np.zeros(n, dtype=np.uint64)
        self.busy: list[int] = []
        self.attributed: list[int] = []
        self._prev = None

    @property
    def periods(self) -> int:
        return len(self.busy)

    def sample(self, counts: np.ndarray, cycles: int, sleep_cycles: int) -> None:
        if self._prev is not None:
            prev_counts, prev_cycles, prev_sleep = self._prev
            d = counts - prev_counts
            self.total += d
            np.maximum(self.max_cycles, d[:, CYCLES], out=self.max_cycles)
            self.busy.append((cycles - prev_cycles) - (sleep_cycles - prev_sleep))
            self.attributed.append(int(d[:, CYCLES].sum()))
        self._prev = (counts.copy(), cycles, sleep_cycles)

    def names(self) -> list[str]:
        """Every row's function as the table shows it: demangled, handlers by their vector."""
        names = demangle([f["name"] for f in self.functions])
        vectors = vector_names()
        return [readable(name, f["vector"] if f["vector"] >= 0 else None, vectors)
                for name, f in zip(names, self.functions)]

    def report(self, meta: dict | None = None) -> dict:
        """The profile as JSON-ready data, rows by cycles (then address): deterministic."""
        if not self.periods:
            raise InputError("the profile has no complete period")
        n, busy = self.periods, np.array(self.busy, dtype=float)
        names = self.names()
        total_busy = float(busy.sum())
        rows = []
        for i, f in enumerate(self.functions):
            t = self.total[i]
            if not t[CYCLES] and not t[CALLS]:
                continue
            vector = f["vector"] if f["vector"] >= 0 else None
            rows.append({"function": names[i], "symbol": f["name"],
                         "addr": f["addr"], "size": f["size"], "vector": vector,
                         "cycles_mean": float(t[CYCLES]) / n,
                         "cycles_max": int(self.max_cycles[i]),
                         "share": float(t[CYCLES]) / total_busy if total_busy else 0.0,
                         "isr_cycles_mean": float(t[ISR_CYCLES]) / n,
                         "calls_mean": float(t[CALLS]) / n,
                         "interrupts_mean": float(t[INTERRUPTS]) / n,
                         "cycles": int(t[CYCLES]), "calls": int(t[CALLS]),
                         "interrupts": int(t[INTERRUPTS])})
        rows.sort(key=lambda r: (-r["cycles"], r["addr"]))
        isr = self.total[:, ISR_CYCLES].astype(float).sum() / n
        return {"format": FORMAT, "version": VERSION, **(meta or {}), "periods": n,
                "busy_cycles": {"mean": float(busy.mean()), "max": int(busy.max()),
                                "total": int(busy.sum())},
                "attributed_cycles": int(sum(self.attributed)),
                "interrupt_cycles_mean": isr,
                "interrupts_mean": float(self.total[:, INTERRUPTS].astype(float).sum()) / n,
                "functions": rows}


def format_table(report: dict, top: int | None = None) -> str:
    """The flat profile as text: one line per function, cycles per period and their us."""
    period = report.get("period_cycles")
    b = report["busy_cycles"]
    head = (f"{report['periods']} HIL periods"
            + (f" of {period} cycles" if period else "")
            + f": busy mean {b['mean']:.0f} cycles ({b['mean'] / F_CPU * 1e6:.0f} us), "
              f"worst {b['max']} ({b['max'] / F_CPU * 1e6:.0f} us); in interrupts "
              f"{report['interrupt_cycles_mean']:.0f} cycles, "
              f"{report['interrupts_mean']:.1f} interrupts per period")
    lines = [head, f"{'cycles/period':>13} {'max':>7} {'share':>6} {'calls':>7} {'irqs':>6}"
                   f"  function"]
    rows = report["functions"][:top] if top else report["functions"]
    for r in rows:
        lines.append(f"{r['cycles_mean']:13.1f} {r['cycles_max']:7d} {100 * r['share']:5.1f}% "
                     f"{r['calls_mean']:7.2f} {r['interrupts_mean']:6.2f}  {r['function']}")
    if top and len(report["functions"]) > top:
        lines.append(f"... {len(report['functions']) - top} more in the JSON")
    return "\n".join(lines)
