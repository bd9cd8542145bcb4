"""The `quadhil` command: build and flash the board, run the emulated closed loop, serve the
emulated board on a pty / TCP port, tune PID gains on any target, plot and compare runs.

Exit codes: 0 success, 1 the run or check failed, 2 bad usage or input, 3 the target (port,
board, emulator) could not be reached or misbehaved."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from quadhil import axes
from quadhil.board.gains import read_gains, write_gains

from quadhil.cli import experiments as cli_experiments
from quadhil.cli import view as cli_view
from quadhil.cli.errors import EXIT_FAIL, EXIT_TARGET, EXIT_USAGE, CliError, parse_assignments


def progress_printer(label: str):
    """A one-line progress indicator on stderr (only when it is a terminal)."""
    tty = sys.stderr.isatty()
    t0 = time.monotonic()

    def show(k: int, n: int) -> None:
        if not tty:
            return
        pct = 100.0 * k / max(n, 1)
        sys.stderr.write(f"\r{label}: {pct:5.1f}%  {time.monotonic() - t0:6.1f} s")
        if k >= n:
            sys.stderr.write("\n")
        sys.stderr.flush()
    return show


def parse_vector(text: str, n: int, what: str) -> tuple[float, ...]:
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise CliError(f"{what}: expected {n} comma-separated numbers, got {text!r}") from None
    if len(v) != n:
        raise CliError(f"{what}: expected {n} comma-separated numbers, got {len(v)}")
    return v


# --- build / flash -------------------------------------------------------------------------

def cmd_build(args) -> int:
    from quadhil.pio import run_pio
    run_pio(["run", "-e", "megaatmega2560"])
    return 0


def cmd_flash(args) -> int:
    from quadhil.pio import run_pio
    port = Path(args.port)
    if not port.exists():
        raise CliError(f"no such port: {args.port} (is the board plugged in?)", EXIT_TARGET)
    try:
        run_pio(["run", "-e", "megaatmega2560", "-t", "upload", "--upload-port", args.port],
                timeout=args.timeout)
    except Exception as e:
        raise CliError(f"flashing {args.port} failed: {e}", EXIT_TARGET) from None
    return 0


# --- the emulated closed loop ----------------------------------------------------------------

def add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--elf", help="firmware ELF (default: the PlatformIO build output)")
    p.add_argument("--out", default="runs", help="folder for logs and plots (default: runs)")
    p.add_argument("--name", help="run name (default: from the scenario)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--dof", help="free degrees of freedom, subset of xyzrpy "
                                 "(default: the paper's rig for the axis)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="plant parameter override, e.g. kx=1.5 mass=1.3 (repeatable)")
    g = p.add_argument_group("disturbances (all seeded)")
    g.add_argument("--wind", default="0,0,0", help="constant wind force N, N frame: fx,fy,fz")
    g.add_argument("--gust", type=float, default=0.0, help="gust force std, N")
    g.add_argument("--lc-noise", type=float, default=0.0, help="load-cell noise std, N / N m")
    g.add_argument("--lc-bias", default="0,0,0,0,0,0", help="load-cell bias fx..mz")
    g.add_argument("--latency", type=float, default=0.0, help="telemetry latency, s")
    g.add_argument("--jitter", type=float, default=0.0, help="telemetry jitter, +- s")
    g.add_argument("--drop", type=float, default=0.0, help="HIL frame drop probability")
    p.add_argument("--source", help="state source set on the board before arming: hil, mocap "
                                    "or onboard (default: the board's config); a comma list, "
                                    "e.g. hil,mocap, flies the run in each and compares them")
    p.add_argument("--imu-noise", metavar="GYRO,ACC",
                   help="emulated MPU-6050 white noise std, rad/s and m/s^2 (seeded by --seed); "
                        "attaches the IMU with any source")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG")


def scenario_from_args(args):
    from quadhil import scenario as sc
    dist = sc.Disturbances(wind=parse_vector(args.wind, 3, "--wind"), gust_std=args.gust,
                           loadcell_noise=args.lc_noise,
                           loadcell_bias=parse_vector(args.lc_bias, 6, "--lc-bias"),
                           latency=args.latency, jitter=args.jitter, drop=args.drop)
    if not 0.0 <= args.drop < 1.0:
        raise CliError("--drop must be in [0, 1)")
    if args.jitter < 0 or args.jitter >= 0.008 or args.latency < 0:
        raise CliError("--latency must be >= 0 and --jitter in [0, 0.008) s")
    kw = {"disturbances": dist, "seed": args.seed}
    if args.dof:
        if not set(args.dof) <= set("xyzrpy"):
            raise CliError(f"--dof: letters from xyzrpy only, got {args.dof!r}")
        kw["free_dof"] = args.dof
    if getattr(args, "schedule", None):
        s = sc.from_csv(args.schedule, **kw)
    elif getattr(args, "axis", None) == "hover":
        s = sc.hover(args.window or 10.0, **kw)
    else:
        size = None
        if args.size is not None:
            size = math.radians(args.size) if args.axis in ("roll", "pitch", "yaw") else args.size
        s = sc.step(args.axis, size=size, window=args.window, **kw)
    return s.with_(name=args.name) if args.name else s


def parse_sources(args) -> list[str | None]:
    from quadhil import protocol
    if not getattr(args, "source", None):
        return [None]
    names = protocol.load().enum("source")
    sources = [x.strip() for x in args.source.split(",")]
    bad = [x for x in sources if x not in names]
    if bad or len(set(sources)) != len(sources):
        raise CliError(f"--source: distinct names from {', '.join(names)}, got {args.source!r}")
    return sources


def imu_from_args(args):
    if not getattr(args, "imu_noise", None):
        return None
    from quadhil.vehicle.sensors import ImuModel
    gyro, acc = parse_vector(args.imu_noise, 2, "--imu-noise")
    if gyro < 0 or acc < 0:
        raise CliError("--imu-noise: standard deviations must be >= 0")
    return ImuModel(noise_gyro=gyro, noise_acc=acc, seed=args.seed)


def run_lockstep(args, scenario, source: str | None = None):
    from quadhil.loop.lockstep import LockstepRun
    from quadhil.pio import firmware_elf_path
    elf = Path(args.elf) if args.elf else firmware_elf_path()
    out = Path(args.out)
    log = out / f"{scenario.name}.csv"
    channel = None
    pace = getattr(args, "speed", None)
    if getattr(args, "view", False):
        from quadhil.loop.live import LiveChannel
        channel = LiveChannel()
        channel.meta = {"scenario": scenario.name}
        pace = pace or 1.0
    if pace is not None and pace <= 0:
        raise CliError("--speed must be > 0")
    run = LockstepRun(elf, scenario, log, plant_params=parse_assignments(args.param, "--param"),
                      progress=progress_printer(scenario.name), live=channel, pace=pace,
                      source=source, imu=imu_from_args(args))
    view = cli_view.attach(args, channel) if channel else None
    try:
        return run.run()
    finally:
        if view:
            view.close()


def summarize(result, scenario) -> dict:
    from quadhil.analysis import metrics
    from quadhil.loop import runlog
    summary = {"log": str(result.log), "sim_s": round(result.sim_s, 3),
               "wall_s": round(result.wall_s, 3),
               "realtime_factor": round(result.realtime_factor, 2),
               "wall_share": {k: round(v / result.wall_s, 3) for k, v in result.breakdown.items()},
               "uart0": result.emulator["uart"][0]}
    if "source" in result.telemetry:
        from quadhil import protocol
        names = {v: k for k, v in protocol.load().enum("source").items()}
        summary["source"] = names.get(result.telemetry["source"], result.telemetry["source"])
    if scenario.step_axis:
        col, sp_col = runlog.AXIS_COLUMNS[scenario.step_axis]
        t, y = metrics.load_trace(result.log, value_col=col)
        _, target = metrics.load_trace(result.log, value_col=sp_col)
        start, goal = target[0], target[-1]
        err = y - goal
        step_t = next(t0 for t0, _ in scenario.schedule if t0 > 0)
        settled = metrics.settling_time(t, y, goal, axes.get(scenario.step_axis).settle_band,
                                        step_t)
        summary.update(axis=scenario.step_axis, target=float(goal),
                       final_error=float(err[-1]),
                       overshoot_pct=round(metrics.overshoot(y[t >= step_t], start, goal), 2),
                       settling_time_s=None if settled is None else round(settled, 3))
    return summary


def cmd_sim(args) -> int:
    scenario = scenario_from_args(args)
    sources = parse_sources(args)
    if len(sources) > 1:
        return compare_sources(args, scenario, sources)
    result = run_lockstep(args, scenario, sources[0])
    summary = summarize(result, scenario)
    reference = getattr(args, "reference", None)
    if reference and scenario.step_axis:
        from quadhil.analysis import metrics
        ref = metrics.load_trace(reference, axis=scenario.step_axis)
        run = metrics.load_trace(result.log, axis=scenario.step_axis)
        summary["vs_reference"] = metrics.compare(run, ref, scenario.step_axis,
                                                  target=summary["target"]).to_row()
    if scenario.step_axis and not args.no_plot:
        from quadhil.analysis.plot import step_plot
        png = step_plot(result.log, scenario.step_axis, result.log.with_suffix(".png"),
                        reference=reference)
        summary["plot"] = str(png)
    print(json.dumps(summary, indent=2) if args.json else format_summary(summary))
    return 0


def compare_sources(args, scenario, sources: list[str]) -> int:
    """The same scenario flown in each state source; the first is the reference (trace B of
    metrics.compare), every other is compared with it: RMSE and Pearson R, overlay plot."""
    if getattr(args, "view", False):
        raise CliError("--view flies one run: give a single --source")
    if not scenario.step_axis:
        raise CliError("--source with several sources compares step responses: give an axis")
    from quadhil.analysis import metrics
    runs = {}
    for src in sources:
        sc = scenario.with_(name=f"{scenario.name}-{src}")
        result = run_lockstep(args, sc, src)
        runs[src] = summarize(result, sc)
    ref = sources[0]
    ref_trace = metrics.load_trace(runs[ref]["log"], axis=scenario.step_axis)
    comparison = {}
    for src in sources[1:]:
        trace = metrics.load_trace(runs[src]["log"], axis=scenario.step_axis)
        c = metrics.compare(trace, ref_trace, scenario.step_axis, target=runs[ref]["target"])
        comparison[f"{src}_vs_{ref}"] = c.to_row()
    summary = {"axis": scenario.step_axis, "sources": sources, "runs": runs,
               "comparison": comparison}
    if not args.no_plot:
        from quadhil.analysis.plot import overlay_plot
        png = Path(args.out) / f"{scenario.name}-{'-'.join(sources)}.png"
        summary["plot"] = str(overlay_plot([(s, runs[s]["log"]) for s in sources],
                                           scenario.step_axis, png,
                                           title=f"{scenario.step_axis} step: "
                                                 f"{' vs '.join(sources)}"))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        lines = []
        for src in sources:
            lines += [f"== source {src}", format_summary(runs[src])]
        for name, row in comparison.items():
            lines += [f"== {name}"] + [f"{k:18s} {v}" for k, v in row.items()]
        if "plot" in summary:
            lines.append(f"overlay plot:   {summary['plot']}")
        print("\n".join(lines))
    return 0


def format_summary(s: dict) -> str:
    lines = [f"log:            {s['log']}"]
    if "source" in s:
        lines.append(f"source:         {s['source']}")
    if "plot" in s:
        lines.append(f"plot:           {s['plot']}")
    if "axis" in s:
        unit, k = ("deg", 180 / math.pi) if s["axis"] in ("roll", "pitch", "yaw") else ("m", 1.0)
        lines += [f"step:           {s['axis']} to {s['target'] * k:.3f} {unit}",
                  f"final error:    {s['final_error'] * k:+.3f} {unit}",
                  f"overshoot:      {s['overshoot_pct']:.1f} %",
                  "settling time:  " + ("not settled" if s["settling_time_s"] is None
                                        else f"{s['settling_time_s']:.2f} s")]
    if "vs_reference" in s:
        lines += [f"vs reference:   {k} = {v}" for k, v in s["vs_reference"].items()]
    share = ", ".join(f"{k} {100 * v:.0f}%" for k, v in s["wall_share"].items())
    lines += [f"emulated:       {s['sim_s']:.2f} s in {s['wall_s']:.2f} s wall "
              f"= {s['realtime_factor']:.1f}x real time ({share})",
              f"uart0:          {s['uart0']['in']} B in, {s['uart0']['out']} B out, "
              f"{s['uart0']['dropped']} dropped"]
    return "\n".join(lines)


# --- free-running emulated board -------------------------------------------------------------

def parse_hostport(text: str, what: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit():
        raise CliError(f"{what}: expected HOST:PORT, got {text!r}")
    return host or "127.0.0.1", int(port)


def cmd_emu(args) -> int:
    from quadhil.emulator import serve_cli
    from quadhil.pio import firmware_elf_path, repo_root
    from quadhil.board.client import DEFAULT_EMU_EEPROM
    if args.bind not in ("127.0.0.1", "localhost") and not args.allow_remote:
        raise CliError("MSP has no authentication and can arm motors and change gains: "
                       f"binding {args.bind} needs --allow-remote")
    elf = Path(args.elf) if args.elf else firmware_elf_path()
    if not elf.exists():
        raise CliError(f"firmware ELF {elf} not found: run `quadhil build`", EXIT_FAIL)
    eeprom = Path(args.eeprom) if args.eeprom else repo_root() / DEFAULT_EMU_EEPROM
    eeprom.parent.mkdir(parents=True, exist_ok=True)
    rig = None
    kw = {}
    if args.loadcell_udp:
        from quadhil.vehicle.loadcell import ClampedRigStream
        rig = ClampedRigStream(parse_hostport(args.loadcell_udp, "--loadcell-udp"))
        kw = {"on_slice": rig.on_slice, "slice_s": 0.002}
        print(f"load cell: udp://{rig.address[0]}:{rig.address[1]}", flush=True)
    try:
        return serve_cli(elf, pty=not args.no_pty, tcp_port=args.tcp, bind=args.bind,
                         realtime_factor=args.speed, duration=args.duration,
                         pty_link=args.pty_link, eeprom_path=str(eeprom), **kw)
    finally:
        if rig:
            rig.close()


# --- real-time HIL with a board and a load cell -----------------------------------------

def open_loadcell(spec: str, calibration: str | None):
    """udp://HOST:PORT or a serial URL: lines of six values; replay:FILE; nidaq:CHANNELS."""
    from quadhil.vehicle import loadcell
    import numpy as np
    cal = None
    if calibration:
        try:
            cal = np.loadtxt(calibration, delimiter=",")
        except (OSError, ValueError) as e:
            raise CliError(f"--calibration {calibration}: {e}") from None
    units = "volts" if cal is not None else "wrench"
    if spec.startswith("replay:"):
        return loadcell.ReplaySource(spec[len("replay:"):], units=units, calibration=cal)
    if spec.startswith("nidaq:"):
        if cal is None:
            raise CliError("nidaq: load cells need --calibration (6x6 volts -> wrench CSV)")
        return loadcell.NidaqSource(cal, channels=spec[len("nidaq:"):])
    try:
        return loadcell.LineStreamSource(spec, units=units, calibration=cal)
    except (OSError, ValueError) as e:
        raise CliError(f"--loadcell {spec}: {e}", EXIT_TARGET) from None


