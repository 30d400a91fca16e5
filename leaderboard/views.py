"""The fixed-target and fixed-budget sections of ``leaderboard.md`` (definitions: ``targets.py``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from thermal_env import GAIN_NAMES

from . import plots, stats, targets
from .kinds.optimizer import OptimizerKind
from .tables import fmt, markdown_table, p_text, values_cell

if TYPE_CHECKING:
    from .results import Results

__all__ = ["runtimes_table", "best_known_section", "fixed_target_section", "budget_ranking_section",
           "runtime_figure"]


def runtimes_table(results: Results, best: float, tracks=("main", "long")) -> pd.DataFrame:
    """Every optimiser run's evaluations to each target (``inf``: not reached): ``runtimes.csv``,
    from which the ERT tables and the runtime ECDF are computed."""
    target_values = best * np.array(targets.TARGET_FACTORS)
    rows = []
    for track in tracks:
        for rec in results.successful(OptimizerKind.name, track):
            runtime = targets.runtimes(rec.history, target_values)
            rows += [{"controller": rec.spec.label, "track": track, "seed": rec.spec.seed,
                      "budget": len(rec.history), "target_factor": f, "target_cost": t, "runtime": r}
                     for f, t, r in zip(targets.TARGET_FACTORS, target_values, runtime, strict=True)]
    return pd.DataFrame(rows)


def best_known_section(known: pd.DataFrame, evaluations: int) -> list[str]:
    """The best-known cost of every objective, where it comes from, and its gain set."""
    if known.empty:
        return []
    searches = [c for c in known.columns if c.startswith("search:")]
    headers = ["objective", "best-known cost", "found by", *[f"{plots.display_name(c[7:])}" for c in searches],
               "gain set (" + ", ".join(GAIN_NAMES) + ")"]
    rows = []
    for _, r in known.iterrows():
        found = (plots.display_name(r["controller"]) if r["track"] == "best_known" else
                 f"{r['controller']} seed {r['seed']} ({r['track']} track, {r['budget']:,} evaluations)")
        if r["tuned_on"] != r["objective"]:
            found += f", tuned on `{r['tuned_on']}`"
        gains = ", ".join(f"{r[f'gain_{n}']:.6g}" for n in GAIN_NAMES)
        rows.append([f"`{r['objective']}`", fmt(r["best_known_cost"]), found,
                     *[fmt(r[c]) for c in searches], gains])
    factors = ", ".join(f"{f:g}" for f in targets.TARGET_FACTORS)
    beaten = known[known["track"] != "best_known"]
    note = ("" if beaten.empty else " For " + ", ".join(f"`{o}`" for o in beaten["objective"]) + ", a run of the "
            "leaderboard found a lower cost than both long searches: the cost has several basins, and the best-known "
            "cost is an upper bound on the optimum, not the optimum.")
    return ["## Best-known costs", "", (
        f"For each objective, the lowest cost any gain set reaches: two long searches on that objective "
        f"(IPOP-CMA-ES and DE, {evaluations:,} evaluations each, seed 0, `plan.BEST_KNOWN_SEARCHES`) or, if lower, "
        "any run of this leaderboard evaluated on it. The regret columns of the tables are the excess over it in "
        f"per cent; the fixed-target targets are {factors} times it." + note), "", markdown_table(headers, rows), ""]


#: The fixed-target view's tracks, as the section names them.
_TRACK_TITLES = {"main": "At the paper's budget (the main experiment)", "long": "At ten times the paper's budget"}


def _runtime_matrices(runtimes: pd.DataFrame) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """controller -> ((runs, targets) runtimes, (runs,) budgets), from ``runtimes_table``'s rows."""
    out = {}
    for controller, group in runtimes.groupby("controller"):
        matrix = group.pivot_table(index="seed", columns="target_factor", values="runtime")
        matrix = matrix[sorted(matrix.columns, reverse=True)]  # TARGET_FACTORS' order: easiest first
        budgets = group.drop_duplicates("seed").set_index("seed").loc[matrix.index, "budget"]
        out[controller] = (matrix.to_numpy(), budgets.to_numpy())
    return out


def _ert_rows(runtimes: pd.DataFrame) -> list[list[str]]:
    rows = []
    for controller, (matrix, budgets) in _runtime_matrices(runtimes).items():
        cells = []
        for j in range(matrix.shape[1]):
            ert, hits = targets.expected_running_time(matrix[:, j], budgets)
            cells.append(f"{fmt(ert) if np.isfinite(ert) else 'inf'} ({hits}/{len(budgets)})")
        rows.append([plots.display_name(controller), *cells])
    return rows


