"""Identification accuracy and wall time: the firmware under the emulator flies a waypoint
flight (x, y, a climb with a yaw) with hidden plant parameters and load-cell noise; the log is
fitted from the model's defaults by motor-pulse replay (all body parameters and tau), by wrench
replay (the body parameters), and as a motion-capture log (states with measurement noise and
pulses: drag, mass, tau; kt given), each with 0.5 s and 1 s segments. Prints each parameter's
error in % with its 95 % half-width, and the fit's wall time."""

import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests" / "identify"))

from ident_logs import HIDDEN, mocap_copy, waypoint_scenario  # noqa: E402

from quadhil.identify import fit, flightlog, replay  # noqa: E402
from quadhil.loop.lockstep import LockstepRun  # noqa: E402
from quadhil.pio import firmware_elf_path  # noqa: E402

DRAG_MASS = ["kx", "ky", "kz", "cx", "cy", "cz", "mass"]


def main() -> None:
    truth = {**HIDDEN, "tau": 0.05}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "waypoints.csv"
        LockstepRun(firmware_elf_path(), waypoint_scenario(), path, plant_params=HIDDEN).run()
        mocap = mocap_copy(path, Path(tmp) / "mocap.csv")
        known = {k: v for k, v in HIDDEN.items() if k not in DRAG_MASS}
        cases = (("sim log, motor pulses", path, "motors", [*HIDDEN, "tau"], {}),
                 ("sim log, wrench", path, "wrench", list(HIDDEN), {}),
                 ("motion-capture log (inertias given)", mocap, "motors", [*DRAG_MASS, "tau"],
                  known))
        for label, log_path, kind, names, given in cases:
            log = flightlog.load(log_path)
            for segment in (0.5, 1.0):
                t0 = time.perf_counter()
                res = fit.identify(replay.Replay(log, kind, segment), names,
                                   {**replay.defaults(), **given})
                wall = time.perf_counter() - t0
                print(f"{label}: {log.rows} rows, {len(names)} parameters, {segment:g} s "
                      f"segments: {wall:.1f} s wall, {res.nfev} evaluations")
                for e in res.estimates:
                    flag = "" if e.identifiable else f"  NOT identifiable: {e.reason}"
                    print(f"  {e.name:5s} true {truth[e.name]:<8.4g} estimate {e.value:<9.4g} "
                          f"error {100 * (e.value / truth[e.name] - 1):+6.2f} % "
                          f"(+-{100 * fit.Z95 * e.sigma / e.value:.2f} %){flag}")


if __name__ == "__main__":
    main()