def cmd_hil(args) -> int:
    from quadhil.loop.realtime import HilError, RealtimeRun
    from quadhil.board.client import open_target
    scenario = scenario_from_args(args)
    source = open_loadcell(args.loadcell, args.calibration)
    channel = view = None
    if args.view:
        from quadhil.loop.live import LiveChannel
        channel = LiveChannel()
        channel.meta = {"scenario": scenario.name, "target": args.port}
    try:
        with open_target(args.port, timeout=0.5) as client:
            run = RealtimeRun(client, source, scenario, Path(args.out) / f"hil-{scenario.name}.csv",
                              tare_max_std=args.tare_max_std,
                              progress=progress_printer(scenario.name), live=channel)
            view = cli_view.attach(args, channel) if channel else None
            result = run.run()
    except (HilError, TimeoutError) as e:
        raise CliError(str(e), EXIT_FAIL) from None
    finally:
        source.close()
        if view:
            view.close()
    print(f"log:      {result.log}\n"
          f"steps:    {result.steps} at 125 Hz, {result.overruns} overruns\n"
          f"jitter:   mean {result.jitter_us['mean']:.0f} us, p99 {result.jitter_us['p99']:.0f} us, "
          f"max {result.jitter_us['max']:.0f} us")
    return 0


# --- PID gains on any target -----------------------------------------------------------------

