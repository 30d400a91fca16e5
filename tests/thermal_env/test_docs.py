"""The Python examples of README.md and docs/benchmark.md run as written."""

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _printed_comparisons(block: str) -> int:
    """How many arguments of the block's ``print`` calls are comparisons (``a == b``, ``x > 0``)."""
    calls = [node for node in ast.walk(ast.parse(block))
             if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "print"]
    return sum(isinstance(arg, ast.Compare) for call in calls for arg in call.args)


@pytest.mark.parametrize("page", ["README.md", "docs/benchmark.md"])
def test_python_examples_run(page, capsys):
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / page).read_text(), re.S)
    assert blocks, f"{page} has no Python example"
    namespace: dict = {}
    for block in blocks:  # in order: README's later blocks use the names of the first
        exec(compile(block, page, "exec"), namespace)
    printed = re.findall(r"\b(True|False)\b", capsys.readouterr().out)
    comparisons = sum(map(_printed_comparisons, blocks))
    # every printed comparison must hold: no False anywhere, and a True for each one printed
    assert "False" not in printed, f"{page}: a printed comparison is False ({printed})"
    assert printed.count("True") >= comparisons, f"{page}: {comparisons} comparisons printed, {printed}"
