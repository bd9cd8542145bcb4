"""The firmware's build hash: a 32-bit digest of the flash image the ELF puts on the chip, stored
in that image itself (symbol qh_build_hash, patched after the link, so the build stays
reproducible) and reported by QH_BOARD_INFO. The digest covers the whole flash image with the
four bytes of the slot zeroed: a host compares a board's report with the ELF it flashed.

The ELF is read with pyelftools, which PlatformIO itself depends on, so the post-link build
step (firmware/scripts/build_hash.py, run by PlatformIO's Python) can import this module."""

from __future__ import annotations

import hashlib
import io
from pathlib import Path

from elftools.common.exceptions import ELFError
from elftools.elf.elffile import ELFFile

SYMBOL = "qh_build_hash"
_DATA_SPACE = 0x800000          # avr-ld's virtual address of data space: not flash


class BuildHashError(ValueError):
    """The file is not an AVR ELF with a build-hash slot."""


def _elf(data: bytes) -> ELFFile:
    try:
        elf = ELFFile(io.BytesIO(data))
    except ELFError:
        raise BuildHashError("not a little-endian ELF32 file") from None
    if elf.elfclass != 32 or not elf.little_endian:
        raise BuildHashError("not a little-endian ELF32 file")
    return elf


def _symbol(elf: ELFFile) -> int:
    symtab = elf.get_section_by_name(".symtab")
    found = symtab.get_symbol_by_name(SYMBOL) if symtab is not None else None
    if not found:
        raise BuildHashError(f"no {SYMBOL} symbol: not this project's firmware")
    sym = found[0]
    if sym["st_size"] != 4:
        raise BuildHashError(f"{SYMBOL} is {sym['st_size']} bytes, not a uint32_t")
    return sym["st_value"]


def flash_image(elf: bytes) -> tuple[bytearray, int, int]:
    """The bytes the ELF programs into flash (from address 0, gaps 0xFF), and the hash slot's
    flash address and offset in the ELF file."""
    f = _elf(elf)
    slot = _symbol(f)
    image = bytearray()
    slot_at = slot_off = None
    # .data loads into flash at an address other than its own: the load (physical) address
    for seg in f.iter_segments("PT_LOAD"):
        off, vaddr, paddr, filesz = (seg[k] for k in ("p_offset", "p_vaddr", "p_paddr",
                                                      "p_filesz"))
        if not filesz or paddr >= _DATA_SPACE:
            continue
        if len(image) < paddr + filesz:
            image.extend(b"\xff" * (paddr + filesz - len(image)))
        image[paddr:paddr + filesz] = elf[off:off + filesz]
        if vaddr <= slot < vaddr + filesz:
            slot_at, slot_off = paddr + slot - vaddr, off + slot - vaddr
    if slot_off is None:
        raise BuildHashError(f"{SYMBOL} is not in flash")
    return image, slot_at, slot_off


def compute(elf: bytes) -> tuple[int, int]:
    """(the build hash of the ELF's flash image, the offset of its slot in the file)."""
    image, slot_at, slot_off = flash_image(elf)
    image[slot_at:slot_at + 4] = bytes(4)
    return int.from_bytes(hashlib.sha256(image).digest()[:4], "little"), slot_off


def of_elf(path: str | Path) -> tuple[int, int]:
    """(the hash the ELF's flash image should report, the value its slot holds)."""
    elf = Path(path).read_bytes()
    digest, slot_off = compute(elf)
    return digest, int.from_bytes(elf[slot_off:slot_off + 4], "little")


def patch(path: str | Path) -> int:
    """Write the build hash into the ELF's slot (the post-link step); returns it."""
    p = Path(path)
    elf = bytearray(p.read_bytes())
    digest, slot_off = compute(bytes(elf))
    elf[slot_off:slot_off + 4] = digest.to_bytes(4, "little")
    p.write_bytes(bytes(elf))
    return digest
