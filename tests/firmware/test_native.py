"""The firmware's host unit tests (firmware/test/test_fc, doctest) through `pio test -e native`,
so they show up in pytest's summary."""

import subprocess

import pytest

from quadhil.pio import PioError, run_pio


def test_native_unit_tests_pass():
    try:
        result = run_pio(["test", "-e", "native"], check=False, capture_output=True, text=True,
                         timeout=900)
    except PioError as e:
        pytest.fail(str(e))
    except subprocess.TimeoutExpired:
        pytest.fail("pio test -e native did not finish in 15 minutes")
    tail = "\n".join((result.stdout + result.stderr).splitlines()[-40:])
    assert result.returncode == 0, f"pio test -e native failed:\n{tail}"
