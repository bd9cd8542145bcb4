"""docs/api.md cannot rot: every python code block on it runs, in order, in one namespace."""

import re
from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "api.md"


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_the_page_has_examples():
    assert len(python_blocks(DOC.read_text())) >= 4


def test_every_python_block_of_the_api_page_runs():
    namespace: dict = {}
    for i, block in enumerate(python_blocks(DOC.read_text())):
        exec(compile(block, f"{DOC.name}, python block {i + 1}", "exec"), namespace)
