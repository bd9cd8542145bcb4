"""The habits the test command enforces on the project's own sources: ruff's lint rules as
pyproject.toml configures them ([tool.ruff]), and the C/C++ format of .clang-format
(the firmware's and the emulator's warnings are errors in their builds: platformio.ini,
firmware/lib/fc/library.json, emulator/CMakeLists.txt)."""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PYTHON_SOURCES = ["host", "tests", "bench", "scripts", "docs"]
C_FOLDERS = [
    "firmware/src",
    "firmware/lib",
    "firmware/test",
    "firmware/fuzz",
    "emulator",
    "host/dynamics",
]
GENERATED = {"protocol_gen.h"}  # scripts/gen_protocol.py's layout, checked for staleness


def tool(name: str) -> str:
    exe = Path(sys.executable).with_name(name)
    found = str(exe) if exe.is_file() else shutil.which(name)
    assert found, f"{name} is missing: scripts/setup.sh installs it"
    return found


def run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)


def test_python_sources_pass_the_lint_rules():
    done = run(tool("ruff"), "check", "--no-cache", *PYTHON_SOURCES)
    assert done.returncode == 0, done.stdout + done.stderr


def c_sources() -> list[str]:
    return sorted(
        str(p.relative_to(ROOT))
        for folder in C_FOLDERS
        for p in (ROOT / folder).rglob("*")
        if p.suffix in (".c", ".cpp", ".h", ".hpp") and p.name not in GENERATED
    )


def test_c_and_cpp_sources_are_formatted():
    sources = c_sources()
    assert len(sources) > 50 and "firmware/lib/fc/mixer.cpp" in sources
    done = run(tool("clang-format"), "--dry-run", "--Werror", *sources)
    assert done.returncode == 0, done.stderr[-3000:]
