"""The firmware's build hash: a 32-bit digest of the flash image the ELF puts on the chip, stored
in that image itself (symbol qh_build_hash, patched after the link, so the build stays
reproducible) and reported by QH_BOARD_INFO. The digest covers the whole flash image with the
four bytes of the slot zeroed: a host compares a board's report with the ELF it flashed.

Pure Python on the ELF32 file (no ELF library): the post-link build step imports this module."""

from __future__ import annotations

import hashlib
import struct
from pathlib import Path

SYMBOL = "qh_build_hash"
_DATA_SPACE = 0x800000          # avr-ld's virtual address of data space: not flash
_SHT_SYMTAB = 2


class BuildHashError(ValueError):
    """The file is not an AVR ELF with a build-hash slot."""


def _sections(elf: bytes) -> list[dict]:
    if elf[:4] != b"\x7fELF" or elf[4] != 1 or elf[5] != 1:
        raise BuildHashError("not a little-endian ELF32 file")
    shoff, = struct.unpack_from("<I", elf, 32)
    shentsize, shnum = struct.unpack_from("<HH", elf, 46)
    out = []
    for i in range(shnum):
        name, typ, flags, addr, off, size, link, _, _, entsize = struct.unpack_from(
            "<10I", elf, shoff + i * shentsize)
        out.append({"type": typ, "flags": flags, "addr": addr, "off": off, "size": size,
                    "link": link, "entsize": entsize})
    return out


def _segments(elf: bytes) -> list[tuple[int, int, int, int]]:
    """(file offset, virtual address, load address, size) of each loaded program header; .data
    loads into flash at an address other than its own."""
    phoff, = struct.unpack_from("<I", elf, 28)
    phentsize, phnum = struct.unpack_from("<HH", elf, 42)
    segments = []
    for i in range(phnum):
        typ, off, vaddr, paddr, filesz, _, _, _ = struct.unpack_from(
            "<8I", elf, phoff + i * phentsize)
        if typ == 1 and filesz:
            segments.append((off, vaddr, paddr, filesz))
    return segments


def _symbol(elf: bytes, sections: list[dict]) -> int:
    for s in sections:
        if s["type"] != _SHT_SYMTAB:
            continue
        strtab = sections[s["link"]]
        for at in range(s["off"], s["off"] + s["size"], s["entsize"]):
            name, value, size, _, _, _ = struct.unpack_from("<IIIBBH", elf, at)
            start = strtab["off"] + name
            if elf[start:elf.index(b"\0", start)] == SYMBOL.encode():
                if size != 4:
                    raise BuildHashError(f"{SYMBOL} is {size} bytes, not a uint32_t")
                return value
    raise BuildHashError(f"no {SYMBOL} symbol: not this project's firmware")


def flash_image(elf: bytes) -> tuple[bytearray, int, int]:
    """The bytes the ELF programs into flash (from address 0, gaps 0xFF), and the hash slot's
    flash address and offset in the ELF file."""
    slot = _symbol(elf, _sections(elf))
    image = bytearray()
    slot_at = slot_off = None
    for off, vaddr, paddr, filesz in _segments(elf):
        if paddr >= _DATA_SPACE:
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