def open_client(args):
    from quadhil.board.client import open_target
    return open_target(args.target, timeout=args.timeout,
                       eeprom=Path(args.eeprom) if args.eeprom else None)


def print_gains(gains: dict) -> None:
    from quadhil import protocol
    keys = protocol.load().gain_keys
    print(f"{'loop':8s} " + " ".join(f"{k:>10s}" for k in keys))
    for name, g in gains.items():
        print(f"{name:8s} " + " ".join(f"{g[k]:10.4g}" for k in keys))


def cmd_pid(args) -> int:
    with open_client(args) as c:
        if args.action == "get":
            gains = read_gains(c)
            print(json.dumps(gains, indent=2) if args.json else "", end="")
            if not args.json:
                print_gains(gains)
        elif args.action == "set":
            from quadhil import protocol
            protocol.load().loop_index(args.loop)
            changes = parse_assignments(args.values, "pid set")
            bad = set(changes) - {"kp", "ki", "kd", "i_limit", "out_limit"}
            if bad:
                raise CliError(f"pid set: unknown gain(s) {', '.join(sorted(bad))}; "
                               "use kp, ki, kd, i_limit, out_limit")
            g = read_gains(c)[args.loop]
            g.update(changes)
            write_gains(c, args.loop, g)
            print_gains({args.loop: g})
            if args.save:
                c.request("EEPROM_WRITE")
                print("saved to EEPROM")
        elif args.action == "save":
            c.request("EEPROM_WRITE")
            print("saved to EEPROM")
        elif args.action == "load":
            try:
                gains = json.loads(Path(args.file).read_text())
            except (OSError, json.JSONDecodeError) as e:
                raise CliError(f"pid load: cannot read {args.file}: {e}") from None
            for name, g in gains.items():
                write_gains(c, name, g)
            print_gains(read_gains(c))
            if args.save:
                c.request("EEPROM_WRITE")
                print("saved to EEPROM")
    return 0


