"""System identification: fit plant parameters to a recorded flight by replaying its inputs
(motor pulses or load-cell wrench) through the dynamics open loop (flightlog, replay, fit), check
the result in the closed loop with the firmware (confirm), and report it (report); plus the
paper's verification of a measured step as one run (verify).

The defaults the CLI's parser shows are here, so it reads them without loading the fit."""

INPUTS = ("motors", "wrench")   # what a replay feeds the dynamics: motor pulses or the wrench
# s of open-loop replay per segment: of 0.5, 1 and 2 s on a noisy closed-loop flight, 0.5 s
# gave the smallest errors (docs/identify.md).
SEGMENT_S = 0.5
