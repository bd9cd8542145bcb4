"""Which loops a tuning searches, in which stages, on which step.

Nested loops (docs/design.md, Controller): the position loops' output is the attitude loops'
setpoint. Sequential tuning takes the inner loops first, each on its own axis's step (pitch on
the pitch step, flown in attitude mode so the outer loops are off), then the outer ones on top of
the tuned inner loops; joint tuning searches every listed loop at once on the --axis step."""

from __future__ import annotations

from quadhil import axes, protocol
from quadhil.board.gains import LOOPS
from quadhil.experiments.errors import ExperimentError

STRATEGIES = ("sequential", "joint")
# Measured with bench/bench_tune.py compare (pitch + pos_x, kp/ki/kd, Nelder-Mead from the
# factory gains, 60 runs each): x-step cost 0.0757 -> sequential 0.0107, joint 0.0085; but the
# joint search's pitch gains fly the pitch step at 0.357 (default 0.109, sequential 0.002): it
# fits the inner loop to the small tilts of the x step only. Sequential costs 0.002 on the
# x step and keeps both steps good, so it is the default; joint is there for the x step alone.
DEFAULT_STRATEGY = "sequential"
# Loops (by name) whose own step is each axis: pitch -> pitch, pos_x -> x, alt -> z.
LOOP_AXIS = {a.loop: name for name, a in axes.AXES.items()}


def check_loops(loops) -> tuple[str, ...]:
    """Known loops, each once, inner before outer (stable otherwise)."""
    loops = tuple(loops)
    if not loops:
        raise ExperimentError(f"--loops: no loop given; loops are {', '.join(LOOPS)}")
    for loop in loops:
        if loop not in LOOPS:
            raise ExperimentError(f"--loops: unknown loop {loop!r}; loops are "
                                  f"{', '.join(LOOPS)}")
        if loops.count(loop) > 1:
            raise ExperimentError(f"--loops: {loop} is listed twice")
    return tuple(sorted(loops, key=is_outer))


def is_outer(loop: str) -> bool:
    """A loop whose output is another loop's setpoint (a tilt in rad, not a pulse in us)."""
    lp = protocol.load().loops[protocol.load().loop_index(loop)]
    return lp["output_unit"] != "us"


def stages(loops: tuple[str, ...], axis: str, strategy: str | None,
           one_trace: bool = False) -> tuple[str, list[tuple[tuple[str, ...], str]]]:
    """(the strategy, [(loops of the stage, its step axis)]). One loop: one stage on `axis`.
    one_trace (a --reference): one recorded step, so the loops are searched jointly on it."""
    if strategy is not None and strategy not in STRATEGIES:
        raise ExperimentError(f"unknown strategy {strategy!r}; use one of "
                              f"{', '.join(STRATEGIES)}")
    if len(loops) == 1:
        return "single", [(loops, axis)]
    if one_trace:
        if strategy == "sequential":
            raise ExperimentError("--reference is one recorded step: the loops are tuned "
                                  "jointly on it; drop --strategy sequential")
        strategy = "joint"
    strategy = strategy or DEFAULT_STRATEGY
    if strategy == "joint":
        return strategy, [(loops, axis)]
    last = LOOP_AXIS[loops[-1]]
    if axis != last:
        flown = ", ".join(f"{lp} on {LOOP_AXIS[lp]}" for lp in loops)
        raise ExperimentError(f"--axis {axis}: in sequence each loop flies its own step "
                              f"({flown}), so --axis must be {last}, the last one's; or tune "
                              f"them together on {axis} with --strategy joint")
    return strategy, [((lp,), LOOP_AXIS[lp]) for lp in loops]
