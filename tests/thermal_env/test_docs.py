"""The Python examples of README.md and docs/benchmark.md run as written."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("page", ["README.md", "docs/benchmark.md"])
def test_python_examples_run(page, capsys):
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / page).read_text(), re.S)
    assert blocks, f"{page} has no Python example"
    namespace: dict = {}
    for block in blocks:  # in order: README's later blocks use the names of the first
        exec(compile(block, page, "exec"), namespace)
    assert "True" in capsys.readouterr().out or page != "README.md"
