"""`quadhil profile` on the flight firmware: the same table on every run, the JSON's rows
adding up to the busy cycles, the serial interrupts at their handlers."""

import json

from quadhil.cli import main

USART0_RX, USART0_UDRE = 25, 26


def profile(tmp_path, capsys, name):
    out = tmp_path / f"{name}.json"
    assert main(["profile", "--axis", "x", "--window", "1", "--out", str(out)]) == 0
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