# --- board config and trajectory table ----------------------------------------------------

def cmd_config(args) -> int:
    from quadhil import protocol
    proto = protocol.load()
    enums = {"source": proto.enum("source"), "setpoint_source": proto.enum("setpoint_source")}
    names = {k: {v: n for n, v in e.items()} for k, e in enums.items()}
    with open_client(args) as c:
        cfg = c.request("QH_CONFIG")
        if args.action == "set":
            fields = [f.name for f in proto["QH_SET_CONFIG"].inp.fields]
            for item in args.values:
                key, sep, value = item.partition("=")
                if not sep or key not in fields:
                    raise CliError(f"config set: expected NAME=VALUE with NAME one of "
                                   f"{', '.join(fields)}, got {item!r}")
                if key in enums:
                    if value not in enums[key]:
                        raise CliError(f"config set: {key} must be one of "
                                       f"{', '.join(enums[key])}, not {value!r}")
                    cfg[key] = enums[key][value]
                elif not value.isdigit():
                    raise CliError(f"config set: {key} needs a whole number, got {value!r}")
                else:
                    cfg[key] = int(value)
            c.request("QH_SET_CONFIG", cfg)
            cfg = c.request("QH_CONFIG")
            if args.save:
                c.request("EEPROM_WRITE")
        shown = {k: names[k].get(v, v) if k in names else v for k, v in cfg.items()}
        print(json.dumps(shown, indent=2) if args.json else
              "\n".join(f"{k:16s} {v}" for k, v in shown.items()))
    return 0


