"""One gains rule and the board's place: a run that is told nothing flies the project's
emulated board image, from the CLI, the API and the pytest closed_loop fixture alike, and that
image lives in the user's project (the nearest .quadhil/ from the current folder up), never in
the quadhil clone."""

import hashlib
import json

from quadhil import api, scenario
from quadhil.board.gains import default_gains
from quadhil.board.image import default_eeprom_path
from quadhil.cli import main
from quadhil.pio import repo_root

SHORT_PITCH = scenario.step("pitch", window=0.5)


def digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.exists() else None


def test_a_save_lands_in_the_project_and_every_entry_point_flies_it(tmp_path, monkeypatch,
                                                                     closed_loop):
    clone_image = repo_root() / ".quadhil" / "emu-eeprom.bin"
    before = digest(clone_image)
    project = tmp_path / "project"
    (project / "sub").mkdir(parents=True)
    monkeypatch.chdir(project)
    assert main(["pid", "set", "pitch", "kp=350", "--save"]) == 0
    image = project / ".quadhil" / "emu-eeprom.bin"
    assert image.is_file(), "the save did not land in the project"
    assert digest(clone_image) == before, "the save touched the clone's image"

    monkeypatch.chdir(project / "sub")          # a subfolder works in the same project
    assert default_eeprom_path() == image
    assert main(["step", "pitch", "--window", "0.5", "--no-plot", "--out", str(tmp_path / "cli")]
                ) == 0
    flights = {"cli": json.loads((tmp_path / "cli" / "step-pitch.json").read_text()),
               "api": api.run(SHORT_PITCH, out=tmp_path / "api").sidecar,
               "fixture": closed_loop(SHORT_PITCH).sidecar}
    for name, meta in flights.items():
        assert meta["gains"]["pitch"]["kp"] == 350.0, name
        source = {k: meta["gains_source"][k] for k in ("kind", "path", "sha256")}
        assert source == {"kind": "eeprom", "path": str(image), "sha256": digest(image)}, name


def test_a_project_without_an_image_flies_factory_gains_everywhere(tmp_path, monkeypatch,
                                                                   closed_loop):
    monkeypatch.chdir(tmp_path)
    meta = closed_loop(SHORT_PITCH).sidecar
    assert meta["gains"]["pitch"] == api.run(SHORT_PITCH).sidecar["gains"]["pitch"]
    assert meta["gains"]["pitch"]["kp"] == default_gains()["pitch"]["kp"]
    assert meta["gains_source"]["kind"] == "eeprom" and meta["gains_source"]["sha256"] is None
    assert meta["gains_source"]["note"] == "no image yet: the firmware's factory defaults"
