"""The pytest plugin as a user project sees it: pytest run in a directory outside the repository
with only the installed package, on the example test file of the docs and on a failing limit."""

import shutil
import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"


def pytest_in(project: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", *args],
                          cwd=project, capture_output=True, text=True, timeout=300)


def test_the_plugin_lists_its_fixtures(tmp_path):
    out = pytest_in(tmp_path, "--fixtures").stdout
    assert "emulated_board" in out and "closed_loop" in out
    assert "quadhil" in out         # where they come from


def test_the_example_test_file_passes_in_a_user_project(tmp_path):
    shutil.copy(DOCS / "example_test_flight.py", tmp_path / "test_flight.py")
    r = pytest_in(tmp_path, "-q", "test_flight.py")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "3 passed" in r.stdout


def test_a_broken_limit_names_the_metric_its_limit_and_the_plot(tmp_path):
    (tmp_path / "test_strict.py").write_text(
        "from quadhil import scenario\n"
        "from quadhil.pytest_plugin import assert_flight\n\n"
        "def test_strict(closed_loop):\n"
        "    assert_flight(closed_loop(scenario.step('pitch')), overshoot_pct=1.0,\n"
        "                  settling_time_s=10.0)\n")
    r = pytest_in(tmp_path, "-q", "--basetemp", str(tmp_path / "runs"), "test_strict.py")
    assert r.returncode == 1
    line = next(ln for ln in r.stdout.splitlines() if "overshoot_pct =" in ln)
    assert "limit 1.00 %" in line and "settling_time_s" not in line
    png = line.rpartition("plot ")[2].rstrip(")")
    assert png.endswith(".png") and Path(png).is_file()


def test_loading_the_plugin_imports_nothing_heavy():
    code = ("import sys, quadhil.pytest_plugin; "
            "print(sorted(m for m in ('numpy', 'quadhil.api', 'quadhil.emulator') "
            "if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "[]"