def read_waypoints(path: str):
    """CSV rows t_s, x_m, y_m, z_m, yaw_deg[, interp]; a header line is allowed."""
    import csv
    from quadhil.board.trajectory import Waypoint
    points = []
    try:
        with open(path, newline="") as f:
            for n, row in enumerate(csv.reader(f), 1):
                if not row or row[0].strip().startswith("#"):
                    continue
                try:
                    t, x, y, z, yaw = (float(v) for v in row[:5])
                except ValueError:
                    if n == 1:
                        continue            # header
                    raise CliError(f"{path}: line {n}: expected t_s,x_m,y_m,z_m,yaw_deg"
                                   f"[,interp], got {','.join(row)}") from None
                interp = row[5].strip() if len(row) > 5 else "step"
                points.append(Waypoint(t, x, y, z, math.radians(yaw), interp))
    except OSError as e:
        raise CliError(f"cannot read {path}: {e}") from None
    return points


def cmd_traj(args) -> int:
    from quadhil.board import trajectory as tr
    with open_client(args) as c:
        if args.action == "upload":
            if not args.file:
                raise CliError("traj upload: give the waypoint CSV")
            print(f"uploaded {tr.upload(c, read_waypoints(args.file))} points")
            if args.save:
                tr.save(c)
                print("saved to EEPROM")
        elif args.action == "download":
            print("t_s,x_m,y_m,z_m,yaw_deg,interp")
            for p in tr.download(c):
                print(f"{p.t:g},{p.x:g},{p.y:g},{p.z:g},{math.degrees(p.yaw):.2f},{p.interp}")
        else:
            print(json.dumps(getattr(tr, args.action)(c)))
    return 0


