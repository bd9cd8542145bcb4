"""Synthetic flight logs, made once per session: the firmware under the emulator flying a
vehicle whose parameters (HIDDEN) differ from the model's defaults, with load-cell noise."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from ident_logs import HIDDEN, mocap_copy, waypoint_scenario  # noqa: E402

from quadhil.experiments.costs import step_scenario  # noqa: E402
from quadhil.loop.lockstep import LockstepRun  # noqa: E402
from quadhil.pio import firmware_elf_path  # noqa: E402


@pytest.fixture(scope="session")
def elf():
    path = firmware_elf_path()
    assert path.exists(), f"{path} missing: scripts/setup.sh builds it"
    return path


@pytest.fixture(scope="session")
def sim_log(elf, tmp_path_factory):
    path = tmp_path_factory.mktemp("ident") / "waypoints.csv"
    LockstepRun(elf, waypoint_scenario(), path, plant_params=HIDDEN).run()
    return path


@pytest.fixture(scope="session")
def z_log(elf, tmp_path_factory):
    """The paper's z step on its rig (x and y held): nothing turns."""
    path = tmp_path_factory.mktemp("ident") / "step-z.csv"
    LockstepRun(elf, step_scenario("z", None, 3.0, 0), path,
                plant_params=HIDDEN).run()
    return path


@pytest.fixture(scope="session")
def mocap_log(sim_log):
    return mocap_copy(sim_log, sim_log.with_name("mocap.csv"))
