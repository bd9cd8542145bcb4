#!/usr/bin/env python3
"""Firmware budgets under the emulator, cycle-exact: CPU time per 8 ms HIL period (busy cycles
= emulated cycles minus cycles asleep, per step), the firmware's own control-law timing
(its Timer2 stopwatch, 4 us resolution, QH_TELEMETRY cycle_us / cycle_max_us), idle
fraction, the HIL-state latency (a frame's last byte on the wire to the new motor commands in
the compare registers, exact to 10 us, over the tick's phase; alone and with a ground tool
polling the radio port), the idle duty disarmed on the desk (no host: busy
cycles per 1 kHz tick over the second after a 1 s boot), stack high-water mark (QH_BOARD_INFO), and static RAM / flash from
the ELF. --source mocap or onboard flies the board on its emulated MPU-6050 (read and filtered
at 250 Hz, the default IMU noise 0.005 rad/s, 0.05 m/s^2), so the figures include the onboard
attitude path.

    .venv/bin/python bench/bench_firmware.py [--axis x] [--source hil|mocap|onboard]
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from quadhil import protocol, scenario
from quadhil.board import msp
from quadhil.emulator import Emulator
from quadhil.loop.lockstep import LockstepRun
from quadhil.pio import firmware_elf_path
from quadhil.vehicle.sensors import ImuModel

F_CPU = 16e6


def elf_sizes(elf: Path) -> dict:
    out = subprocess.run(["avr-size", "-A", str(elf)], capture_output=True, text=True,
                         check=True).stdout
    sec = {ln.split()[0]: int(ln.split()[1]) for ln in out.splitlines()
           if ln.startswith(".") and len(ln.split()) >= 2 and ln.split()[1].isdigit()}
    return {"flash": sec.get(".text", 0) + sec.get(".data", 0),
            "ram": sec.get(".data", 0) + sec.get(".bss", 0) + sec.get(".noinit", 0)}


def idle_busy_per_tick(elf: str) -> float:
    """Busy cycles per 1 ms tick of a disarmed board with nothing talking to it."""
    with tempfile.TemporaryDirectory() as tmp, \
            Emulator(elf, eeprom_path=str(Path(tmp) / "ee.bin")) as emu:
        emu.run_to(int(F_CPU))
        s0 = emu.stats()
        emu.run_to(int(2 * F_CPU))
        s1 = emu.stats()
    busy = (s1["cycles"] - s0["cycles"]) - (s1["sleep_cycles"] - s0["sleep_cycles"])
    return busy / 1000


# A ground tool's poll beside the HIL stream: MultiWiiConf's first ten reads, every 100 ms.
GROUND_POLL = ["IDENT", "STATUS", "RAW_IMU", "SERVO", "MOTOR", "RC", "ATTITUDE", "ALTITUDE",
               "ANALOG", "RC_TUNING"]


def hil_latency_s(elf: str, ground_tool: bool = False) -> tuple[list[float], int]:
    """Seconds from a HIL frame's last byte (at the wire's 11 bits a byte) to the new motor
    commands, on an armed board streaming frames, for 25 frames spread over the 1 ms tick's
    phase; and the HIL frames the board missed. ground_tool: a ground tool polls the radio
    port (USART1) meanwhile, every 100 ms, and each period also asks QH_TELEMETRY."""
    p = protocol.load()

    def request(name: str, **values) -> bytes:
        return msp.encode(p[name].id, p[name].inp.pack(values) if p[name].inp else b"")

    def hil(seq: int, pitch: int = 0) -> bytes:
        return request("QH_HIL_STATE", seq=seq % 256, roll=0, pitch=pitch, yaw=0, p=0, q=0, r=0,
                       x=0, y=0, z=0, vx=0, vy=0, vz=0)

    period = int(F_CPU) // p.raw["link"]["hil_rate_hz"]
    byte_cycles = int(F_CPU) * 11 // p.raw["link"]["baud"]
    b, c = p.raw["board"], p.raw["controller"]
    radio = request("QH_SET_CONFIG", failsafe_ms=p.raw["link"]["failsafe_ms"], source=0,
                    telemetry_uart=1, motor_min_us=b["motor_min_us"],
                    motor_idle_us=b["motor_idle_us"], motor_max_us=b["motor_max_us"],
                    hover_us=c["hover_us"], setpoint_source=0)
    poll = b"".join(request(n) for n in GROUND_POLL)
    latencies = []

    def hil_frames(emu) -> int:
        emu.uart_read(0)
        emu.uart_write(0, request("QH_TELEMETRY"))
        emu.step(period)
        frames = msp.FrameParser().feed(emu.uart_read(0))
        payload = next(pl for _, cmd, pl in frames if cmd == p["QH_TELEMETRY"].id)
        return p["QH_TELEMETRY"].out.unpack(payload)["hil_frames"]

    with tempfile.TemporaryDirectory() as tmp, \
            Emulator(elf, eeprom_path=str(Path(tmp) / "ee.bin")) as emu:
        for i in range(50):     # boot, then level frames, armed at the 45th
            extra = request("QH_ARM", arm=1) if i == 45 else radio if i == 40 and ground_tool else b""
            emu.step_with_input(period, 0, hil(i) + extra)
        taken = hil_frames(emu)
        sent = 0
        for k in range(125):
            if ground_tool and k % 12 == 0:
                emu.uart_write(1, poll)
            if k % 5 == 0:      # 37 us later each time: the frames sample the 1 ms tick's phase
                emu.step(37 * 16)
            before = list(emu.motors_us())
            frame = hil(100 + k, pitch=1000 * ((k + 1) % 2))
            emu.uart_write(0, frame + (request("QH_TELEMETRY") if ground_tool else b""))
            start = emu.cycle
            last_byte = start + len(frame) * byte_cycles
            sent += 1
            if k % 5 == 0:
                while list(emu.motors_us()) == before:
                    emu.step(160)
                    if emu.cycle - last_byte > F_CPU / 100:
                        raise RuntimeError("the board did not answer a HIL frame within 10 ms")
                latencies.append((emu.cycle - last_byte) / F_CPU)
            emu.run_to(start + period)
            emu.uart_read(1)
        taken = hil_frames(emu) - taken
    return latencies, sent - taken


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--axis", default="x")
    ap.add_argument("--elf", default=str(firmware_elf_path()))
    ap.add_argument("--source", choices=protocol.load().enum("source"), default="hil")
    a = ap.parse_args()
    busy = []
    prev = {}

    info_id = protocol.load()["QH_BOARD_INFO"].id

    def sample(run):
        if len(busy) == 1000:        # ask the flying board for its stack high-water mark
            run.emu.uart_write(0, msp.encode(info_id))
        s = run.emu.stats()
        if prev:
            busy.append((s["cycles"] - prev["c"]) - (s["sleep_cycles"] - prev["s"]))
        prev.update(c=s["cycles"], s=s["sleep_cycles"])

    with tempfile.TemporaryDirectory() as tmp:
        imu = None if a.source == "hil" else ImuModel(noise_gyro=0.005, noise_acc=0.05, seed=1)
        run = LockstepRun(a.elf, scenario.step(a.axis), Path(tmp) / "run.csv", on_step=sample,
                          source=a.source, imu=imu)
        r = run.run()
    payload = next(p for d, cmd, p in run.link.matcher.unmatched if cmd == info_id and d == ">")
    info = protocol.load()["QH_BOARD_INFO"].out.unpack(payload)
    busy = np.array(busy[1:], dtype=float)
    period = 0.008 * F_CPU
    t = r.telemetry
    sizes = elf_sizes(Path(a.elf))
    print(f"firmware {a.elf}")
    print(f"HIL period (8 ms, {a.axis} step, source {a.source}, position mode, telemetry polled "
          f"at 25 Hz):")
    print(f"  CPU busy per period: mean {busy.mean() / 16:.0f} us, worst {busy.max() / 16:.0f} us "
          f"({100 * busy.mean() / period:.1f} % / {100 * busy.max() / period:.1f} % of 8 ms)")
    print(f"  idle fraction: {r.emulator['sleep_fraction']:.3f}")
    print(f"  control law (the firmware's own 4 us stopwatch): last {t.get('cycle_us')} us, "
          f"worst {t.get('cycle_max_us')} us")
    for ground, what in ((False, ""), (True, ", a ground tool polling 10 requests every "
                                             "100 ms on the radio port")):
        lat, lost = hil_latency_s(a.elf, ground_tool=ground)
        print(f"  HIL-state latency, last byte to new compare registers{what}: mean "
              f"{1e3 * np.mean(lat):.2f} ms, max {1e3 * max(lat):.2f} ms over {len(lat)} frames "
              f"at spread tick phases (10 us resolution); HIL frames lost: {lost}")
    idle = idle_busy_per_tick(a.elf)
    print(f"idle, disarmed, no host: {idle:.1f} busy cycles per 1 kHz tick "
          f"({100 * idle / (F_CPU / 1000):.2f} % duty)")
    print(f"static RAM: {sizes['ram']} B of 8192 ({100 * sizes['ram'] / 8192:.1f} %)")
    print(f"flash:      {sizes['flash']} B of 253952 ({100 * sizes['flash'] / 253952:.1f} %)")
    print(f"stack never used (after {len(busy) * 0.008:.0f} s of flight): {info['stack_free']} B "
          f"of the {8192 - sizes['ram']} B left after static RAM")


if __name__ == "__main__":
    main()
