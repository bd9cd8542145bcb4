"""Behaviour is pinned by the logs themselves: the CSV logs of the acceptance scenarios, a drag
sweep and a motion-capture run, flown through the CLI, must hash to the values in
golden_logs.json. A refactor keeps them byte-identical; an intentional behaviour change updates
the file (QUADHIL_UPDATE_GOLDEN=1 rewrites it) and says why in its commit."""

import hashlib
import json
import os
from pathlib import Path

import pytest

from quadhil.cli import main as cli_main

GOLDEN = Path(__file__).with_name("golden_logs.json")

# name -> (CLI arguments, the CSV logs they write); --factory: whatever the default EEPROM image
# holds on this machine, these fly the firmware's defaults
CASES = {
    "hover": (["sim", "--axis", "hover", "--no-plot", "--factory"], ["hover.csv"]),
    "pitch": (["sim", "--axis", "pitch", "--no-plot", "--factory"], ["step-pitch.csv"]),
    "yaw": (["sim", "--axis", "yaw", "--no-plot", "--factory"], ["step-yaw.csv"]),
    "z": (["sim", "--axis", "z", "--no-plot", "--factory"], ["step-z.csv"]),
    "x": (["sim", "--axis", "x", "--no-plot", "--factory"], ["step-x.csv"]),
    "mocap": (["step", "x", "--source", "mocap", "--no-plot", "--factory"], ["step-x.csv"]),
    "sweep": (["sweep", "kx=1,1.5", "--axis", "x", "--jobs", "1", "--quiet", "--no-plot", "--factory"],
              ["kx-1.csv", "kx-1.5.csv", "kx-default.csv"]),
}


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("case", sorted(CASES))
def test_logs_are_byte_identical_to_the_golden_hashes(elf, tmp_path, case, capsys):
    argv, logs = CASES[case]
    out = tmp_path / case
    assert cli_main([*argv, "--out", str(out)]) == 0
    got = {f"{case}/{name}": sha256(out / name) for name in logs}
    golden = json.loads(GOLDEN.read_text()) if GOLDEN.exists() else {}
    if os.environ.get("QUADHIL_UPDATE_GOLDEN") == "1":
        golden.update(got)
        GOLDEN.write_text(json.dumps(golden, indent=2, sort_keys=True) + "\n")
    want = {k: golden.get(k) for k in got}
    assert got == want, f"logs of {case} changed: {json.dumps(got, indent=2)}"
