"""fastmath.h's inline-assembly products, checked on the target: a test program
(firmware/test/avr/fastmath_products.cpp) built with avr-g++ for the ATmega2560 and run under the
simavr command line, which prints what it sends on USART0. The host build of those helpers is the
plain product, so the native doctests cannot see a wrong instruction."""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PROGRAM = ROOT / "firmware" / "test" / "avr" / "fastmath_products.cpp"


@pytest.fixture(scope="module")
def program(tmp_path_factory):
    for tool in ("avr-g++", "simavr"):
        assert shutil.which(tool), f"{tool} not found: run scripts/setup.sh"
    elf = tmp_path_factory.mktemp("avr") / "fastmath_products.elf"
    subprocess.run(["avr-g++", "-mmcu=atmega2560", "-Os", "-std=gnu++14", "-DF_CPU=16000000UL",
                    "-Wall", "-Werror", f"-I{ROOT / 'firmware' / 'lib' / 'fc'}", "-o", str(elf),
                    str(PROGRAM)], check=True)
    return elf


def test_inline_products_match_the_compilers_on_the_avr(program):
    run = subprocess.run(["simavr", "-m", "atmega2560", "-f", "16000000", str(program)],
                         capture_output=True, text=True, timeout=120)
    printed = re.sub(r"\x1b\[[0-9;]*m", "", run.stdout + run.stderr)
    verdict = re.search(r"\b(OK|BAD) (\d+)", printed)
    assert verdict, f"the test program printed no verdict: {printed!r}"
    assert verdict.group(1) == "OK" and verdict.group(2) == "0", verdict.group(0)