# --- plots and comparisons -------------------------------------------------------------------

def cmd_plot(args) -> int:
    from quadhil.analysis import plot
    out = Path(args.output) if args.output else Path(args.log).with_suffix(".png")
    if args.columns:
        plot.plot_log(args.log, args.columns.split(","), out)
    else:
        plot.step_plot(args.log, args.axis, out, reference=args.reference)
    print(out)
    return 0


def cmd_compare(args) -> int:
    from quadhil.analysis import metrics
    from quadhil.loop import runlog
    ta = metrics.load_trace(args.a, value_col=args.column, axis=args.axis)
    tb = metrics.load_trace(args.b, value_col=args.column_b or args.column, axis=args.axis)
    target = args.target
    if target is None:
        try:
            target = metrics.load_trace(args.a, value_col=runlog.AXIS_COLUMNS[args.axis][1])[1][-1]
        except ValueError:
            target = None
    c = metrics.compare(ta, tb, args.axis, target=target)
    print(json.dumps(c.to_row(), indent=2) if args.json else
          "\n".join(f"{k:18s} {v}" for k, v in c.to_row().items()))
    return 0


# --- argument parsing ------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="quadhil", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)

    sub.add_parser("build", help="build the firmware (PlatformIO env megaatmega2560)")

    f = sub.add_parser("flash", help="flash the firmware to a board")
    f.add_argument("--port", required=True, help="serial port of the board, e.g. /dev/ttyACM0")
    f.add_argument("--timeout", type=float, default=120.0, help="give up after this many s")

    s = sub.add_parser("sim", help="emulated closed loop (lockstep): a step response by default")
    s.add_argument("--axis", default="pitch",
                   choices=["roll", "pitch", "yaw", "x", "y", "z", "hover"])
    s.add_argument("--size", type=float, help="step size: deg for roll/pitch/yaw, m for x/y/z "
                                              "(default: the paper's)")
    s.add_argument("--window", type=float, help="s flown after the step (default: the paper's)")
    s.add_argument("--json", action="store_true", help="print the summary as JSON")
    s.add_argument("--schedule", metavar="CSV",
                   help="fly a setpoint schedule instead of a step: rows t_s,mode,x_m,y_m,z_m,"
                        "roll_deg,pitch_deg,yaw_deg")
    s.add_argument("--speed", type=float, help="pace at this x real time (default: as fast as "
                                               "possible; 1 with --view)")
    add_run_options(s)
    cli_view.add_view_options(s)

    st = sub.add_parser("step", help="the paper's step response on one axis (yaw 30 deg, "
                                     "pitch 15 deg, z 1.25 m, x 0.75 m), plotted against a "
                                     "reference trace if given")
    st.add_argument("axis", choices=["roll", "pitch", "yaw", "x", "y", "z"])
    st.add_argument("--size", type=float, help="deg for roll/pitch/yaw, m for x/y/z")
    st.add_argument("--window", type=float, help="s after the step (paper: 5, 5, 14, 10)")
    st.add_argument("--reference", help="measured/reference trace CSV: overlaid and compared")
    st.add_argument("--json", action="store_true")
    add_run_options(st)

    e = sub.add_parser("emu", help="free-running emulated board on a pty and/or TCP port")
    e.add_argument("--elf")
    e.add_argument("--tcp", type=int, default=None, help="also serve MSP on this TCP port "
                                                          "(0 picks a free one)")
    e.add_argument("--bind", default="127.0.0.1", help="TCP address (default loopback only)")
    e.add_argument("--allow-remote", action="store_true",
                   help="allow --bind to a non-loopback address")
    e.add_argument("--no-pty", action="store_true")
    e.add_argument("--speed", type=float, default=1.0, help="pace at this x real time")
    e.add_argument("--duration", type=float, help="stop after this many wall seconds")
    e.add_argument("--eeprom", help="EEPROM file (default .quadhil/emu-eeprom.bin)")
    e.add_argument("--pty-link", help="also make this symlink to the pty")
    e.add_argument("--loadcell-udp", metavar="HOST:PORT",
                   help="stream the clamped rig's load-cell wrench there (for `quadhil hil`)")

    h = sub.add_parser("hil", help="real-time HIL: a board (or `quadhil emu`) + a load cell")
    h.add_argument("--port", required=True, help="the board: /dev/ttyUSB0, socket://host:port")
    h.add_argument("--loadcell", required=True,
                   help="udp://HOST:PORT or a serial URL (lines of 6 values), replay:FILE.csv, "
                        "or nidaq:Dev1/ai0:5")
    h.add_argument("--calibration", help="6x6 CSV matrix volts -> wrench (raw-volt sources)")
    h.add_argument("--tare-max-std", type=float, default=0.2,
                   help="refuse to arm if the tare's std exceeds this (N, N m)")
    h.add_argument("--axis", default="hover",
                   choices=["roll", "pitch", "yaw", "x", "y", "z", "hover"])
    h.add_argument("--size", type=float)
    h.add_argument("--window", type=float)
    h.add_argument("--out", default="runs")
    h.add_argument("--name")
    h.add_argument("--dof", help="free degrees of freedom of the simulated rig (xyzrpy)")
    cli_view.add_view_options(h)
    # Disturbances are the emulated plant's; the real rig brings its own.
    h.set_defaults(seed=0, wind="0,0,0", gust=0.0, lc_noise=0.0, lc_bias="0,0,0,0,0,0",
                   latency=0.0, jitter=0.0, drop=0.0)

    d = sub.add_parser("pid", help="read, write and persist PID gains on a target")
    d.add_argument("action", choices=["get", "set", "save", "load"])
    d.add_argument("loop", nargs="?", help="set: loop name (roll, pitch, yaw, alt, pos_x, pos_y)")
    d.add_argument("values", nargs="*", help="set: kp=.. ki=.. kd=.. i_limit=.. out_limit=..")
    d.add_argument("--target", default="emu",
                   help="/dev/ttyUSB0, socket://host:port, loop:// or emu (default)")
    d.add_argument("--file", help="load: JSON file as written by `pid get --json`")
    d.add_argument("--save", action="store_true", help="set/load: also write to EEPROM")
    d.add_argument("--json", action="store_true")
    d.add_argument("--timeout", type=float, default=0.5, help="reply timeout per request, s")
    d.add_argument("--eeprom", help="emu target: EEPROM file (default .quadhil/emu-eeprom.bin)")

    cf = sub.add_parser("config", help="read or set the board's config (state source, setpoint "
                                       "source, failsafe, telemetry port, motor limits)")
    cf.add_argument("action", choices=["get", "set"])
    cf.add_argument("values", nargs="*", help="set: NAME=VALUE, e.g. source=mocap "
                                              "setpoint_source=rc failsafe_ms=150")
    cf.add_argument("--save", action="store_true", help="set: also write to EEPROM")
    tj = sub.add_parser("traj", help="the board's preprogrammed trajectory table")
    tj.add_argument("action", choices=["upload", "download", "start", "stop", "clear", "save",
                                       "status"])
    tj.add_argument("file", nargs="?", help="upload: CSV of t_s,x_m,y_m,z_m,yaw_deg[,interp "
                                            "step|linear]")
    tj.add_argument("--save", action="store_true", help="upload: also write to EEPROM")
    for q in (cf, tj):
        q.add_argument("--target", default="emu",
                       help="/dev/ttyUSB0, socket://host:port or emu (default)")
        q.add_argument("--timeout", type=float, default=0.5)
        q.add_argument("--eeprom", help="emu target: EEPROM file")
        q.add_argument("--json", action="store_true")

    pl = sub.add_parser("plot", help="plot a run log")
    pl.add_argument("log")
    pl.add_argument("--axis", default="pitch", choices=["roll", "pitch", "yaw", "x", "y", "z"])
    pl.add_argument("--columns", help="comma-separated columns instead of a step plot")
    pl.add_argument("--reference", help="reference trace CSV to overlay")
    pl.add_argument("-o", "--output")

    c = sub.add_parser("compare", help="paper metrics between two traces: RMSE, R, O, f_med")
    c.add_argument("a")
    c.add_argument("b")
    c.add_argument("--axis", required=True, choices=["roll", "pitch", "yaw", "x", "y", "z"])
    c.add_argument("--column", help="value column (default: the axis's state column)")
    c.add_argument("--column-b", help="value column in B if it differs")
    c.add_argument("--target", type=float, help="step target for overshoot (default: A's setpoint)")
    c.add_argument("--json", action="store_true")
    cli_experiments.register(sub)
    cli_view.register(sub)
    return p


