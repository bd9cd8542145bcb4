"""The build hash: the build writes the digest of the flash image into the image, the digest
covers every flash byte but its own slot, and a file without the slot is refused."""

import subprocess

import pytest

from quadhil.board import build_hash
from quadhil.pio import firmware_elf_path


@pytest.fixture
def elf_bytes():
    path = firmware_elf_path()
    assert path.exists(), f"{path} missing: scripts/setup.sh builds it"
    return path.read_bytes()


def test_the_build_wrote_the_digest_of_its_image(elf_bytes, tmp_path):
    digest, slot_off = build_hash.compute(elf_bytes)
    assert int.from_bytes(elf_bytes[slot_off:slot_off + 4], "little") == digest
    # the image hashed is the one avr-objcopy makes for the bootloader
    (tmp_path / "fw.elf").write_bytes(elf_bytes)
    subprocess.run(["avr-objcopy", "-O", "binary", "-R", ".eeprom", str(tmp_path / "fw.elf"),
                    str(tmp_path / "fw.bin")], check=True)
    image, slot_at, _ = build_hash.flash_image(elf_bytes)
    assert bytes(image) == (tmp_path / "fw.bin").read_bytes()
    assert image[slot_at:slot_at + 4] == elf_bytes[slot_off:slot_off + 4]


def test_every_flash_byte_but_the_slot_counts(elf_bytes):
    digest, slot_off = build_hash.compute(elf_bytes)
    other_slot = bytearray(elf_bytes)
    other_slot[slot_off:slot_off + 4] = b"\x01\x02\x03\x04"
    assert build_hash.compute(bytes(other_slot))[0] == digest
    image, slot_at, _ = build_hash.flash_image(elf_bytes)
    code = bytearray(elf_bytes)
    at = slot_off + 64          # a code byte past the slot, same place in file and flash
    code[at] ^= 0xFF
    assert build_hash.compute(bytes(code))[0] != digest


@pytest.mark.parametrize("data, message", [(b"not an elf", "not a little-endian ELF32"),
                                           (open("/bin/true", "rb").read(), "ELF32")])
def test_a_file_without_the_slot_is_refused(data, message):
    with pytest.raises(build_hash.BuildHashError, match=message):
        build_hash.compute(data)
