"""`quadhil freq`: a loop's frequency response in the emulated closed loop (experiments.freqresp):
bandwidth, gain and phase margin, sensitivity peak, a Bode plot and JSON."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from quadhil import axes
from quadhil.cli import options as opt
from quadhil.cli.values import Number

FREQ_EPILOG = """\
Two runs on the paper's rig for the loop's axis, each a logarithmic chirp after a 1 s hover:
on the loop's setpoint (the closed-loop response setpoint -> state, whose -3 dB point is the
bandwidth), and on the measurement the board is sent (the angle or position and its rate, as a
consistent perturbation: the loop broken at the measurement, L = -Y/M, S = M/N). Responses are
H1 estimates against the chirp (Welch), trusted where the coherence is >= 0.8. The phase margin
is at the gain crossover, the gain margin at the first phase crossover above it, the lower gain
margin (an unstable plant, such as the pitch stand's) at the last one below it."""


def register(sub) -> None:
    f = sub.add_parser("freq", help="a loop's frequency response: bandwidth, gain and phase "
                                    "margin, sensitivity peak, Bode plot",
                       epilog=FREQ_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    loops = list(dict.fromkeys(a.loop for a in axes.AXES.values()))
    f.add_argument("--loop", required=True, choices=loops, help="the loop to measure")
    f.add_argument("--amplitude", type=Number("--amplitude", 0, 1000, lo_open=True),
                   help="chirp amplitude, deg for an attitude loop (default 0.25), m for a "
                        "position loop (default 0.05)")
    f.add_argument("--f0", type=Number("--f0", 0, 100, lo_open=True, unit="Hz"),
                   help="start frequency, Hz (default 0.2 attitude, 0.05 position)")
    f.add_argument("--f1", type=Number("--f1", 0, 100, lo_open=True, unit="Hz"),
                   help="end frequency, Hz (default 31 attitude, 5 position)")
    f.add_argument("--duration", type=Number("--duration", 0, 3600, lo_open=True, unit="s"),
                   help="chirp length, s (default 120 attitude, 240 position)")
    opt.add_elf_option(f)
    opt.add_board_image_options(f)
    opt.add_out_option(f, "folder for the logs, freq.json and bode.png (default runs/freq-LOOP)")
    f.add_argument("--no-plot", action="store_true", help="skip the Bode PNG")
    opt.add_json_option(f)
    f.set_defaults(func=cmd_freq)


def _num(v, spec: str, unit: str) -> str:
    return "-" if v is None else f"{v:{spec}} {unit}"


def summary_lines(res) -> list[str]:
    g, p = res.figures, res.plan
    band = g.trusted_hz
    return [f"loop:               {g.loop} ({p.axis} on its rig), chirp {p.f0:g}-{p.f1:g} Hz "
            f"over {p.duration:g} s, amplitude "
            f"{axes.get(p.axis).display(p.amplitude):g} {axes.get(p.axis).unit}",
            f"bandwidth (-3 dB):  {_num(g.bandwidth_hz, '.2f', 'Hz')}",
            f"gain crossover:     {_num(g.crossover_hz, '.2f', 'Hz')}",
            f"phase margin:       {_num(g.phase_margin_deg, '.1f', 'deg')}",
            f"gain margin:        {_num(g.gain_margin_db, '.1f', 'dB')}"
            + (f" at {g.phase_crossover_hz:.2f} Hz" if g.phase_crossover_hz else
               " (no phase crossover in the trusted band)"),
            f"lower gain margin:  {_num(g.lower_gain_margin_db, '.1f', 'dB')}",
            f"sensitivity peak:   {_num(g.sensitivity_peak_db, '.2f', 'dB')}"
            + (f" at {g.sensitivity_peak_hz:.2f} Hz" if g.sensitivity_peak_hz else ""),
            "trusted band:       " + ("none" if band is None else
                                      f"{band[0]:.3g}-{band[1]:.3g} Hz (coherence >= 0.8)"),
            f"results:            {res.json_path}" + (f", {res.png}" if res.png else "")]


def cmd_freq(args) -> int:
    from quadhil.experiments import freqresp
    p = freqresp.plan(args.loop, args.amplitude, args.f0, args.f1, args.duration)
    out = Path(args.out or Path("runs") / f"freq-{args.loop}")
    res = freqresp.fly(p, opt.elf_path(args), opt.board_image(args), out,
                       plot=not args.no_plot)
    if args.json:
        print(json.dumps(json.loads(res.json_path.read_text())["figures"], indent=2))
    else:
        print("\n".join(summary_lines(res)))
    return 0
