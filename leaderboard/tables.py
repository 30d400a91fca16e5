"""The run records as tables: ``runs_table``, ``mode_table`` and the cell formatting that
the general report (``report.py``) and the paper's material (``paper.py``) share."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from thermal_env import GAIN_NAMES, METRIC_NAMES, MODES, physical_floor

from . import kinds, stats
from .records import TRACKS, spec_hash

__all__ = ["runs_table", "mode_table", "comparisons", "TABLE_METRICS", "COMPARISON_COLUMNS", "ROBUST_COLUMNS",
           "MARGIN_COLUMNS"]

TABLE_METRICS = ("cost", "itae", "settling_time_s", "overshoot_pct")
#: The robust-track scores of a run (``robust.scores``), as ``robust_<name>`` columns of runs.csv.
ROBUST_COLUMNS = ("train_mean", "test_mean", "test_cvar20", "test_worst", "generalisation_gap")
#: The stability margins of a run's linear form on the nominal plant (``thermal_env.margins``).
MARGIN_COLUMNS = ("ms", "gain_margin", "phase_margin_deg", "delay_margin_s")


def runs_table(records) -> pd.DataFrame:
    """One row per (controller, seed, mode): every metric, the gain set, budget, versions, status.

    Optimiser runs also get two measures of their convergence on the objective (the same in
    every mode's row): the evaluation of the last new best, and the share of stalls followed by
    an improvement (``stats.convergence_measures``).

    No wall time: the table is a function of the results alone (they are in the run store).
    ``config_hash`` identifies the run by its spec (``store.spec_hash``), not by its run key,
    which also changes with the code.
    """
    rows = []
    for rec in records:
        spec = rec.spec
        base = {
            "controller": spec.label, "kind": spec.kind, "track": spec.track, "name": spec.name, "seed": spec.seed,
            "objective": spec.objective, "budget": spec.budget, "status": rec.status, "error": rec.error,
        }
        gains = rec.gains or [math.nan] * 8
        last, escape = (stats.convergence_measures(rec.history, rec.popsize) if rec.history and rec.popsize is not None
                        else (math.nan, math.nan))
        robust = rec.robust or {}
        margins = rec.margins or {}
        tail = {**{f"gain_{n}": g for n, g in zip(GAIN_NAMES, gains, strict=True)},
                "last_improvement_eval": last, "stall_escape_rate": escape,
                **{f"robust_{k}": robust.get(k, math.nan) for k in ROBUST_COLUMNS},
                **{k: margins.get(k, math.nan) for k in MARGIN_COLUMNS},
                "versions": ";".join(f"{k}={v}" for k, v in rec.versions.items()),
                "config_hash": spec_hash(spec)}
        for mode in MODES:
            metrics = (rec.metrics or {}).get(mode, {})
            rows.append({**base, "mode": mode, **{m: metrics.get(m, math.nan) for m in METRIC_NAMES}, **tail})
    table = pd.DataFrame(rows)
    table["_kind"] = table["kind"].map(lambda name: kinds.get(name).order)
    table["_track"] = table["track"].map({t: i for i, t in enumerate(TRACKS)})
    table["_mode"] = table["mode"].map({m: i for i, m in enumerate(MODES)})
    table = table.sort_values(["_track", "_kind", "controller", "objective", "seed", "_mode"])
    table = table.drop(columns=["_track", "_kind", "_mode"])
    return table.reset_index(drop=True)


def fmt(value: float) -> str:
    if not np.isfinite(value):
        return "inf" if value > 0 else ("nan" if np.isnan(value) else "-inf")
    if abs(value) >= 1e4:
        return f"{value:,.0f}"
    return f"{value:.4g}" if abs(value) >= 1 else f"{value:.3g}"


def cell(med: float, q1: float, q3: float, n: int) -> str:
    """``median [q1, q3]``, or the value alone for a single run."""
    if n == 1:
        return fmt(med)
    return f"{fmt(med)} [{fmt(q1)}, {fmt(q3)}]"


def summary_cell(row: pd.Series, metric: str) -> str:
    return cell(row[f"{metric}_median"], row[f"{metric}_q1"], row[f"{metric}_q3"], row["n"])


def values_cell(values: np.ndarray) -> str:
    return cell(*stats.summarise(values), len(values))


def ok_runs(runs: pd.DataFrame, controller: str, mode: str) -> pd.DataFrame:
    """The successful runs of ``controller`` in ``mode``."""
    return runs[(runs["controller"] == controller) & (runs["mode"] == mode) & (runs["status"] == "ok")]


def main_experiment(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs of the main experiment: not the beta sensitivity, the long budget or the best-known searches."""
    return runs[runs["track"] == "main"]


def p_text(p: float) -> str:
    if not np.isfinite(p):
        return "n/a"
    return f"{p:.1e}" if p < 1e-3 else f"{p:.3f}"


#: The columns of a paired comparison with the reference, in leaderboard.csv.
COMPARISON_COLUMNS = ("n_pairs", "p_vs_ref", "p_vs_ref_holm", "diff_vs_ref_median", "diff_vs_ref_low", "diff_vs_ref_high",
                      "p_beats_ref", "p_beats_ref_low", "p_beats_ref_high", "posterior_worse", "posterior_rope",
                      "posterior_better", "verdict")


def comparisons(runs: pd.DataFrame, reference: str = "lmpso", kind: str = kinds.OptimizerKind.name) -> pd.DataFrame:
    """Every controller of ``kind`` in the main experiment against ``reference`` in every mode, paired by seed.

    One row per (mode, controller); ``p_vs_ref_holm`` is Holm-corrected over all the rows: the
    declared family is every optimiser (or, with ``kind="rl"``, every RL agent and budget, on the
    seeds it shares with the reference) against the reference in every mode.
    """
    data = main_experiment(runs)
    ok = data[data["status"] == "ok"]
    rows = []
    for mode in MODES:
        in_mode = ok[ok["mode"] == mode]
        costs = {c: g.set_index("seed")["cost"] for c, g in in_mode[in_mode["kind"] == kind].groupby("controller")}
        ref = in_mode[in_mode["controller"] == reference]
        if ref.empty:
            continue
        costs[reference] = ref.set_index("seed")["cost"]
        for controller, series in costs.items():
            if controller == reference:
                continue
            c = stats.paired_comparison(series, costs[reference])
            rows.append({"mode": mode, "controller": controller, "n_pairs": c.n, "p_vs_ref": c.p_value,
                         "diff_vs_ref_median": c.median_diff, "diff_vs_ref_low": c.median_diff_ci[0],
                         "diff_vs_ref_high": c.median_diff_ci[1], "p_beats_ref": c.p_better,
                         "p_beats_ref_low": c.p_better_ci[0], "p_beats_ref_high": c.p_better_ci[1],
                         "posterior_worse": c.posterior[0], "posterior_rope": c.posterior[1],
                         "posterior_better": c.posterior[2], "verdict": c.verdict})
    table = pd.DataFrame(rows, columns=["mode", "controller", *COMPARISON_COLUMNS])
    adjusted = stats.holm({i: p for i, p in enumerate(table["p_vs_ref"])})
    table["p_vs_ref_holm"] = [adjusted[i] for i in range(len(table))]
    return table


def mode_table(runs: pd.DataFrame, mode: str, reference: str = "lmpso",
               paired: pd.DataFrame | None = None, best_known_cost: float = math.nan) -> pd.DataFrame:
    """The leaderboard of one mode: one row per controller (main experiment only).

    ``paired`` is :func:`comparisons`' table (computed if not given); its columns are joined
    to the optimisers' rows. ``regret_pct`` is the median cost's excess over ``best_known_cost``
    (``targets.best_known``), in per cent.
    """
    paired = comparisons(runs, reference) if paired is None else paired
    paired = paired[paired["mode"] == mode].set_index("controller")
    data = main_experiment(runs)
    data = data[data["mode"] == mode]
    floor = physical_floor(mode)
    rows = []
    for controller, group in data.groupby("controller"):
        good = group[group["status"] == "ok"]
        row = {"mode": mode, "controller": controller, "kind": group["kind"].iloc[0], "n": len(good),
               "n_failed": int((group["status"] != "ok").sum())}
        for metric in (*TABLE_METRICS, "peak_deviation", "recovery_time_s", "ms"):
            med, q1, q3 = stats.summarise(good[metric].to_numpy())
            row[f"{metric}_median"], row[f"{metric}_q1"], row[f"{metric}_q3"] = med, q1, q3
        row["regret_pct"] = (row["cost_median"] / best_known_cost - 1.0) * 100.0
        row["itae_floor_ratio"] = row["itae_median"] / floor["itae"]
        row["settling_floor_ratio"] = row["settling_time_s_median"] / floor["settling_time_s"]
        row["reference"] = reference
        for column in COMPARISON_COLUMNS:
            row[column] = paired.loc[controller, column] if controller in paired.index else (
                "" if column == "verdict" else np.nan)
        rows.append(row)
    table = pd.DataFrame(rows).sort_values(["cost_median", "controller"]).reset_index(drop=True)
    table.insert(0, "rank", np.arange(1, len(table) + 1))
    return table


def friedman_sentence(pivot: pd.DataFrame, subject: str) -> str | None:
    """"Friedman test across <subject>: chi2 = ..., p = ... Mean ranks ..." for a (seeds x
    controllers) table, or None when the test cannot be computed."""
    stat, p, ranks = stats.friedman(pivot)
    if not np.isfinite(p):
        return None
    return (f"Friedman test across {subject}: chi2 = {stat:.1f}, p = {p_text(p)}. "
            "Mean ranks (1 = best): " + ", ".join(f"{k} {v:.2f}" for k, v in ranks.items()) + ".")


def markdown_table(headers: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def median_run(runs: pd.DataFrame, controller: str) -> pd.Series:
    """The run of ``controller`` whose nominal cost is the median (lower middle for even n)."""
    ordered = ok_runs(runs, controller, "nominal").sort_values(["cost", "seed"])
    return ordered.iloc[(len(ordered) - 1) // 2]


def run_gains(row: pd.Series) -> np.ndarray:
    return row[[f"gain_{n}" for n in GAIN_NAMES]].to_numpy(dtype=float)
