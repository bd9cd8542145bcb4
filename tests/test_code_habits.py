"""The habits the test command enforces on the project's own sources: ruff's lint rules as
pyproject.toml configures them ([tool.ruff])."""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PYTHON_SOURCES = ["host", "tests", "bench", "scripts", "docs"]


def ruff() -> list[str]:
    exe = Path(sys.executable).with_name("ruff")
    found = str(exe) if exe.is_file() else shutil.which("ruff")
    assert found, "ruff is missing: scripts/setup.sh installs the test extras"
    return [found]


def test_python_sources_pass_the_lint_rules():
    done = subprocess.run(ruff() + ["check", "--no-cache", *PYTHON_SOURCES], cwd=ROOT,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
