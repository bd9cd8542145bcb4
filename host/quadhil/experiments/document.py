"""A tiny document model for reports: headings, paragraphs, tables, images and lists, rendered
to Markdown (images as relative links) or to one self-contained HTML file (images embedded)."""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Doc:
    title: str
    blocks: list = field(default_factory=list)

    def h(self, level: int, text: str) -> None:
        self.blocks.append(("h", level, text))

    def p(self, text: str) -> None:
        self.blocks.append(("p", text))

    def table(self, header: list[str], rows: list[list[str]], bold: set[int] = frozenset(),
              note: str | None = None) -> None:
        self.blocks.append(("table", header, rows, set(bold), note))

    def img(self, path: Path, caption: str) -> None:
        self.blocks.append(("img", Path(path), caption))

    def items(self, items: list[str]) -> None:
        self.blocks.append(("list", items))

    def markdown(self, out_dir: Path) -> str:
        lines = [f"# {self.title}", ""]
        for b in self.blocks:
            kind = b[0]
            if kind == "h":
                lines += [f"{'#' * (b[1] + 1)} {b[2]}", ""]
            elif kind == "p":
                lines += [b[1], ""]
            elif kind == "table":
                _, header, rows, bold, note = b

                def cells(r, strong):
                    r = [c.replace("|", "\\|") for c in r]
                    return "| " + " | ".join(f"**{c}**" if strong and c else c for c in r) + " |"
                lines.append(cells(header, False))
                lines.append("| " + " | ".join("---" for _ in header) + " |")
                lines += [cells(r, i in bold) for i, r in enumerate(rows)]
                lines.append("")
                if note:
                    lines += [note, ""]
            elif kind == "img":
                rel = b[1].relative_to(out_dir) if b[1].is_relative_to(out_dir) else b[1]
                lines += [f"![{b[2]}]({rel.as_posix()})", ""]
            elif kind == "list":
                lines += [f"- {x}" for x in b[1]] + [""]
        return "\n".join(lines).rstrip() + "\n"

    def html(self) -> str:
        e = html.escape
        out = ["<!DOCTYPE html>", "<html><head><meta charset=\"utf-8\">",
               f"<title>{e(self.title)}</title>",
               "<style>body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em}"
               "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;"
               "padding:.25em .6em;text-align:right}td:first-child,th:first-child{text-align:left}"
               "tr.best{font-weight:bold;background:#eef6ee}img{max-width:100%}"
               "figcaption{color:#555;font-size:.9em}</style></head><body>",
               f"<h1>{e(self.title)}</h1>"]
        for b in self.blocks:
            kind = b[0]
            if kind == "h":
                out.append(f"<h{b[1] + 1}>{e(b[2])}</h{b[1] + 1}>")
            elif kind == "p":
                out.append(f"<p>{e(b[1])}</p>")
            elif kind == "table":
                _, header, rows, bold, note = b
                out.append("<table><thead><tr>" + "".join(f"<th>{e(c)}</th>" for c in header)
                           + "</tr></thead><tbody>")
                for i, r in enumerate(rows):
                    cls = ' class="best"' if i in bold else ""
                    out.append(f"<tr{cls}>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>")
                out.append("</tbody></table>")
                if note:
                    out.append(f"<p>{e(note)}</p>")
            elif kind == "img":
                data = base64.b64encode(b[1].read_bytes()).decode("ascii")
                out.append(f"<figure><img alt=\"{e(b[2])}\" src=\"data:image/png;base64,{data}\">"
                           f"<figcaption>{e(b[2])}</figcaption></figure>")
            elif kind == "list":
                out.append("<ul>" + "".join(f"<li>{e(x)}</li>" for x in b[1]) + "</ul>")
        out.append("</body></html>")
        return "\n".join(out) + "\n"
