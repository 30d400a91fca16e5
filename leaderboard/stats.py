"""Statistics of the leaderboard: summaries, paired comparisons with a reference, Friedman ranks.

The design is paired: seed s gives PSO, IPSO, LMPSO (with any beta) and random search the same
initial population (common random numbers; the tests check it), and every optimiser the same
seed. So a candidate is compared with the reference optimiser on the costs of the same seeds:

* the two-sided **Wilcoxon signed-rank test** (``scipy.stats.wilcoxon``; zero differences
  dropped, as Wilcoxon proposed), Holm-corrected over the whole declared family (every optimiser
  against the reference in every mode);
* the **effect size**: the median paired difference (candidate minus reference; negative: the
  candidate is better) and the probability that the candidate beats the reference on a seed
  (ties count half), each with a 95 % percentile-bootstrap interval (``scipy.stats.bootstrap``,
  2 000 resamples, seeded: the report is reproducible);
* a **practical-equivalence verdict** with a region of practical equivalence (ROPE) of 1 % of
  the reference's median cost: the Bayesian signed-rank test (``baycomp``; Benavoli et al.,
  "Time for a change", JMLR 2017), 10 000 posterior samples, seeded; "better", "worse" or
  "equivalent" when that posterior probability is at least 0.95, else "undecided".

The Friedman test uses seeds as blocks, with the Nemenyi post-hoc test (``scikit-posthocs``)
behind the critical-difference diagram.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

__all__ = ["summarise", "holm", "friedman", "paired_comparison", "PairedComparison", "ROPE_FRACTION",
           "POSTERIOR_THRESHOLD", "nemenyi", "convergence_measures", "STALL_BATCHES"]

#: Batches without improvement that make a stall (LMPSO's default ``stagnation_iters``).
STALL_BATCHES = 3

#: The region of practical equivalence: differences within 1 % of the reference's median cost.
ROPE_FRACTION = 0.01
#: Posterior probability above which the Bayesian signed-rank test gives a verdict.
POSTERIOR_THRESHOLD = 0.95
_BOOTSTRAP_RESAMPLES = 2000
_POSTERIOR_SAMPLES = 10_000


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


@dataclass(frozen=True)
class PairedComparison:
    """A candidate against the reference on the same seeds (costs: lower is better)."""

    n: int  # seeds both have
    p_value: float  # two-sided Wilcoxon signed-rank
    median_diff: float  # median of candidate - reference
    median_diff_ci: tuple[float, float]
    p_better: float  # share of seeds where the candidate is lower (ties half)
    p_better_ci: tuple[float, float]
    posterior: tuple[float, float, float]  # P(worse), P(within the ROPE), P(better)
    verdict: str  # "better", "worse", "equivalent" or "undecided"


def paired_comparison(candidate: pd.Series, reference: pd.Series, seed: int = 0) -> PairedComparison:
    """Compare two cost series indexed by seed, on the seeds they share (see the module docstring)."""
    shared = candidate.index.intersection(reference.index).sort_values()
    a = candidate.loc[shared].to_numpy(dtype=float)
    b = reference.loc[shared].to_numpy(dtype=float)
    finite = np.isfinite(a) & np.isfinite(b)
    a, b = a[finite], b[finite]
    n = a.size
    nan2 = (np.nan, np.nan)
    if n < 2:
        return PairedComparison(n, np.nan, np.nan, nan2, np.nan, nan2, (np.nan,) * 3, "undecided")
    d = a - b
    p_value = 1.0 if not np.any(d) else float(stats.wilcoxon(a, b, zero_method="wilcox").pvalue)
    # 1 % of the reference's typical size (a metric such as a degradation may be negative)
    rope = ROPE_FRACTION * abs(float(np.median(b)))
    if rope > 0:
        posterior = signed_rank_posterior(a, b, rope, _POSTERIOR_SAMPLES, seed)
    else:  # a reference of median 0 gives no scale for practical equivalence
        posterior = (np.nan, np.nan, np.nan)
    verdict = next((name for name, prob in zip(("worse", "equivalent", "better"), posterior, strict=True)
                    if prob >= POSTERIOR_THRESHOLD), "undecided")
    return PairedComparison(n, p_value, float(np.median(d)), _bootstrap_ci(d, np.median, seed),
                            float(_beats(d)), _bootstrap_ci(d, _beats, seed), posterior, verdict)


def signed_rank_posterior(a: np.ndarray, b: np.ndarray, rope: float, nsamples: int, seed: int
                          ) -> tuple[float, float, float]:
    """(P(a worse), P(equivalent), P(a better)): baycomp's ``SignedRankTest.probs(a, b, rope)``.

    The same Dirichlet draws (``RandomState(seed).dirichlet``, drawn at once as baycomp draws
    them) and the same posterior, with the quadratic forms w^T H w of all samples in one
    ``einsum`` instead of baycomp's Python loop over samples, which took 0.12 s per comparison
    and most of the report's time; ``tests/leaderboard/test_stats.py`` checks it against baycomp.
    """
    diff = np.concatenate(([0.0], b - a))
    sums = diff[:, None] + diff[None, :]
    above = (sums > 2 * rope).astype(float) + 0.5 * (sums == 2 * rope)
    below = (-sums > 2 * rope).astype(float) + 0.5 * (-sums == 2 * rope)
    weights = np.ones(diff.size)
    weights[0] = 0.5  # baycomp's prior
    w = np.random.RandomState(seed).dirichlet(weights, nsamples)
    samples = np.empty((nsamples, 3))
    samples[:, 0] = np.einsum("si,ij,sj->s", w, below, w, optimize=True)
    samples[:, 2] = np.einsum("si,ij,sj->s", w, above, w, optimize=True)
    samples[:, 1] = -samples[:, 0] - samples[:, 2] + 1
    worse, within, better = np.bincount(np.argmax(samples, axis=1), minlength=3) / nsamples
    return float(worse), float(within), float(better)


def _beats(d: np.ndarray, axis: int = -1):
    return np.mean(d < 0, axis=axis) + 0.5 * np.mean(d == 0, axis=axis)


def _bootstrap_ci(d: np.ndarray, statistic, seed: int) -> tuple[float, float]:
    if np.all(d == d[0]):
        value = float(statistic(d))
        return value, value  # every resample is the same: the interval is the point
    result = stats.bootstrap((d,), statistic, n_resamples=_BOOTSTRAP_RESAMPLES, confidence_level=0.95,
                             method="percentile", vectorized=True, rng=np.random.default_rng(seed))
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def nemenyi(table: pd.DataFrame) -> pd.DataFrame:
    """Nemenyi post-hoc p-values after Friedman over a (seeds x optimisers) table (scikit-posthocs)."""
    import scikit_posthocs

    return scikit_posthocs.posthoc_nemenyi_friedman(table.dropna())


def friedman(table: pd.DataFrame) -> tuple[float, float, pd.Series]:
    """Friedman test over a (seeds x optimisers) table of costs: (statistic, p-value, mean ranks)."""
    table = table.dropna()
    ranks = table.rank(axis=1).mean(axis=0).sort_values()
    if table.shape[0] < 2 or table.shape[1] < 3:
        return np.nan, np.nan, ranks
    statistic, p_value = stats.friedmanchisquare(*[table[c].to_numpy() for c in table.columns])
    return float(statistic), float(p_value), ranks


def convergence_measures(history, popsize: int) -> tuple[float, float]:
    """(evaluation of the last improvement, share of stalls followed by an improvement) of a run.

    ``history`` is the best-so-far cost per evaluation. A stall is a batch that follows
    ``STALL_BATCHES`` batches without improvement, counted after the previous stall as LMPSO
    counts them: for LMPSO the stalls are exactly its Levy triggers (a test checks it); for the
    other swarms, the same moments with an ordinary move. NaN when a run never stalls.
    """
    best = np.asarray(history, dtype=float)
    drops = np.flatnonzero(np.diff(best) < 0)
    last = float(drops[-1] + 2) if drops.size else 1.0  # 1-based evaluation of the last new best
    ends = best[popsize - 1::popsize]  # best after each batch
    flat, stalls, escapes, previous = 0, 0, 0, np.inf
    for end in ends:  # LMPSO's own count: reset at a stall, then the batch's result counts
        if flat >= STALL_BATCHES:
            stalls += 1
            escapes += end < previous
            flat = 0
        flat = 0 if end < previous else flat + 1
        previous = end
    return last, (escapes / stalls if stalls else np.nan)
