"""bench/bench_closed_loop.py in one short run per configuration: it prints every figure the
README's benchmark table quotes (the closed-loop real-time factor, the firmware-alone ceiling,
their ratio, the host's cost per step, busy cycles per HIL period mean and worst) and names the
path its runs took: native, for the HIL x step and for the motion-capture one (the MPU-6050
fed from the plant by the kernel)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench" / "bench_closed_loop.py"
NUMBER = r"([0-9]+(?:\.[0-9]+)?)"


@pytest.mark.parametrize("source, path", [("hil", "native"), ("mocap", "native")])
def test_the_bench_prints_every_figure(elf, source, path):
    out = subprocess.run([sys.executable, str(BENCH), "--repeat", "1", "--elf", str(elf),
                          "--source", source], capture_output=True, text=True, check=True).stdout
    assert re.search(rf"source {source}, .*\(path: {re.escape(path)}\)", out), out
    rtf = float(re.search(rf"real-time factor: median {NUMBER}x", out).group(1))
    ceiling, ratio = map(float, re.search(
        rf"firmware alone \(emulator share of the same runs\): {NUMBER}x real time; the closed "
        rf"loop runs at {NUMBER} of it", out).groups())
    host = float(re.search(rf"host per step \(dynamics \+ Python\): {NUMBER} us", out).group(1))
    mean, mean_us, worst, worst_us = map(float, re.search(
        rf"busy per 8 ms HIL period: mean {NUMBER} cycles \({NUMBER} us\), worst {NUMBER} "
        rf"\({NUMBER} us\)", out).groups())
    # the factors are printed to 0.1 and the ratio to 0.01: the ratio of the printed factors
    # may differ from the printed ratio by those roundings carried through the quotient
    rounding = 0.005 + 0.05 / ceiling + 0.05 * rtf / ceiling ** 2 + 1e-9
    assert 0 < rtf <= ceiling and ratio == pytest.approx(rtf / ceiling, abs=rounding)
    assert host > 0
    assert 0 < mean <= worst < 128000                      # cycles of one 8 ms period at 16 MHz
    assert mean_us == pytest.approx(mean / 16, abs=0.5) and worst_us == pytest.approx(worst / 16,
                                                                                    abs=0.5)
