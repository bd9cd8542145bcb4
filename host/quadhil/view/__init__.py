"""The live web view of a running closed loop (a ground station after the paper's Fig. 3):
3D attitude, live plots, the board's telemetry, the load-cell wrench, the state frame sent, and
the controls (arm, setpoints, PID gains, record). `start_view(channel)`; see server.py."""

from quadhil.view.server import ViewError, ViewServer, start_view

__all__ = ["ViewError", "ViewServer", "start_view"]
