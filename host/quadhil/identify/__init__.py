"""System identification: fit plant parameters to a recorded flight by replaying its inputs
(motor pulses or load-cell wrench) through the dynamics open loop (flightlog, replay, fit), check
the result in the closed loop with the firmware (confirm), and report it (report); plus the
paper's verification of a measured step as one run (verify)."""
