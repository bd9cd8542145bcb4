"""Builds the firmware's MSP fuzz target (firmware/fuzz/msp_fuzz.cpp: parser + handler +
control law, libFuzzer with ASan and UBSan) into build/fuzz/ and runs it for a bounded time,
from a seed corpus of valid requests. Fails on any crash, sanitizer report or invariant trap."""

import shutil
import subprocess
from pathlib import Path

import pytest

from quadhil.board import msp
from quadhil import protocol

ROOT = Path(__file__).resolve().parents[2]
FC = ROOT / "firmware" / "lib" / "fc"
TARGET = ROOT / "firmware" / "fuzz" / "msp_fuzz.cpp"
BUILD = ROOT / "build" / "fuzz"
SECONDS = 20


PROTO = protocol.load()


def request(name, **values):
    m = PROTO[name]
    return msp.encode(m.id, m.inp.pack(values) if m.inp else b"")


def hil(seq, z=0, yaw=0):
    return request("QH_HIL_STATE", seq=seq, roll=0, pitch=0, yaw=yaw, p=0, q=0, r=0,
                   x=0, y=0, z=z, vx=0, vy=0, vz=0)


def seeds():
    """Requests that reach the deep states a random stream rarely does: armed flight in both
    modes, retuning, configuration, persistence."""
    gains = dict(kp=200.0, ki=10.0, kd=5.0, i_limit=50.0, out_limit=300.0)
    flight = b"".join(hil(i, z=-10 * i, yaw=300 * i) for i in range(8))
    yield hil(0) + request("QH_ARM", arm=1) + flight + request("QH_TELEMETRY")
    yield (hil(0) + request("QH_ARM", arm=1) +
           request("QH_SETPOINT", mode=1, x=750, y=-200, z=-1250, yaw=5000, roll=0, pitch=0) +
           flight + request("QH_ARM", arm=0))
    yield (request("QH_SET_GAINS", loop=2, **gains) + request("QH_GAINS", loop=2) +
           request("PID") + request("SET_PID", pid=[50] * 30) + request("EEPROM_WRITE"))
    cfg = dict(failsafe_ms=200, source=1, telemetry_uart=2, motor_min_us=1000,
               motor_idle_us=1100, motor_max_us=1900, hover_us=1400, setpoint_source=1)
    yield (request("QH_SET_CONFIG", **cfg) + request("QH_CONFIG") +
           request("SET_RAW_RC", channel=[1500, 1500, 1500, 1200, 2000, 1000, 900, 0]) +
           request("RC") + request("QH_BOARD_INFO"))
    yield b"".join(msp.encode(m.id) for m in PROTO.messages.values() if not m.inp)
    # A trajectory uploaded, started and played while armed; then RC flying via SET_RAW_RC.
    traj = dict(cfg, source=0, setpoint_source=2)
    points = b"".join(request("QH_TRAJ_SET_POINT", index=i, t=50 * i, x=100 * i, y=-50 * i,
                              z=-500 - 100 * i, yaw=3000 * i - 9000, interp=i % 2)
                      for i in range(6))
    yield (request("QH_SET_CONFIG", **traj) + points + hil(0) + request("QH_ARM", arm=1) +
           request("QH_TRAJ_CMD", cmd=1) + flight + request("QH_TRAJ_POINT", index=3) +
           request("QH_TRAJ_CMD", cmd=0) + flight + request("QH_TRAJ_CMD", cmd=2) +
           request("QH_TRAJ_CMD", cmd=4) + request("QH_TRAJ_CMD", cmd=3))
    sticks = [1500, 1500, 2000, 1000, 1000, 2000, 1000, 1000]
    yield (request("QH_SET_CONFIG", **dict(cfg, source=0)) +
           b"".join(hil(i) + request("SET_RAW_RC", channel=sticks) for i in range(40)) +
           request("SET_RAW_RC", channel=[1700, 1200, 1600, 1500, 2000, 2000, 2000, 1000]) +
           flight + request("RC") + request("QH_TELEMETRY"))


@pytest.fixture(scope="module")
def fuzzer():
    clang = shutil.which("clang++")
    assert clang, "clang++ (with libclang-rt for -fsanitize=fuzzer) is not installed"
    BUILD.mkdir(parents=True, exist_ok=True)
    exe = BUILD / "msp_fuzz"
    sources = sorted(FC.glob("*.cpp")) + [TARGET]
    subprocess.run([clang, "-std=gnu++14", "-g", "-O1", "-Wall", "-Wextra",
                    "-fsanitize=fuzzer,address,undefined", "-fno-sanitize-recover=all",
                    f"-I{FC}", *map(str, sources), "-o", str(exe)], check=True)
    return exe


def test_msp_fuzz_finds_no_crash(fuzzer):
    corpus = BUILD / "corpus"
    corpus.mkdir(exist_ok=True)
    for i, seed in enumerate(seeds()):
        (corpus / f"seed{i}").write_bytes(seed)
    result = subprocess.run(
        [str(fuzzer), f"-max_total_time={SECONDS}", "-max_len=2048", "-timeout=10",
         f"-dict={TARGET.with_name('msp.dict')}", f"-artifact_prefix={BUILD}/", str(corpus)],
        capture_output=True, text=True, timeout=SECONDS + 120)
    log = result.stderr
    assert result.returncode == 0 and "Done" in log, "fuzzer failed:\n" + "\n".join(
        log.splitlines()[-40:])
