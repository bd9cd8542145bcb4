"""The CLI starts at once: its parser, and every command's --help, load none of the heavy
libraries (they load in the command that uses them). bench/bench_cli.py times the start-up."""

import ast
import subprocess
import sys

HEAVY = ("numpy", "scipy", "matplotlib", "elftools", "aiohttp", "quadhil._dynamics",
         "quadhil.emulator")

PROBE = """
import contextlib, io, sys
from quadhil.cli import commands, main
loaded = {}
for argv in [["--help"]] + [[name, "--help"] for name in sys.argv[1:]]:
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            main(argv)
        except SystemExit:
            pass
    loaded[" ".join(argv)] = [m for m in %r if m in sys.modules]
print(repr(loaded))
"""


def command_names() -> list[str]:
    from quadhil.cli import commands
    parser = commands.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return sorted(sub.choices)


def test_the_parser_and_every_help_load_no_heavy_library():
    names = command_names()
    assert {"step", "pid", "sweep", "identify", "profile", "flash"} <= set(names)
    out = subprocess.run([sys.executable, "-c", PROBE % (HEAVY,), *names], check=True,
                         capture_output=True, text=True).stdout
    loaded = ast.literal_eval(out)
    assert loaded == {k: [] for k in loaded}, {k: v for k, v in loaded.items() if v}


def test_importing_the_cli_loads_neither_scipy_nor_matplotlib():
    code = "import sys, quadhil.cli; print(sorted(m for m in ('scipy', 'matplotlib') if m in sys.modules))"
    assert subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                          text=True).stdout.strip() == "[]"
