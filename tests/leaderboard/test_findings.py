"""README's findings are the leaderboard's generated table, and that table recomputes from the committed CSVs.

The numbers of README's findings come from a template filled by the leaderboard
(``leaderboard/findings.py`` writes ``results/findings.md``); README quotes the table between
markers. The first test makes README's copy the generated text (a swapped median or a wrong p-value
in README fails it); the second rebuilds every row from ``results/runs.csv`` and
``results/leaderboard.csv`` with the same functions, so each number is checked in its context (its
row, its controller, its statistic) against the committed data, not merely found somewhere.
"""

import re
from pathlib import Path

import pandas as pd
import pytest

from leaderboard import findings

ROOT = Path(__file__).parents[2]
RESULTS = ROOT / "results"


def _block(text: str) -> str:
    start, end = text.find(findings.BEGIN), text.find(findings.END)
    assert 0 <= start < end, f"no {findings.BEGIN} ... {findings.END} block"
    return text[start:end + len(findings.END)]


def _readme_block() -> str:
    return _block((ROOT / "README.md").read_text())


def _generated_block() -> str:
    return _block((RESULTS / "findings.md").read_text())


def test_readme_quotes_the_generated_findings():
    assert _readme_block() == _generated_block(), (
        "README's findings differ from results/findings.md: copy the table the leaderboard wrote")


def test_the_findings_table_has_at_most_eight_rows():
    rows = [line for line in _readme_block().splitlines() if line.startswith("| ")]
    assert 2 <= len(rows) - 1 <= 8  # the header is a row too


def test_a_swapped_median_or_a_wrong_p_value_is_caught():
    block = _readme_block()
    swapped = block.replace("IPSO 170,869", "IPSO @").replace("LMPSO 175,018", "LMPSO 170,869").replace("@", "175,018")
    wrong_p = re.sub(r"Holm p 0\.306", "Holm p 0.030", block)
    assert swapped != block and wrong_p != block  # the numbers quoted are there to be mutated
    assert swapped != _generated_block() and wrong_p != _generated_block()


@pytest.mark.slow
def test_the_findings_recompute_from_the_committed_csvs():
    from leaderboard import report, robust_report, views
    from leaderboard.claims import evaluate_claims

    every_run = pd.read_csv(RESULTS / "runs.csv", keep_default_na=False, na_values=["", "nan", "NaN"])
    runs = every_run[every_run["track"].isin(("main", "beta", "elite"))]
    board = pd.read_csv(RESULTS / "leaderboard.csv", keep_default_na=False, na_values=["", "nan", "NaN"])
    nominal = board[board["mode"] == "nominal"].reset_index(drop=True)
    table = robust_report.robust_table(every_run)
    robust = (table, robust_report.robust_comparisons(every_run))
    config = {"budget": 600, "objective": "nominal", "long_budget": 6000}
    budgets = {"main": config["budget"], "long": config["long_budget"]}
    groups = views.budget_groups(every_run, config["objective"], budgets)
    long_table = views.long_budget_comparisons(every_run, config["objective"], budgets["long"])
    rows = findings.findings_rows(runs, nominal, evaluate_claims(runs), robust, (groups, long_table, budgets))
    assert _block(findings.findings_markdown(rows)) == _generated_block()
    assert report.findings is findings  # the leaderboard writes the table with this module
