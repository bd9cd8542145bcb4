"""Identification accuracy and wall time: the firmware under the emulator flies a waypoint
flight (x, y, a climb with a yaw) with hidden plant parameters and load-cell noise; the log is
fitted from the model's defaults by motor-pulse replay (all body parameters and tau), by wrench
replay (the body parameters), and as a motion-capture log (states with measurement noise and
pulses). Prints each parameter's error in % and the fit's wall time."""

import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests" / "identify"))

from conftest import HIDDEN, waypoint_scenario  # noqa: E402

from quadhil.identify import fit, flightlog, replay  # noqa: E402
from quadhil.loop.lockstep import LockstepRun  # noqa: E402
from quadhil.pio import firmware_elf_path  # noqa: E402


def main() -> None:
    truth = {**HIDDEN, "tau": 0.05}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "waypoints.csv"
        LockstepRun(firmware_elf_path(), waypoint_scenario(), path, plant_params=HIDDEN).run()
        log = flightlog.load(path)
        for kind, names in (("motors", [*HIDDEN, "tau"]), ("wrench", list(HIDDEN))):
            t0 = time.perf_counter()
            res = fit.identify(replay.Replay(log, kind, 1.0), names, replay.defaults())
            wall = time.perf_counter() - t0
            print(f"{kind} replay, {log.rows} rows, {len(names)} parameters: {wall:.1f} s wall, "
                  f"{res.nfev} evaluations")
            for e in res.estimates:
                flag = "" if e.identifiable else f"  NOT identifiable: {e.reason}"
                print(f"  {e.name:5s} true {truth[e.name]:<8.4g} estimate {e.value:<9.4g} "
                      f"error {100 * (e.value / truth[e.name] - 1):+6.2f} %{flag}")


if __name__ == "__main__":
    main()
