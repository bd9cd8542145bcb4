"""quadhil: firmware- and hardware-in-the-loop test bench for a MultiWii-class quadrotor flight controller."""

__version__ = "0.1.0"

import _signal
import os
import sys

if os.path.basename(sys.argv[0]) == "quadhil":
    # Run as the console script: until quadhil.cli.main() takes the signals over, a stop signal
    # ends the start-up quietly with its exit code, not with a KeyboardInterrupt traceback from
    # an import (the C module: `signal` itself imports enum, functools and collections first).
    for _signum in (_signal.SIGINT, _signal.SIGTERM):
        _signal.signal(_signum, lambda signum, frame: os._exit(128 + signum))
