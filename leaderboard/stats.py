"""Statistics of the leaderboard (scipy.stats): summaries, tests against LMPSO, Friedman ranks.

Seeds do not pair runs here: seed s of one optimiser and seed s of another draw different
random streams and share nothing, so the comparison against LMPSO is the unpaired two-sided
Mann-Whitney U test, Holm-corrected over the optimisers compared in a mode. The Friedman test
treats seeds as blocks, as optimiser benchmarks conventionally do; read it as a global check of
"all optimisers alike", not as a paired design.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

__all__ = ["summarise", "holm", "mann_whitney_vs", "friedman"]


def summarise(values: np.ndarray) -> tuple[float, float, float]:
    """(median, first quartile, third quartile); infinities are kept (a run that never settles)."""
    arr = np.asarray(values, dtype=float)
    if arr.size == 0:
        return (np.nan, np.nan, np.nan)
    q1, med, q3 = np.quantile(arr, [0.25, 0.5, 0.75], method="linear") if np.all(np.isfinite(arr)) else _quantiles_inf(arr)
    return float(med), float(q1), float(q3)


def _quantiles_inf(arr: np.ndarray) -> np.ndarray:
    # np.quantile interpolates inf - inf into NaN; order statistics keep inf where it belongs.
    ordered = np.sort(arr)
    picks = [ordered[int(np.floor(q * (ordered.size - 1)))] for q in (0.25, 0.5, 0.75)]
    return np.array(picks)


def holm(p_values: dict[str, float]) -> dict[str, float]:
    """Holm-Bonferroni adjusted p-values (step-down, monotone, capped at 1)."""
    names = [n for n, p in p_values.items() if np.isfinite(p)]
    order = sorted(names, key=lambda n: p_values[n])
    adjusted: dict[str, float] = {n: np.nan for n in p_values}
    running = 0.0
    m = len(order)
    for i, name in enumerate(order):
        running = max(running, min(1.0, (m - i) * p_values[name]))
        adjusted[name] = running
    return adjusted


def mann_whitney_vs(reference: np.ndarray, others: dict[str, np.ndarray]) -> dict[str, float]:
    """Two-sided Mann-Whitney U p-value of each sample against ``reference`` (NaN if n < 2)."""
    out = {}
    for name, sample in others.items():
        if len(sample) < 2 or len(reference) < 2:
            out[name] = np.nan
        else:
            out[name] = float(stats.mannwhitneyu(sample, reference, alternative="two-sided").pvalue)
    return out


def friedman(table: pd.DataFrame) -> tuple[float, float, pd.Series]:
    """Friedman test over a (seeds x optimisers) table of costs: (statistic, p-value, mean ranks)."""
    table = table.dropna()
    ranks = table.rank(axis=1).mean(axis=0).sort_values()
    if table.shape[0] < 2 or table.shape[1] < 3:
        return np.nan, np.nan, ranks
    statistic, p_value = stats.friedmanchisquare(*[table[c].to_numpy() for c in table.columns])
    return float(statistic), float(p_value), ranks