def fixed_target_section(objective: str, best: float, runtimes: pd.DataFrame, figure: Path | None) -> list[str]:
    """Expected running time to each target, per optimiser, at each budget (from ``runtimes_table``)."""
    if runtimes.empty:
        return []
    headers = ["optimiser", *[f"ERT to {f:g}x ({fmt(f * best)})" for f in targets.TARGET_FACTORS]]
    md = ["## Fixed-target view", "", (
        f"Objective `{objective}`. Expected running time (ERT, evaluations) to reach each target, from the "
        "best-so-far cost of every run: the evaluations of all runs until they reach the target or their budget ends, "
        "divided by the runs that reach it (COCO's definition); in brackets, the runs that reach it. `inf`: no run "
        "does within its budget."), ""]
    for track, title in _TRACK_TITLES.items():
        rows = runtimes[runtimes["track"] == track]
        if len(rows):
            n_seeds = rows.groupby("controller")["seed"].nunique().max()
            md += [f"{title}: budget {rows['budget'].max():,} evaluations, {n_seeds} seeds.", "",
                   markdown_table(headers, _ert_rows(rows)), ""]
    if figure is not None:
        md += [f"The runtime ECDF over all runs and the five targets is `{figure.name}`; every run's runtime to "
               "every target is in `runtimes.csv`.", ""]
    return md


def runtime_figure(runtimes: pd.DataFrame, path: Path, paper_budget: int) -> None:
    """The runtime ECDF of every optimiser over its runs and the targets (one PNG), from ``runtimes_table``'s rows."""
    evaluations = np.unique(np.geomspace(1, runtimes["budget"].max(), 400).round())
    curves = {controller: (targets.runtime_ecdf(matrix, evaluations), len(budgets))
              for controller, (matrix, budgets) in _runtime_matrices(runtimes).items()}
    plots.runtime_ecdf(evaluations, curves, path, paper_budget,
                       f"Runtime ECDF: targets {', '.join(f'{f:g}' for f in targets.TARGET_FACTORS)} x best-known cost")


def _rank_columns(costs: pd.DataFrame, best: float) -> dict[str, tuple[str, str, str]]:
    """controller -> (median [IQR] cell, regret % of the median, mean Friedman rank), over complete seeds."""
    pivot = costs.pivot_table(index="seed", columns="controller", values="objective_cost").dropna()
    ranks = pivot.rank(axis=1).mean(axis=0) if pivot.shape[0] else pd.Series(dtype=float)
    out = {}
    for controller, series in pivot.items():
        out[controller] = (values_cell(series.to_numpy()), f"{targets.regret_pct(series.median(), best):.2f}",
                           f"{ranks[controller]:.2f}")
    return out


def budget_ranking_section(runs: pd.DataFrame, objective: str, best: float, budgets: dict[str, int]) -> list[str]:
    """The optimisers ranked at the paper's budget and at the long budget, side by side."""
    costs = targets.objective_costs(runs, objective)
    costs = costs[costs["track"].isin(budgets)]
    by_track = {track: costs[(costs["track"] == track) & (costs["budget"] == budget)]
                for track, budget in budgets.items()}
    if sum(len(t) > 0 for t in by_track.values()) < 2:
        return []
    optimisers = by_track["main"]
    optimisers = optimisers[optimisers["controller"].isin(by_track["long"]["controller"])]
    columns = {track: _rank_columns(table if track == "long" else optimisers, best) for track, table in by_track.items()}
    headers, lines = ["optimiser"], []
    for track, budget in budgets.items():
        n = by_track[track]["seed"].nunique()
        headers += [f"cost at {budget:,} (n={n})", "regret %", "mean rank"]
        pivot = (by_track[track] if track == "long" else optimisers).pivot_table(
            index="seed", columns="controller", values="objective_cost").dropna()
        stat, p, _ = stats.friedman(pivot)
        lines.append(f"at {budget:,} evaluations chi2 = {stat:.1f}, p = {p_text(p)} ({pivot.shape[0]} seeds)")
    order = sorted(columns["long"], key=lambda c: float(columns["long"][c][2]))
    rows = [[plots.display_name(c), *[cell for track in budgets for cell in columns[track].get(c, ("-",) * 3)]]
            for c in order]
    return ["## Ranking at the paper's budget and at 10x", "", (
        f"Objective `{objective}`: each optimiser's cost at the paper's budget (the main experiment) and with ten "
        "times the evaluations (its own runs, not a prefix: PSO's schedules depend on the budget), median [IQR], the "
        "regret of the median, and the mean rank over the seeds (1 = best). Friedman tests: " + "; ".join(lines) + "."),
        "", markdown_table(headers, rows), ""]
