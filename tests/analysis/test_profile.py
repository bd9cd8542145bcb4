"""The per-period reduction of the profiler's counters, against counts worked out by hand."""

import shutil

import numpy as np
import pytest

from quadhil.analysis.profile import PeriodProfile, format_table, readable, vector_names

FUNCS = [{"name": "main", "addr": 0x100, "size": 40, "vector": -1},
         {"name": "__vector_25", "addr": 0x200, "size": 20, "vector": 25},
         {"name": "_ZN2fc3Pid6updateEli", "addr": 0x300, "size": 60, "vector": -1},
         {"name": "(unattributed)", "addr": 0, "size": 0, "vector": -1}]


def counts(main, isr, pid, pid_calls, irqs):
    """Cumulative counters: cycles, isr_cycles, calls, interrupts per row."""
    return np.array([[main, 0, 0, 0], [isr, isr, 0, irqs], [pid, 0, pid_calls, 0],
                     [0, 0, 0, 0]], dtype=np.uint64)


def profile():
    p = PeriodProfile(FUNCS)
    p.sample(counts(500, 50, 0, 0, 1), 1000, 400)           # the boundary before period 1
    p.sample(counts(700, 90, 100, 2, 3), 2000, 1060)        # period 1: busy 340
    p.sample(counts(1000, 190, 100, 2, 8), 3000, 1660)      # period 2: busy 400
    return p


def test_means_maxima_shares_calls():
    r = profile().report({"period_cycles": 1000})
    assert r["periods"] == 2 and r["busy_cycles"] == {"mean": 370, "max": 400, "total": 740}
    assert r["attributed_cycles"] == 740
    by = {f["symbol"]: f for f in r["functions"]}
    assert [f["symbol"] for f in r["functions"]] == ["main", "__vector_25",
                                                     "_ZN2fc3Pid6updateEli"]
    assert by["main"]["cycles_mean"] == 250 and by["main"]["cycles_max"] == 300
    assert by["main"]["share"] == pytest.approx(500 / 740)
    assert by["__vector_25"]["interrupts_mean"] == 3.5 and by["__vector_25"]["vector"] == 25
    assert by["__vector_25"]["isr_cycles_mean"] == 70 and r["interrupt_cycles_mean"] == 70
    assert by["_ZN2fc3Pid6updateEli"]["calls_mean"] == 1 and by["main"]["vector"] is None
    assert "(unattributed)" not in by                      # nothing charged: not listed


def test_names_demangled_and_table_repeatable():
    r = profile().report()
    names = [f["function"] for f in r["functions"]]
    assert names[2] in ("fc::Pid::update(long, int)", "_ZN2fc3Pid6updateEli")
    text = format_table(r, top=2)
    assert text == format_table(profile().report(), top=2)
    assert text.splitlines()[2].split()[-1] == "main" and "1 more in the JSON" in text


@pytest.mark.skipif(not shutil.which("avr-gcc"), reason="avr-gcc, the board's toolchain, is absent")
def test_interrupt_handlers_named_by_their_vector():
    vectors = vector_names()
    # ATmega2560 datasheet, table 14-1 (vector number = row - 1)
    assert vectors[25] == "USART0_RX" and vectors[23] == "TIMER0_OVF" and len(vectors) == 56
    names = [f["function"] for f in profile().report()["functions"]]
    assert "USART0_RX interrupt (__vector_25)" in names
    assert readable("main", None, vectors) == "main"
    assert readable("__vector_99", 99, vectors) == "__vector_99"


def test_no_period_is_an_error():
    p = PeriodProfile(FUNCS)
    p.sample(counts(1, 1, 1, 1, 1), 10, 0)
    with pytest.raises(ValueError, match="no complete period"):
        p.report()
