"""The host package's shape, checked: modules of one concern stay small, no import circles
inside the package, and nothing in the repository points to a file outside it."""

import ast
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "host" / "quadhil"
MAX_LINES = 400
GENERATED = set()       # generated modules are exempt from the size rule (none in Python yet)


def modules() -> dict[str, Path]:
    out = {}
    for f in PKG.rglob("*.py"):
        if "node_modules" in f.parts:
            continue
        rel = f.relative_to(PKG.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = f
    return out


def test_no_module_is_over_the_size_limit():
    big = {name: n for name, f in modules().items()
           if name not in GENERATED and (n := len(f.read_text().splitlines())) > MAX_LINES}
    assert not big, f"modules over {MAX_LINES} lines: {big}"


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """The package modules `name` imports anywhere in its body (functions included)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name in known}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([node.module] if node.module else []))
            for a in node.names:
                sub = f"{base}.{a.name}"
                if sub in known:
                    out.add(sub)
                elif base in known:
                    out.add(base)
    out.discard(name)
    return out


def test_no_import_circles_inside_the_package():
    mods = modules()
    graph = {n: imports_of(n, f, set(mods)) for n, f in mods.items()}
    # Tarjan's strongly connected components: any component of two or more is a circle.
    index, low, stack, on, circles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    assert not circles, f"import circles: {circles}"


def test_imports_find_a_circle_when_there_is_one(tmp_path):
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("from pkg import b\n")
    b.write_text("def f():\n    from pkg.a import x\n")
    known = {"pkg.a", "pkg.b"}
    assert imports_of("pkg.a", a, known) == {"pkg.b"}
    assert imports_of("pkg.b", b, known) == {"pkg.a"}


@pytest.mark.parametrize("folder", ["host", "firmware", "emulator", "docs", "tests", "scripts",
                                    "bench", "README.md", "platformio.ini", "CMakeLists.txt"])
def test_no_reference_points_outside_the_repository(folder):
    outside = ["DESIGN" + ".md", "../" + "shared", "notes/" + "avr-", "notes/" + "simavr",
               "notes/" + "msp", "notes/" + "platformio", "reference/" + "paper"]
    files = subprocess.run(["git", "ls-files", folder], cwd=ROOT, capture_output=True,
                           text=True, check=True).stdout.split()
    hits = []
    for f in files:
        try:
            text = (ROOT / f).read_text()
        except (UnicodeDecodeError, FileNotFoundError):
            continue
        hits += [f"{f}: {word}" for word in outside if word in text]
    assert not hits, "references outside the repository:\n" + "\n".join(hits)
