"""The cycle profiler: every cycle not asleep is charged to exactly one function of the ELF,
interrupts to their handlers (entries counted), the emulation itself is not changed by it, and
two runs give the same counters."""

import socket

import numpy as np
import pytest

from emu_helpers import MS, run_ms
from quadhil.analysis.profile import CALLS, CYCLES, INTERRUPTS, ISR_CYCLES
from quadhil.emulator import Emulator, EmulatorError

TIMER0_COMPA, USART0_RX = 21, 25       # the echo firmware's tick and receive vectors
VECTORS = 57                            # the ATmega2560's vector table, reset included


def echo_run(elf, profile: bool, load: int = 30, ms: int = 200):
    """The echo firmware loaded to `load` % per tick, fed bytes; its outputs and counters."""
    with Emulator(elf) as emu:
        if profile:
            emu.profile_enable()
        emu.uart_write(0, bytes([0xA6, load]) + bytes(range(40)))
        out = []
        for _ in range(ms // 8):
            out.append(emu.step_with_input(8 * MS, 0, b"hello"))
            out.append(emu.uart_read(0))
        stats = emu.stats()
        rows = emu.profile_functions() if profile else []
        return out, stats, rows, emu.profile_counts() if profile else None


def row(rows, name):
    return next(i for i, r in enumerate(rows) if r["name"] == name)


def test_every_busy_cycle_is_charged_once(fw):
    _, stats, rows, counts = echo_run(fw["echo"], profile=True)
    assert rows[-1]["name"] == "(unattributed)"
    busy = stats["cycles"] - stats["sleep_cycles"]
    assert int(counts[:, CYCLES].sum()) == busy
    assert counts[-1, CYCLES] == 0                      # all of it inside the ELF's symbols
    assert (counts[:, ISR_CYCLES] <= counts[:, CYCLES]).all()
    # the CPU load of the main loop is there, float arithmetic in libgcc's routines
    main = counts[row(rows, "main"), CYCLES]
    assert main > 0.1 * busy
    assert counts[row(rows, "__mulsf3"), CALLS] > 1000


def test_interrupts_are_counted_at_their_handlers(fw):
    _, stats, rows, counts = echo_run(fw["echo"], profile=True)
    tick = next(i for i, r in enumerate(rows) if r["vector"] == TIMER0_COMPA)
    rx = next(i for i, r in enumerate(rows) if r["vector"] == USART0_RX)
    assert rows[tick]["name"] == f"__vector_{TIMER0_COMPA}"
    ms = stats["cycles"] / MS
    assert 0 <= ms - int(counts[tick, INTERRUPTS]) < 2  # the 1 kHz timer, started at boot
    assert counts[rx, INTERRUPTS] == stats["uart"][0]["in"]     # one per byte received
    # a handler's cycles are all in interrupt context; the main loop's are not
    assert counts[tick, ISR_CYCLES] == counts[tick, CYCLES] > 0
    assert counts[row(rows, "main"), ISR_CYCLES] == 0
    assert int(counts[:, INTERRUPTS].sum()) == counts[tick, INTERRUPTS] + counts[rx, INTERRUPTS]


def test_profiling_changes_nothing_and_repeats(fw):
    plain_out, plain_stats, _, _ = echo_run(fw["echo"], profile=False)
    a_out, a_stats, a_rows, a_counts = echo_run(fw["echo"], profile=True)
    _, _, b_rows, b_counts = echo_run(fw["echo"], profile=True)
    for s in (plain_stats, a_stats):
        del s["wall_s"], s["realtime_factor"]
    assert plain_stats == a_stats
    assert all(np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y
               for x, y in zip(plain_out, a_out))
    assert a_rows == b_rows
    np.testing.assert_array_equal(a_counts, b_counts)


def test_off_by_default_and_pausable(fw):
    with Emulator(fw["echo"]) as emu:
        assert emu.profile_functions() == [] and emu.profile_counts().shape == (0, 4)
        emu.profile_enable()
        run_ms(emu, 10)
        emu.profile_enable(False)
        before = emu.profile_counts()
        run_ms(emu, 10)
        np.testing.assert_array_equal(emu.profile_counts(), before)


def test_not_with_gdb(fw):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with Emulator(fw["echo"], gdb_port=port) as emu:
        with pytest.raises(EmulatorError, match="GDB"):
            emu.profile_enable()


def test_every_cycle_is_charged_to_a_word_of_its_function(fw):
    """The per-word counters add up, function by function, to the rows' cycles: each word is
    the row its address falls in, so the host can map them to source lines."""
    with Emulator(fw["echo"]) as emu:
        emu.profile_enable()
        emu.uart_write(0, bytes([0xA6, 30]) + bytes(range(40)))
        for _ in range(25):
            emu.step_with_input(8 * MS, 0, b"hello")
        rows, counts = emu.profile_functions(), emu.profile_counts()
        words, word_rows = emu.profile_word_cycles(), emu.profile_word_rows()
    assert len(words) == len(word_rows) == 128 * 1024       # the ATmega2560's flash, in words
    per_row = np.bincount(word_rows, weights=words.astype(float), minlength=len(rows))
    np.testing.assert_array_equal(per_row, counts[:, CYCLES].astype(float))
    # a vector slot (4 bytes each) is its handler's; beyond the table, code is its symbol's
    assert rows[word_rows[USART0_RX * 2]]["vector"] == USART0_RX
    addr, at = np.array([f["addr"] for f in rows])[word_rows], np.arange(len(words)) * 2
    mine = (at >= VECTORS * 4) & (word_rows < len(rows) - 1)
    assert (addr[mine] <= at[mine]).all()
    assert words.sum() == counts[:, CYCLES].sum() > 0
