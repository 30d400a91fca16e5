"""Fixed-target and fixed-budget views of the optimisers, as COCO and IOHanalyzer show them.

* The **best-known cost** of an objective is the lowest cost any gain set of the leaderboard
  reaches on it: the long searches of ``plan.BEST_KNOWN_SEARCHES`` (IPOP-CMA-ES and DE, 50 000
  evaluations each) or, if lower, any other run's. The **regret** of a cost is its excess over
  the best-known cost, in per cent.
* The **targets** of an objective are :data:`TARGET_FACTORS` times its best-known cost. A run's
  **runtime** to a target is the first evaluation whose best-so-far cost reaches it (infinite if
  it never does). The **expected running time** over runs (Auger & Hansen 2005; Hansen et al.,
  "COCO: performance assessment", arXiv:1605.03560, section 5) is the evaluations spent by all
  runs until they reach the target or their budget ends, divided by the number of runs that reach
  it. The **runtime ECDF** is the share of (run, target) pairs reached within x evaluations.

Everything here is computed from ``runs.csv`` rows and the runs' best-so-far histories, which the
run store holds.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from thermal_env import MODES

from .kinds import gain_set_kinds

__all__ = ["TARGET_FACTORS", "objective_costs", "best_known", "regret_pct", "runtimes", "expected_running_time",
           "runtime_ecdf"]

#: The targets, as multiples of the best-known cost.
TARGET_FACTORS = (1.50, 1.20, 1.10, 1.05, 1.02)


def objective_costs(runs: pd.DataFrame, objective: str) -> pd.DataFrame:
    """The cost of every successful gain-set run on ``objective``: a mode's cost, or ``robust``'s
    training mean (``robust_train_mean``).

    One row per run (``config_hash``) of a gain-set kind (``RunKind.gain_set``: optimisers and
    baselines), with its controller, track, the objective it was tuned on, seed and budget. Policies
    (the references, the RL agents) are left out: they are not gain sets.
    """
    gain_sets = runs[(runs["status"] == "ok") & runs["kind"].isin(gain_set_kinds())]
    if objective in MODES:
        ok = gain_sets[gain_sets["mode"] == objective]
        costs = ok.pivot_table(index="config_hash", columns="mode", values="cost")
    else:  # the robust track's training mean, the same on every mode's row
        ok = gain_sets.dropna(subset=["robust_train_mean"])
        costs = ok.pivot_table(index="config_hash", values="robust_train_mean").rename(
            columns={"robust_train_mean": objective})
    if costs.empty:
        return pd.DataFrame(columns=["config_hash", "controller", "track", "objective", "seed", "budget",
                                     "objective_cost"])
    info = ok.drop_duplicates("config_hash").set_index("config_hash")[["controller", "track", "objective", "seed",
                                                                       "budget"]]
    table = info.join(costs[objective].rename("objective_cost"), how="inner")
    return table.reset_index()


def best_known(runs: pd.DataFrame, objectives) -> pd.DataFrame:
    """The best-known cost of each objective: which run reaches it, with what gain set.

    Ties go to the best-known searches, then to the order of ``runs``.
    """
    gain_columns = [c for c in runs.columns if c.startswith("gain_")]
    rows = []
    for objective in objectives:
        costs = objective_costs(runs, objective)
        if costs.empty:
            continue
        costs["_search"] = costs["track"] != "best_known"
        best = costs.sort_values(["objective_cost", "_search"], kind="stable").iloc[0]
        gains = runs[runs["config_hash"] == best["config_hash"]].iloc[0][gain_columns]
        own = costs[(costs["track"] == "best_known") & (costs["objective"] == objective)]
        searches = own.set_index("controller")["objective_cost"]
        rows.append({"objective": objective, "best_known_cost": best["objective_cost"], "controller": best["controller"],
                     "track": best["track"], "tuned_on": best["objective"], "seed": int(best["seed"]),
                     "budget": int(best["budget"]),
                     **{f"search:{k}": v for k, v in searches.items()}, **gains.to_dict()})
    return pd.DataFrame(rows)


def regret_pct(cost, best_known_cost: float):
    """The excess of ``cost`` over the best-known cost, in per cent of it."""
    return (np.asarray(cost, dtype=float) / best_known_cost - 1.0) * 100.0


def runtimes(history: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Evaluations until the best-so-far ``history`` first reaches each target (inf if never)."""
    history = np.asarray(history, dtype=float)
    reached = history[None, :] <= np.asarray(targets, dtype=float)[:, None]
    first = np.argmax(reached, axis=1) + 1.0
    return np.where(reached.any(axis=1), first, np.inf)


def expected_running_time(runtime: np.ndarray, budgets: np.ndarray) -> tuple[float, int]:
    """ERT of runs with these runtimes and budgets, and how many reached the target.

    The evaluations of the successful runs until success plus the full budgets of the others,
    divided by the successes (inf if there are none).
    """
    runtime = np.asarray(runtime, dtype=float)
    budgets = np.asarray(budgets, dtype=float)
    success = np.isfinite(runtime)
    spent = np.where(success, runtime, budgets).sum()
    return (spent / success.sum() if success.any() else np.inf), int(success.sum())


def runtime_ecdf(runtime_matrix: np.ndarray, evaluations: np.ndarray) -> np.ndarray:
    """The share of (run, target) pairs whose runtime is at most each of ``evaluations``."""
    flat = np.sort(np.asarray(runtime_matrix, dtype=float).ravel())
    return np.searchsorted(flat, np.asarray(evaluations, dtype=float), side="right") / flat.size
