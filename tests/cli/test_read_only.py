"""Read-only commands create no image: reading an emulated board that never saved leaves its
EEPROM file absent (only the advisory lock file beside it), in the project and at --eeprom."""

from quadhil.cli import main


def test_reading_a_board_creates_no_image(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["pid", "get", "--eeprom", "new.bin"]) == 0
    assert main(["config", "get"]) == 0
    capsys.readouterr()
    images = [p for p in tmp_path.rglob("*") if p.is_file() and p.suffix != ".lock"]
    assert images == [], images
    assert main(["pid", "set", "roll", "kp=300", "--save", "--eeprom", "new.bin"]) == 0
    assert (tmp_path / "new.bin").stat().st_size == 4096
