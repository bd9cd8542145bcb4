"""`quadhil profile` on the flight firmware: the same tables on every run, the JSON's rows (by
function and by source line) adding up to the busy cycles, the serial interrupts at their
handlers, the PID's arithmetic at its own source lines."""

import json
import subprocess

from quadhil.cli import main
from quadhil.pio import firmware_elf_path

USART0_RX, USART0_UDRE = 25, 26


def profile(tmp_path, capsys, name):
    out = tmp_path / f"{name}.json"
    assert main(["profile", "--axis", "x", "--window", "1", "--lines", "12",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    return text.replace(str(out), "OUT"), json.loads(out.read_text())


def test_profile_is_deterministic_and_complete(tmp_path, capsys):
    text_a, a = profile(tmp_path, capsys, "a")
    text_b, b = profile(tmp_path, capsys, "b")
    assert text_a == text_b and a == b
    assert a["periods"] > 200 and a["period_cycles"] == 128000
    assert a["attributed_cycles"] == a["busy_cycles"]["total"]
    assert sum(f["cycles"] for f in a["functions"]) == a["busy_cycles"]["total"]
    assert abs(sum(f["share"] for f in a["functions"]) - 1) < 1e-9
    vectors = {f["vector"]: f for f in a["functions"] if f["vector"] is not None}
    # the HIL frame's bytes in and the replies' bytes out, one interrupt each
    assert vectors[USART0_RX]["interrupts_mean"] > 20
    assert vectors[USART0_UDRE]["interrupts_mean"] > 1
    assert a["interrupt_cycles_mean"] > 0
    top = a["functions"][0]
    assert top["function"] in text_a.splitlines()[2] and "main" in text_a


def test_line_profile_adds_up_and_names_the_sources(tmp_path, capsys):
    text, a = profile(tmp_path, capsys, "lines")
    lines = a["lines"]
    assert sum(r["cycles"] for r in lines) == a["busy_cycles"]["total"]
    assert [r["cycles"] for r in lines] == sorted((r["cycles"] for r in lines), reverse=True)
    files = {r["file"] for r in lines}
    # the receive interrupt's code, and the PID inlined into main at its own header
    assert "firmware/src/uart.cpp" in files and "firmware/lib/fc/pid.h" in files
    assert any(r["function"] == "main" and r["file"] == "firmware/lib/fc/pid.h" for r in lines)
    shown = text.split("cycles/period  share")[1].splitlines()[1:13]
    assert all(f"{r['file']}:{r['line']}" in row for r, row in zip(lines, shown) if r["file"])
    assert "more lines in the JSON" in text


def test_lines_need_an_elf_with_a_line_table(tmp_path, capsys):
    stripped = tmp_path / "fw.elf"
    subprocess.run(["avr-strip", "--strip-debug", "-o", str(stripped),
                    str(firmware_elf_path())], check=True)
    assert main(["profile", "--axis", "x", "--window", "1", "--lines", "5", "--elf",
                 str(stripped), "--out", str(tmp_path / "p.json")]) != 0
    assert "--lines: " in capsys.readouterr().err and not (tmp_path / "p.json").exists()
