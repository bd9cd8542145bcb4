"""A third-party MultiWii client (yamspy) against `quadhil emu`: it sees a plausible board on a
desk: a loop time, the accelerometer's 1 g, the battery voltage set.

yamspy is no dependency of the project: the test installs it into its own directory and runs it
in a separate interpreter with only that directory added to the path."""

import json
import os
import subprocess
import sys
import time

import pytest


pytestmark = pytest.mark.realtime  # paced by the wall clock: runs alone (tests/conftest.py)

YAMSPY = "yamspy==0.3.3"
ONE_G = 512             # MultiWii's RAW_IMU accelerometer scale for the MPU-6050
UNREACHABLE = ("Could not find a version", "No matching distribution", "NewConnectionError",
               "Temporary failure in name resolution", "Network is unreachable",
               "Max retries exceeded")

CLIENT = """
import json, sys
from yamspy import MSPy
with MSPy(device=sys.argv[1], loglevel="WARNING", logfilename=None) as board:
    if board == 1:
        sys.exit("yamspy could not connect")
    for msg in ("MSP_STATUS", "MSP_RAW_IMU", "MSP_ANALOG"):
        if not board.send_RAW_msg(MSPy.MSPCodes[msg], data=[]):
            sys.exit(f"yamspy could not send {msg}")
        board.process_recv_data(board.receive_msg())
    print(json.dumps({"status": board.CONFIG, "acc": board.SENSOR_DATA["accelerometer"],
                      "analog": board.ANALOG}))
"""


@pytest.fixture(scope="module")
def yamspy_path(tmp_path_factory):
    target = tmp_path_factory.mktemp("yamspy")
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                          "--disable-pip-version-check", "--target", str(target), YAMSPY],
                         capture_output=True, text=True, timeout=300)
    if pip.returncode != 0:
        if any(s in pip.stderr for s in UNREACHABLE):
            pytest.skip(f"the Python package index is unreachable: cannot install {YAMSPY}")
        pytest.fail(f"pip install {YAMSPY} failed:\n{pip.stderr}")
    return target


def test_yamspy_reads_status_imu_and_battery(yamspy_path, elf, start_emu):
    link, _ = start_emu("--elf", str(elf), "--vbat", "11.1", "--duration", "60")
    time.sleep(0.5)     # the firmware's boot
    client = subprocess.run([sys.executable, "-c", CLIENT, str(link)], capture_output=True,
                            text=True, timeout=60,
                            env=os.environ | {"PYTHONPATH": str(yamspy_path)})
    assert client.returncode == 0, client.stderr
    seen = json.loads(client.stdout.strip().splitlines()[-1])
    status, acc, analog = seen["status"], seen["acc"], seen["analog"]
    assert status["cycleTime"] > 0
    assert status["activeSensors"] & 1          # ACC
    assert abs(acc[2] - ONE_G) < 0.05 * ONE_G and abs(acc[0]) < 20 and abs(acc[1]) < 20, acc
    assert analog["voltage"] == 11.1
