"""A third-party MultiWii client (yamspy) against `quadhil emu`: it sees a plausible board on a
desk: a loop time, the accelerometer's 1 g, the battery voltage set, MultiWii 2.4's ten PID
slots, the box ids, the barometer's altitude; its four-channel SET_RAW_RC is applied.

yamspy is no dependency of the project: the test installs it into its own directory and runs it
in a separate interpreter with only that directory added to the path."""

import json
import os
import subprocess
import sys
import time

import pytest

from third_party import install


pytestmark = pytest.mark.realtime  # paced by the wall clock: runs alone (tests/conftest.py)

YAMSPY = "yamspy==0.3.3"
ONE_G = 512             # MultiWii's RAW_IMU accelerometer scale for the MPU-6050
CLIENT = """
import json, sys
from yamspy import MSPy
with MSPy(device=sys.argv[1], loglevel="WARNING", logfilename=None) as board:
    if board == 1:
        sys.exit("yamspy could not connect")
    def ask(msg):
        if not board.send_RAW_msg(MSPy.MSPCodes[msg], data=[]):
            sys.exit(f"yamspy could not send {msg}")
        board.process_recv_data(board.receive_msg())
    for msg in ("MSP_STATUS", "MSP_RAW_IMU", "MSP_ANALOG", "MSP_PID", "MSP_BOXIDS",
                "MSP_ALTITUDE"):
        ask(msg)
    board.send_RAW_RC([1600, 1400, 1700, 1200])  # four channels, as a script flying sticks
    ask("MSP_RC")
    print(json.dumps({"status": board.CONFIG, "acc": board.SENSOR_DATA["accelerometer"],
                      "analog": board.ANALOG, "pid": board.PIDs, "boxids": board.AUX_CONFIG_IDS,
                      "altitude": board.SENSOR_DATA["altitude"], "rc": board.RC["channels"]}))
"""


@pytest.fixture(scope="module")
def yamspy_path(tmp_path_factory):
    return install(YAMSPY, tmp_path_factory.mktemp("yamspy"))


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
    assert len(seen["pid"]) == 10 and seen["pid"][7] == [90, 10, 100]  # 2.4's LEVEL, kept
    assert seen["boxids"] == [0, 99]
    assert abs(seen["altitude"]) < 1.0          # the barometer's estimate, at rest
    assert seen["rc"] == [1600, 1400, 1700, 1200, 1000, 1000, 1000, 1000]
