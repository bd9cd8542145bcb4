"""Pre-script for `pio run -t upload`, with the official or the offline AVR platform.

Port auto-detection picks a fake /dev/ttyS0 in containers, and avrdude 7.1 with `-c wiring`
spins forever on a port it cannot open: so require an existing port up front, and bound the
upload's run time.
"""

import glob
import sys

from SCons.Script import COMMAND_LINE_TARGETS, Import

Import("env")

UPLOAD_TIMEOUT_S = 90  # writing and verifying all 248 KB of flash at 115200 baud takes ~45 s

if "upload" in COMMAND_LINE_TARGETS:
    port = env.subst("$UPLOAD_PORT")
    pioenv = env["PIOENV"]
    if not port:
        sys.stderr.write(
            "Error: no upload port given. Name the board's serial port, e.g.\n"
            f"  pio run -e {pioenv} -t upload --upload-port /dev/ttyACM0\n"
            f"(or set upload_port = /dev/ttyACM0 in [env:{pioenv}]).\n"
        )
        env.Exit(1)
    if not glob.glob(port):  # glob: PlatformIO also accepts patterns like /dev/ttyUSB*
        present = sorted(glob.glob("/dev/ttyACM*") + glob.glob("/dev/ttyUSB*"))
        sys.stderr.write(
            f"Error: upload port {port} does not exist. Is the board plugged in?\n"
            f"Serial ports present: {' '.join(present) or 'none'}\n"
        )
        env.Exit(1)

    def bound_upload_time(target, source, env):
        # At run time, because the platform's builder replaces UPLOADCMD after this script.
        env.Replace(UPLOADCMD=f"timeout --kill-after=5 {UPLOAD_TIMEOUT_S} " + env["UPLOADCMD"])
        print(f"Upload limited to {UPLOAD_TIMEOUT_S} s (exit status 124 = timed out)")

    env.AddPreAction("upload", bound_upload_time)
