"""The line profile: the flight ELF's DWARF line table found and read, the word counters
grouped by (file, line) against counts worked out by hand, and an ELF without lines refused by
name."""

import shutil
import subprocess

import numpy as np
import pytest
from elftools.elf.elffile import ELFFile

from quadhil.analysis.source_lines import (LineInfoError, LineTable, SourceText, format_lines,
                                           line_rows)
from quadhil.pio import firmware_elf_path, repo_root


@pytest.fixture(scope="module")
def elf():
    path = firmware_elf_path()
    assert path.exists(), f"{path} missing: scripts/setup.sh builds it"
    return path


def symbol(elf, name):
    with open(elf, "rb") as f:
        return next(s for s in ELFFile(f).get_section_by_name(".symtab").iter_symbols()
                    if s.name == name)


def test_the_flight_elf_maps_its_code_to_the_repo_sources(elf):
    table = LineTable(elf, repo_root())
    fn = symbol(elf, "_ZN2fc7sin_q15Ei")           # not inlined: a function of its own
    at = table.lookup(np.arange(fn["st_value"], fn["st_value"] + fn["st_size"], 2))
    files = {a[0] for a in at if a}
    assert files and all(not f.startswith("/") for f in files), files
    assert any(f.startswith("firmware/lib/fc/") for f in files), files
    text = SourceText(repo_root())
    assert all(text.line(*a) is not None for a in at if a)


def test_lines_group_words_by_line_and_function():
    class Table:
        def lookup(self, addresses):        # words 1-2 one line, 3 another, 5 none
            return [{2: ("a.cpp", 7), 4: ("a.cpp", 7), 6: ("b.h", 3)}.get(int(a))
                    for a in addresses]
    words = np.array([0, 30, 10, 50, 0, 8], dtype=np.uint64)
    word_rows = np.array([0, 0, 1, 1, 0, 2], dtype=np.uint32)
    rows = line_rows(Table(), words, word_rows, ["main", "isr", "memcpy"], periods=2,
                     busy_total=98)
    assert [(r["file"], r["line"], r["cycles"]) for r in rows] == \
        [("b.h", 3, 50), ("a.cpp", 7, 40), (None, None, 8)]
    assert rows[1]["function"] == "main" and rows[1]["functions"] == [["main", 15], ["isr", 5]]
    assert rows[1]["cycles_mean"] == 20 and rows[1]["share"] == pytest.approx(40 / 98)
    assert rows[2]["function"] == "memcpy"
    text = format_lines(rows, 2, SourceText(None))
    assert "main +1" in text and "a.cpp:7" in text and "1 more lines" in text


@pytest.mark.skipif(not shutil.which("avr-strip"), reason="no avr-strip")
def test_an_elf_without_lines_is_refused_by_name(elf, tmp_path):
    stripped = tmp_path / "stripped.elf"
    subprocess.run(["avr-strip", "--strip-debug", "-o", str(stripped), str(elf)], check=True)
    with pytest.raises(LineInfoError, match="stripped.elf has no DWARF"):
        LineTable(stripped)
    junk = tmp_path / "junk.elf"
    junk.write_bytes(b"not an elf")
    with pytest.raises(LineInfoError, match="junk.elf is not a readable ELF"):
        LineTable(junk)
