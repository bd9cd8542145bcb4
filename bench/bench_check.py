#!/usr/bin/env python3
"""Wall time of `quadhil check` on the default flight baseline (the paper's pitch, yaw, z and
x steps and a hover, factory gains), as CI pays it; target under 10 s on 2 cores. Median of
--repeat checks.

    .venv/bin/python bench/bench_check.py [--jobs 2] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from contextlib import redirect_stdout
from io import StringIO
from pathlib import Path

from quadhil import cli


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        board = ["--eeprom", str(d / "none.bin"), "--jobs", str(a.jobs)]
        with redirect_stdout(StringIO()):
            assert cli.main(["baseline", "--out", str(d / "b.json"), *board]) == 0
        walls = []
        for _ in range(a.repeat):
            start = time.monotonic()
            with redirect_stdout(StringIO()):
                assert cli.main(["check", str(d / "b.json"), *board]) == 0
            walls.append(time.monotonic() - start)
    print(f"quadhil check, default baseline (5 scenarios), {a.jobs} jobs: median "
          f"{statistics.median(walls):.2f} s wall (runs: {', '.join(f'{w:.2f}' for w in walls)}; "
          "target < 10 s)")


if __name__ == "__main__":
    main()
