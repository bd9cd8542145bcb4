"""quadhil: firmware- and hardware-in-the-loop test bench for a MultiWii-class quadrotor flight controller."""

__version__ = "0.1.0"
