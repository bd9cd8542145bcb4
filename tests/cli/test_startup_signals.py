"""A stop signal at any instant of the command's start-up (the interpreter's, the imports of
numpy, scipy and the emulator) ends it quietly with 130 (SIGINT) or 143 (SIGTERM): no
KeyboardInterrupt or ImportError traceback. Statistical: before this guard about 1 start-up in
40 printed one, so this short version rarely catches a regression by itself. Not covered: a
SIGINT in the interpreter's own first milliseconds, before the first line of quadhil runs
(CPython importing `site`, or finding the quadhil package), which only CPython can handle."""

import random
import signal
import subprocess
import sys
import time
from pathlib import Path

QUADHIL_FRAME = f"{Path(__file__).parents[2] / 'host' / 'quadhil'}"
TRIALS = 12     # 150 in a row passed by hand; more would slow the suite


def test_signals_during_start_up_end_quietly(tmp_path):
    quadhil = str(Path(sys.executable).with_name("quadhil"))
    rng = random.Random(11)
    loud = []
    for _ in range(TRIALS):
        p = subprocess.Popen([quadhil, "pid", "get", "--eeprom", str(tmp_path / "ee.bin")],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        time.sleep(rng.uniform(0.0, 0.35))
        sig = rng.choice([signal.SIGINT, signal.SIGTERM])
        p.send_signal(sig)
        _, err = p.communicate(timeout=30)
        if "init_import_site" in err or ("Traceback" in err and QUADHIL_FRAME not in err):
            continue            # before any quadhil code ran: CPython's own start-up
        if p.returncode not in (0, 128 + sig, -sig) or "Traceback" in err or "Fatal" in err:
            loud.append((sig.name, p.returncode, err[-300:]))
    assert loud == []
