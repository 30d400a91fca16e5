"""Statistics of the leaderboard: summaries, comparisons with a reference, rank tests.

A comparison is **paired** by seed only where the two runs of a seed are one computation until
the compared option acts: LMPSO and its Levy-index variants (the index and the step generator
act only at a Levy jump, after the first stall), which correlate strongly seed by seed. Everything
else is compared **unpaired**: different optimisers share at most their first draw (seed s gives
PSO, IPSO, LMPSO and random search one initial population), which their update rules forget, and
their costs of seed s are uncorrelated; LMPSO's pool fraction acts from the first move; runs
tuned on different objectives part at the first evaluation; an RL agent's training seed k
shares nothing with an optimiser's seed k. A pairing there would be arbitrary (and would drop
the runs without a partner). :func:`compare` takes the choice; ``tables.coupled`` makes it
(``docs/leaderboard.md`` declares it, and the report prints the correlations behind it).

Paired (:func:`paired_comparison`), on the seeds both have:

* the two-sided **Wilcoxon signed-rank test** (``scipy.stats.wilcoxon``; zero differences
  dropped, as Wilcoxon proposed);
* the **effect size**: the median paired difference (candidate minus reference; negative: the
  candidate is better) and the probability that the candidate beats the reference on a seed
  (ties count half), each with a 95 % percentile-bootstrap interval over the pairs;
* the **Bayesian signed-rank test** (``baycomp``'s posterior; Benavoli et al., "Time for a
  change", JMLR 2017) with a region of practical equivalence (ROPE).

Unpaired (:func:`unpaired_comparison`), on every run of each side:

* the two-sided **Mann-Whitney U test** (``scipy.stats.mannwhitneyu``, exact for small samples
  without ties, else the normal approximation with continuity correction);
* the **effect size**: the Hodges-Lehmann shift (the median of all differences candidate run
  minus reference run) and the probability of superiority P(X < Y) + P(X = Y) / 2 (X a
  candidate run, Y a reference run), each with a 95 % percentile-bootstrap interval that
  resamples each side on its own;
* the **Bayesian bootstrap** of the Hodges-Lehmann shift (Rubin, Ann. Statist. 1981: Dirichlet
  weights on each side's runs, the weighted median of the pairwise differences): the posterior
  probabilities that the shift lies below, within or above the ROPE.

Both give a **practical-equivalence verdict** with a ROPE of 1 % of the reference's median:
"better", "worse" or "equivalent" when that posterior probability is at least 0.95, else
"undecided". Every interval and posterior is seeded (2 000 bootstrap resamples, 10 000
posterior samples): the report is reproducible. Holm's correction (:func:`holm`) is applied by
the callers over each declared family (``docs/leaderboard.md``), whatever test gave the p-values.

The rankings of several optimisers are unpaired too: the **Kruskal-Wallis** test over every run
of each (``scipy.stats.kruskal``; mean ranks of the runs pooled), with **Dunn's** post-hoc test,
Holm-adjusted over all pairs (``scikit-posthocs``), behind the critical-difference diagrams. (A
Friedman test would block on the seed, the pairing found arbitrary above.)
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats
from threadpoolctl import threadpool_limits

__all__ = ["summarise", "holm", "kruskal", "dunn", "compare", "compare_many", "paired_comparison", "unpaired_comparison",
           "Comparison", "TESTS", "ROPE_FRACTION", "POSTERIOR_THRESHOLD", "convergence_measures", "STALL_BATCHES",
           "signed_rank_posterior", "shift_posterior", "hodges_lehmann", "superiority", "spearman"]

#: Batches without improvement that make a stall (LMPSO's default ``stagnation_iters``).
STALL_BATCHES = 3

#: The region of practical equivalence: differences within 1 % of the reference's median cost.
ROPE_FRACTION = 0.01
#: Posterior probability above which the Bayesian signed-rank test gives a verdict.
POSTERIOR_THRESHOLD = 0.95
_BOOTSTRAP_RESAMPLES = 2000
_POSTERIOR_SAMPLES = 10_000
#: The tests a :class:`Comparison` can come from, by its ``test`` field, as the report names them.
TESTS = {"wilcoxon": "Wilcoxon signed-rank, paired by seed", "mannwhitney": "Mann-Whitney U, unpaired"}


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
class Comparison:
    """A candidate against the reference (costs: lower is better), paired by seed or unpaired."""

    test: str  # a key of TESTS
    n: int  # the candidate's values used (paired: the pairs)
    n_reference: int  # the reference's values used (paired: the pairs again)
    p_value: float  # two-sided
    median_diff: float  # paired: median of candidate - reference; unpaired: the Hodges-Lehmann shift
    median_diff_ci: tuple[float, float]
    p_better: float  # paired: share of seeds where the candidate is lower; unpaired: P(X < Y); ties half
    p_better_ci: tuple[float, float]
    posterior: tuple[float, float, float]  # P(worse), P(within the ROPE), P(better)
    verdict: str  # "better", "worse", "equivalent" or "undecided"

    @property
    def paired(self) -> bool:
        """Whether the runs were paired by seed."""
        return self.test == "wilcoxon"


def compare(candidate: pd.Series, reference: pd.Series, *, paired: bool, seed: int = 0) -> Comparison:
    """:func:`paired_comparison` or :func:`unpaired_comparison` of two value series indexed by seed.

    Parameters
    ----------
    candidate, reference : pandas.Series
        One value per run (a cost, or any metric where lower is better), indexed by seed.
    paired : bool
        Whether the runs of one seed share their randomness (see the module docstring).
    seed : int
        Seeds the bootstrap intervals and the posterior samples.
    """
    return (paired_comparison if paired else unpaired_comparison)(candidate, reference, seed)


def compare_many(jobs: Sequence[tuple[pd.Series, pd.Series, bool]], *, seed: int = 0, threads: int | None = None
                 ) -> list[Comparison]:
    """:func:`compare` of each ``(candidate, reference, paired)`` of ``jobs``, in their order.

    The comparisons run on ``threads`` threads (default: one per core this process may use, at
    most one per job), with one BLAS thread each: each is seeded on its own, so the results are
    those of a loop, to the bit, and their bootstraps' sorts, array arithmetic and matrix products
    release the GIL.
    """
    if threads is None:
        from thermal_env.lanes import available_cores

        threads = available_cores()
    if threads < 1:
        raise ValueError(f"threads must be >= 1, got {threads}")
    threads = min(threads, len(jobs))
    # One BLAS thread: the posteriors' small matrix products (10 000 x 30 by 30 x 30) took 25 ms
    # instead of 5 on a loaded machine waking OpenBLAS's threads; each element is still one
    # thread's dot product, the same bits.
    with threadpool_limits(limits=1, user_api="blas"):
        if threads <= 1:
            return [compare(candidate, reference, paired=paired, seed=seed) for candidate, reference, paired in jobs]
        with ThreadPoolExecutor(threads) as pool:
            return list(pool.map(lambda job: compare(job[0], job[1], paired=job[2], seed=seed), jobs))


def _verdict(posterior: tuple[float, float, float]) -> str:
    return next((name for name, prob in zip(("worse", "equivalent", "better"), posterior, strict=True)
                 if prob >= POSTERIOR_THRESHOLD), "undecided")


def _rope(reference: np.ndarray) -> float:
    # 1 % of the reference's typical size (a metric such as a degradation may be negative)
    return ROPE_FRACTION * abs(float(np.median(reference)))


def paired_comparison(candidate: pd.Series, reference: pd.Series, seed: int = 0) -> Comparison:
    """Compare two value series indexed by seed, on the seeds they share (see the module docstring)."""
    shared = candidate.index.intersection(reference.index).sort_values()
    a = candidate.loc[shared].to_numpy(dtype=float)
    b = reference.loc[shared].to_numpy(dtype=float)
    finite = np.isfinite(a) & np.isfinite(b)
    a, b = a[finite], b[finite]
    n = a.size
    nan2 = (np.nan, np.nan)
    if n < 2:
        return Comparison("wilcoxon", n, n, np.nan, np.nan, nan2, np.nan, nan2, (np.nan,) * 3, "undecided")
    d = a - b
    p_value = 1.0 if not np.any(d) else float(stats.wilcoxon(a, b, zero_method="wilcox").pvalue)
    rope = _rope(b)
    if rope > 0:
        posterior = signed_rank_posterior(a, b, rope, _POSTERIOR_SAMPLES, seed)
    else:  # a reference of median 0 gives no scale for practical equivalence
        posterior = (np.nan, np.nan, np.nan)
    return Comparison("wilcoxon", n, n, p_value, float(np.median(d)), _bootstrap_ci((d,), np.median, seed),
                      float(_beats(d)), _bootstrap_ci((d,), _beats, seed), posterior, _verdict(posterior))


def unpaired_comparison(candidate: pd.Series, reference: pd.Series, seed: int = 0) -> Comparison:
    """Compare every finite value of ``candidate`` with every one of ``reference``, unpaired
    (the index is not used; see the module docstring)."""
    a = candidate.to_numpy(dtype=float)
    b = reference.to_numpy(dtype=float)
    a, b = np.sort(a[np.isfinite(a)]), np.sort(b[np.isfinite(b)])  # sorted: the result ignores the order
    nan2 = (np.nan, np.nan)
    if a.size < 2 or b.size < 2:
        return Comparison("mannwhitney", a.size, b.size, np.nan, np.nan, nan2, np.nan, nan2, (np.nan,) * 3,
                          "undecided")
    d = a[:, None] - b[None, :]
    p_value = 1.0 if not np.any(d) else float(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)
    rope = _rope(b)
    posterior = shift_posterior(a, b, rope, _POSTERIOR_SAMPLES, seed) if rope > 0 else (np.nan, np.nan, np.nan)
    return Comparison("mannwhitney", a.size, b.size, p_value, hodges_lehmann(a, b),
                      _bootstrap_ci((a, b), hodges_lehmann, seed), superiority(a, b),
                      _bootstrap_ci((a, b), superiority, seed), posterior, _verdict(posterior))


def _pairwise(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Every difference x_i - y_j along the last axis, flattened into it."""
    d = x[..., :, None] - y[..., None, :]
    return d.reshape(*d.shape[:-2], -1)


