"""Third-party MSP clients for the tests: none is a dependency of the project. Each is installed
into a directory of its own (no dependencies) and used from there; a test skips when the package
index cannot be reached."""

import subprocess
import sys
from pathlib import Path

import pytest

UNREACHABLE = ("Could not find a version", "No matching distribution", "NewConnectionError",
               "Temporary failure in name resolution", "Network is unreachable",
               "Max retries exceeded")


def install(spec: str, target: Path) -> Path:
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                          "--disable-pip-version-check", "--target", str(target), spec],
                         capture_output=True, text=True, timeout=300)
    if pip.returncode != 0:
        if any(s in pip.stderr for s in UNREACHABLE):
            pytest.skip(f"the Python package index is unreachable: cannot install {spec}")
        pytest.fail(f"pip install {spec} failed:\n{pip.stderr}")
    return target
