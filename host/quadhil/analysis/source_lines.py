"""The firmware's cycles per source line: the profiler's per-word counters
(Emulator.profile_word_cycles) over a flight's HIL periods, mapped to (file, line) through the
ELF's DWARF line table, each line with the profile rows (functions) its code belongs to.

With link-time optimisation most of the flight code is inlined into main, so a line is where
the compiler says an instruction came from, inlined code at its own source (a PID update inlined
into main shows as firmware/lib/fc/pid.h). Code the line table does not cover (libgcc's
assembly routines, the C runtime, the vector table's jumps) is one row per function, its file
and line None.

The line table is read with pyelftools: the project's ELF reader already (board/build_hash.py)
and PlatformIO's own dependency, it runs DWARF's line-number state machine for every version
the toolchain may emit; a parser of our own would be one more to keep right."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from elftools.common.exceptions import ELFError
from elftools.elf.elffile import ELFFile


FUNCTION_WIDTH = 40     # of the printed function column


class LineInfoError(ValueError):
    """The ELF has no DWARF line table to map its code to source lines."""


class LineTable:
    """The ELF's address -> (file, line) map: the line programs' rows, sorted by address, each
    holding from its address up to the next row's; a sequence's end and line 0 (code the
    compiler made for no line) map to None."""

    def __init__(self, elf: str | Path, root: Path | None = None):
        self.elf = Path(elf)
        self.root = root
        rows: list[tuple[int, int, tuple[str, int] | None]] = []
        try:
            with open(self.elf, "rb") as f:
                elf_file = ELFFile(f)
                if not elf_file.has_dwarf_info():
                    raise LineInfoError(f"{self.elf} has no DWARF debug information (stripped, "
                                        "or built without -gdwarf-4)")
                dwarf = elf_file.get_dwarf_info()
                for cu in dwarf.iter_CUs():
                    program = dwarf.line_program_for_CU(cu)
                    if program is not None:
                        rows += self._rows(cu, program)
        except ELFError as e:
            raise LineInfoError(f"{self.elf} is not a readable ELF: {e}") from None
        if not any(at for _, _, at in rows):
            raise LineInfoError(f"{self.elf} has no DWARF line table (stripped, or built "
                                "without -gdwarf-4)")
        # a sequence's end sorts before a sequence starting at the same address
        rows.sort(key=lambda r: (r[0], r[1]))
        self.addrs = np.array([r[0] for r in rows], dtype=np.int64)
        self.at = [r[2] for r in rows]

    def _rows(self, cu, program) -> list[tuple[int, int, tuple[str, int] | None]]:
        top = cu.get_top_DIE().attributes
        comp_dir = top["DW_AT_comp_dir"].value.decode() if "DW_AT_comp_dir" in top else ""
        names = self._file_names(program, comp_dir)
        rows = []
        for entry in program.get_entries():
            s = entry.state
            if s is None:
                continue
            if s.end_sequence:
                rows.append((s.address, 0, None))
            else:
                name = names.get(s.file)
                rows.append((s.address, 1, (name, s.line) if name and s.line else None))
        return rows

    def _file_names(self, program, comp_dir: str) -> dict[int, str]:
        """File index -> path as shown: DWARF 2-4 count files and directories from 1, index 0
        of the directories being the compilation's; DWARF 5 counts both from 0."""
        dirs = [d.decode() for d in program["include_directory"]]
        files = program["file_entry"]
        if program.header.version < 5:
            dirs, first = [comp_dir, *dirs], 1
        else:
            first = 0
        out = {}
        for i, entry in enumerate(files):
            folder = dirs[entry.dir_index] if entry.dir_index < len(dirs) else ""
            out[i + first] = self._shown(os.path.join(comp_dir, folder, entry.name.decode()))
        return out

    def _shown(self, path: str) -> str:
        path = os.path.normpath(path)
        if self.root is not None:
            rel = os.path.relpath(path, self.root)
            if not rel.startswith(os.pardir + os.sep):
                return rel
        return path

    def lookup(self, addresses: np.ndarray) -> list[tuple[str, int] | None]:
        """(file, line) of every byte address, None where no line covers it."""
        idx = np.searchsorted(self.addrs, addresses, side="right") - 1
        return [self.at[i] if i >= 0 else None for i in idx]


def line_rows(table: LineTable, word_cycles: np.ndarray, word_rows: np.ndarray,
              names: list[str], periods: int, busy_total: int) -> list[dict]:
    """The line profile of `periods` HIL periods: word_cycles are the cycles per flash word over
    them, word_rows each word's profile row and names the rows' functions. One dict per line
    with cycles: file, line, cycles (total), cycles_mean (per period), share (of the busy
    cycles), function (the row with most of them) and functions ([name, cycles_mean] by
    cycles); ordered by cycles, then file and line: deterministic."""
    words = np.flatnonzero(word_cycles)
    by_line: dict[tuple, dict[int, int]] = {}
    for w, at in zip(words, table.lookup(words * 2)):
        row = int(word_rows[w])
        key = at if at else (None, None, row)
        rows = by_line.setdefault(key, {})
        rows[row] = rows.get(row, 0) + int(word_cycles[w])
    out = []
    for key, rows in by_line.items():
        cycles = sum(rows.values())
        ranked = sorted(rows.items(), key=lambda rc: (-rc[1], names[rc[0]]))
        out.append({"file": key[0], "line": key[1], "cycles": cycles,
                    "cycles_mean": cycles / periods,
                    "share": cycles / busy_total if busy_total else 0.0,
                    "function": names[ranked[0][0]],
                    "functions": [[names[r], c / periods] for r, c in ranked]})
    out.sort(key=lambda r: (-r["cycles"], r["file"] or "", r["line"] or 0, r["function"]))
    return out


class SourceText:
    """Lines of the source files, read once each; None where a file is not readable."""

    def __init__(self, root: Path | None = None):
        self.root = root
        self._files: dict[str, list[str] | None] = {}

    def line(self, file: str | None, line: int | None) -> str | None:
        if file is None or line is None:
            return None
        if file not in self._files:
            path = Path(file) if os.path.isabs(file) or self.root is None else self.root / file
            try:
                self._files[file] = path.read_text(errors="replace").splitlines()
            except OSError:
                self._files[file] = None
        text = self._files[file]
        return text[line - 1].strip() if text and 0 < line <= len(text) else None


def format_lines(lines: list[dict], top: int, source: SourceText) -> str:
    """The `top` hottest lines as text: cycles per period, share, function (+N: code of N more
    functions on the line too; long names cut to FUNCTION_WIDTH), file:line and the line's
    source, trimmed."""
    shown = lines[:top]
    functions = []
    for r in shown:
        name = r["function"] + (f" +{len(r['functions']) - 1}" if len(r["functions"]) > 1 else "")
        functions.append(name if len(name) <= FUNCTION_WIDTH else
                         name[:FUNCTION_WIDTH - 3] + "...")
    width = max([len("function"), *map(len, functions)])
    out = [f"{'cycles/period':>13} {'share':>6}  {'function':<{width}}  line"]
    for r, function in zip(shown, functions):
        where = f"{r['file']}:{r['line']}" if r["file"] else "(no line info)"
        text = source.line(r["file"], r["line"])
        out.append(f"{r['cycles_mean']:13.1f} {100 * r['share']:5.1f}%  {function:<{width}}  "
                   f"{where}" + (f"  {text}" if text else ""))
    if len(lines) > top:
        out.append(f"... {len(lines) - top} more lines in the JSON")
    return "\n".join(out)