def hodges_lehmann(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray | float:
    """The Hodges-Lehmann shift of ``x`` against ``y``: the median of all differences x_i - y_j."""
    x, y = np.moveaxis(np.asarray(x, dtype=float), axis, -1), np.moveaxis(np.asarray(y, dtype=float), axis, -1)
    shift = _median_last(_pairwise(x, y), overwrite=True)
    return float(shift) if np.ndim(shift) == 0 else shift


def _median_last(d: np.ndarray, overwrite: bool = False) -> np.ndarray:
    """``np.median(d, axis=-1)`` to the bit, by a sort: numpy's partition at the two middle
    positions is 3-10 times slower than its (SIMD) sort on the bootstrap's 2 000 rows. With
    ``overwrite``, ``d`` (a temporary) is sorted in place instead of copied."""
    size = d.shape[-1]
    if size == 0:
        return np.median(d, axis=-1)
    if overwrite and d.flags.writeable:
        ordered = d
        ordered.sort(axis=-1)
    else:
        ordered = np.sort(d, axis=-1)  # NaN sorts last, as np.median's partition puts it
    half = size // 2
    # np.median's own last step: the mean of the middle one or two order statistics
    shift = np.mean(ordered[..., half - 1 + size % 2:half + 1], axis=-1)
    return np.where(np.isnan(ordered[..., -1]), np.nan, shift)


def superiority(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray | float:
    """P(X < Y) + P(X = Y) / 2 for X drawn from ``x``, Y from ``y`` (U / (n m) of Mann-Whitney)."""
    x, y = np.moveaxis(np.asarray(x, dtype=float), axis, -1), np.moveaxis(np.asarray(y, dtype=float), axis, -1)
    value = _beats(_pairwise(x, y))
    return float(value) if np.ndim(value) == 0 else value


def shift_posterior(a: np.ndarray, b: np.ndarray, rope: float, nsamples: int, seed: int) -> tuple[float, float, float]:
    """(P(a worse), P(equivalent), P(a better)) by the Bayesian bootstrap of the Hodges-Lehmann shift.

    Each sample draws Dirichlet(1, ..., 1) weights w over ``a``'s values and v over ``b``'s
    (Rubin's Bayesian bootstrap, one ``np.random.Generator`` seeded with ``seed``); its shift is
    the weighted median of all differences a_i - b_j (pair weight w_i v_j, the lower median), a
    posterior draw of the Hodges-Lehmann shift. The three probabilities are the shares of draws
    above ``rope``, within [-rope, rope], and below ``-rope``. The median exceeds ``rope`` exactly
    when the weight of the differences at most ``rope`` is below one half, and lies below ``-rope``
    when the weight of those below ``-rope`` is at least one half: two quadratic forms w^T M v per
    sample, as matrix products, and no sort.
    """
    rng = np.random.default_rng(seed)
    # Dirichlet(1, ..., 1) is normalised unit exponentials: the same law, without gamma draws
    w, v = rng.standard_exponential((nsamples, a.size)), rng.standard_exponential((nsamples, b.size))
    w, v = w / w.sum(axis=1, keepdims=True), v / v.sum(axis=1, keepdims=True)
    diff = a[:, None] - b[None, :]
    at_most = ((w @ (diff <= rope).astype(float)) * v).sum(axis=1)
    below = ((w @ (diff < -rope).astype(float)) * v).sum(axis=1)
    worse, better = float(np.mean(at_most < 0.5)), float(np.mean(below >= 0.5))
    return worse, 1.0 - worse - better, better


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


def _bootstrap_ci(samples: tuple[np.ndarray, ...], statistic, seed: int) -> tuple[float, float]:
    """The 95 % percentile-bootstrap interval of ``statistic`` over one sample (the pairs'
    differences) or two (each resampled on its own)."""
    if all(np.all(x == x[0]) for x in samples):
        value = float(statistic(*samples))
        return value, value  # every resample is the same: the interval is the point
    result = stats.bootstrap(samples, statistic, n_resamples=_BOOTSTRAP_RESAMPLES, confidence_level=0.95,
                             method="percentile", vectorized=True, paired=False, rng=np.random.default_rng(seed))
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman's rank correlation of two paired samples (``scipy.stats.spearmanr``)."""
    return float(stats.spearmanr(a, b).statistic)


def _clean_groups(groups: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    # NaN is a missing value; inf stays (a run that never settles ranks last, as it should)
    clean = {name: np.asarray(values, dtype=float) for name, values in groups.items()}
    return {name: v[~np.isnan(v)] for name, v in clean.items() if np.any(~np.isnan(v))}


def kruskal(groups: dict[str, np.ndarray]) -> tuple[float, float, pd.Series]:
    """The Kruskal-Wallis H test over unpaired groups of values (``scipy.stats.kruskal``).

    Returns (H, p-value, mean ranks): each group's mean rank among all the values pooled (1 = the
    lowest value), ascending. H and p are NaN with fewer than 3 groups of at least 2 values.
    """
    clean = _clean_groups(groups)
    if not clean:
        return np.nan, np.nan, pd.Series(dtype=float)
    ranks = stats.rankdata(np.concatenate(list(clean.values())))
    bounds = np.cumsum([0, *(v.size for v in clean.values())])
    mean_ranks = pd.Series({name: float(ranks[lo:hi].mean()) for name, lo, hi in zip(clean, bounds[:-1], bounds[1:],
                                                                                       strict=True)})
    mean_ranks = mean_ranks.sort_values(kind="stable")
    if len(clean) < 3 or min(v.size for v in clean.values()) < 2 or np.unique(ranks).size < 2:
        return np.nan, np.nan, mean_ranks
    statistic, p_value = stats.kruskal(*clean.values())
    return float(statistic), float(p_value), mean_ranks


def dunn(groups: dict[str, np.ndarray]) -> pd.DataFrame:
    """Dunn's post-hoc p-values after Kruskal-Wallis, every pair of groups, Holm-adjusted over the
    pairs (``scikit_posthocs.posthoc_dunn``): a square table indexed by the groups' names."""
    import scikit_posthocs

    clean = _clean_groups(groups)
    long = pd.DataFrame([(name, value) for name, values in clean.items() for value in values], columns=["group", "value"])
    with _young_objects_only():
        return scikit_posthocs.posthoc_dunn(long, val_col="value", group_col="group", p_adjust="holm")


@contextlib.contextmanager
def _young_objects_only():
    """Keep the objects alive now out of explicit full collections: statsmodels' Holm correction
    calls ``gc.collect()``, which walks every object of the process, 0.4 s with the leaderboard's
    records loaded. Frozen objects are kept, not freed; unfrozen on the way out. Nothing is
    frozen if the caller froze objects already (its freeze is its own)."""
    if gc.get_freeze_count():
        yield
        return
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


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
