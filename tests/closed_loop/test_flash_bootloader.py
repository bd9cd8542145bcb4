"""The board as a user meets it: an erased emulated Mega running its stk500v2 bootloader, reset by
every open of its pty. avrdude flashes it through the bootloader (`quadhil flash`, and
`pio run -t upload`), the board then boots the image, answers IDENT, and flies a real-time
hover over the same pty."""

import csv
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from quadhil.board import build_hash
from quadhil.board.client import open_target
from quadhil.pio import pio_env, repo_root

pytestmark = pytest.mark.realtime  # paced by the wall clock: runs alone (tests/conftest.py)

QUADHIL = [sys.executable, "-m", "quadhil.cli"]


@pytest.fixture
def erased_board(start_emu):
    """`quadhil emu --bootloader --erase`: its pty link and `--loadcell` URL."""
    return start_emu("--bootloader", "--erase", "--duration", "120")


def hover(link, loadcell, out):
    hil = subprocess.run([*QUADHIL, "hil", "--target", str(link), "--loadcell", loadcell,
                          "--duration", "3", "--yes", "--out", str(out)],
                         capture_output=True, text=True, timeout=90)
    assert hil.returncode == 0, hil.stderr
    rows = list(csv.DictReader(open(out / "hil-hover.csv")))
    z = np.array([float(row["z_m"]) for row in rows])
    fz = np.array([float(row["fz_N"]) for row in rows])
    assert len(rows) == 375
    assert abs(np.median(fz) + 1.2 * 9.80665) < 0.5
    assert np.max(np.abs(z)) < 0.10


def test_quadhil_flash_an_erased_board_then_hover(erased_board, elf, tmp_path):
    link, loadcell = erased_board
    r = subprocess.run([*QUADHIL, "flash", "--port", str(link), "--elf", str(elf)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "written and verified" in r.stdout
    want, slot = build_hash.of_elf(elf)
    assert slot == want != 0                # the build wrote the digest of its own image
    assert f"build {want:08x}" in r.stdout  # and the board reports it
    hover(link, loadcell, tmp_path)


def test_pio_upload_to_an_erased_board(erased_board, elf):
    link, _ = erased_board
    r = subprocess.run([str(repo_root() / ".venv" / "bin" / "pio"), "run", "-e", "megaatmega2560",
                        "-t", "upload", "--upload-port", str(link)], cwd=repo_root(),
                       env=pio_env(), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert "bytes of flash verified" in r.stdout + r.stderr
    with open_target(str(link), timeout=1.0) as c:
        assert c.request("IDENT")["version"] > 0
        assert c.request("QH_BOARD_INFO")["build_hash"] == build_hash.of_elf(elf)[0]


def test_a_port_where_no_bootloader_answers_exits_3_in_bounded_time(elf):
    master, slave = os.openpty()        # a port that opens, and never answers
    try:
        t0 = time.monotonic()
        r = subprocess.run([*QUADHIL, "flash", "--port", os.ttyname(slave), "--elf", str(elf)],
                           capture_output=True, text=True, timeout=60)
        took = time.monotonic() - t0
    finally:
        os.close(master)
        os.close(slave)
    assert r.returncode == 3
    assert r.stderr.count("\n") == 1 and "no bootloader answered" in r.stderr, r.stderr
    assert took < 5.0 + 10.0            # avrdude alone retries for ~30 s


@pytest.mark.parametrize("image", ["/bin/ls", "text"])
def test_flashing_a_file_that_is_not_an_atmega2560_image_exits_2(image, tmp_path):
    if image == "text":
        image = tmp_path / "firmware.hex"
        image.write_text(":00000001FF\n")
    r = subprocess.run([*QUADHIL, "flash", "--port", "/dev/null", "--elf", str(image)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "--elf" in r.stderr, r.stderr
