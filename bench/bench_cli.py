#!/usr/bin/env python3
"""The CLI's start-up: wall time of `quadhil --help`, of a command's `--help`, and of
`quadhil pid get` against an emulated board that is already running (`quadhil emu --tcp`), each
a fresh process as a user starts it; median and minimum of --repeat runs. Also how many modules
`--help` imports and whether numpy, scipy or matplotlib are among them.

    .venv/bin/python bench/bench_cli.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

QUADHIL = [sys.executable, "-m", "quadhil.cli"]
HEAVY = ("numpy", "scipy", "matplotlib")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def timed(argv: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run(QUADHIL + argv, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def wait_for_port(port: int, proc: subprocess.Popen, timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc.poll() is not None:
            sys.exit(f"quadhil emu exited with {proc.returncode} before serving port {port}")
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            return
        except OSError:
            time.sleep(0.1)
    sys.exit(f"quadhil emu did not serve port {port} within {timeout:.0f} s")


def help_imports() -> tuple[int, list[str]]:
    code = ("import sys, contextlib, io\n"
            "from quadhil.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    try: main(['--help'])\n"
            "    except SystemExit: pass\n"
            "print(len(sys.modules), *[m for m in %r if m in sys.modules])" % (HEAVY,))
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True).stdout.split()
    return int(out[0]), out[1:]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    port = free_port()
    with_eeprom = Path(os.environ.get("TMPDIR", "/tmp")) / f"bench-cli-{os.getpid()}.bin"
    emu = subprocess.Popen(QUADHIL + ["emu", "--tcp", str(port), "--no-pty", "--eeprom",
                                      str(with_eeprom)], stdout=subprocess.DEVNULL)
    try:
        wait_for_port(port, emu)
        cases = {"quadhil --help": ["--help"], "quadhil step --help": ["step", "--help"],
                 "quadhil pid get (running emu)": ["pid", "get", "--target",
                                                   f"socket://127.0.0.1:{port}"]}
        print(f"{'command':32} {'median s':>9} {'min s':>7}   ({args.repeat} runs each)")
        for name, argv in cases.items():
            times = [timed(argv) for _ in range(args.repeat)]
            print(f"{name:32} {statistics.median(times):9.3f} {min(times):7.3f}")
    finally:
        emu.terminate()
        emu.wait(10)
        with_eeprom.unlink(missing_ok=True)
    count, heavy = help_imports()
    print(f"--help imports {count} modules; heavy ones among them: {', '.join(heavy) or 'none'}")


if __name__ == "__main__":
    main()