COMMANDS = {"build": cmd_build, "flash": cmd_flash, "sim": cmd_sim, "step": cmd_sim, "emu": cmd_emu, "hil": cmd_hil,
            "pid": cmd_pid, "config": cmd_config, "traj": cmd_traj, "plot": cmd_plot,
            "compare": cmd_compare}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "pid":
        if args.action == "set" and not (args.loop and args.values):
            raise SystemExit("quadhil pid set: give a loop and NAME=VALUE pairs")
        if args.action == "load" and not args.file:
            raise SystemExit("quadhil pid load: give --file")
    from quadhil.loop.hil_frame import StateOutOfRange
    from quadhil.loop.lockstep import RunError
    from quadhil.board.msp import MspError
    from quadhil.pio import PioError
    codes = ((CliError, None), (MspError, EXIT_TARGET), (PioError, EXIT_FAIL),
             (RunError, EXIT_FAIL), (StateOutOfRange, EXIT_FAIL), ((ValueError, FileNotFoundError), EXIT_USAGE))
    try:
        return {**COMMANDS, **cli_experiments.COMMANDS, **cli_view.COMMANDS}[args.command](args)
    except KeyboardInterrupt:
        print("quadhil: interrupted", file=sys.stderr)
        return 130
    except Exception as e:
        for kind, code in codes:
            if isinstance(e, kind):
                print(f"quadhil: error: {e}", file=sys.stderr)
                return e.code if code is None else code
        raise


if __name__ == "__main__":
    sys.exit(main())
