"""The run records as tables: ``runs_table``, ``mode_table`` and the cell formatting that
the general report (``report.py``) and the paper's material (``paper.py``) share."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from thermal_env import GAIN_NAMES, METRIC_NAMES, MODES, physical_floor

from . import kinds, stats
from .records import TRACKS, spec_hash

__all__ = ["runs_table", "mode_table", "comparisons", "comparison_row", "coupled", "paired_by_seed", "pairing_sentence",
           "COUPLED_TRACKS", "RUN_IDENTITY", "comparison_tests", "comparison_headers", "comparison_cells",
           "comparison_note", "test_label", "verdict_text", "groups_of", "rank_sentence",
           "TABLE_METRICS", "COMPARISON_COLUMNS", "ROBUST_COLUMNS", "MARGIN_COLUMNS"]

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


#: The columns of a comparison with the reference, in leaderboard.csv: ``test`` (``wilcoxon``,
#: paired by seed, or ``mannwhitney``, unpaired: ``stats.TESTS``), the pairs (0 when unpaired) and
#: the reference's runs used, the p-values, the shift (median paired difference or Hodges-Lehmann
#: shift) and the probability of beating the reference, with their intervals, and the verdict.
COMPARISON_COLUMNS = ("test", "n_pairs", "n_ref", "p_vs_ref", "p_vs_ref_holm", "diff_vs_ref_median", "diff_vs_ref_low",
                      "diff_vs_ref_high", "p_beats_ref", "p_beats_ref_low", "p_beats_ref_high", "posterior_worse",
                      "posterior_rope", "posterior_better", "verdict")


#: Tracks whose runs differ from one another only in options that act after a run's first stall
#: (the ``beta`` track: LMPSO's Levy index and step generator, used only by a Levy jump). Runs of
#: one optimiser, seed and objective in these tracks are one computation until then (common random
#: numbers), so they are paired by seed; every other comparison is unpaired (:func:`coupled`).
COUPLED_TRACKS = ("main", "beta")
#: What identifies a run for :func:`coupled`: columns of ``runs.csv``.
RUN_IDENTITY = ("kind", "name", "objective", "track")


def coupled(a: dict | pd.Series, b: dict | pd.Series) -> bool:
    """Whether runs ``a`` and ``b`` of one seed (each with :data:`RUN_IDENTITY`'s fields) are paired by seed.

    Paired: the same optimiser, seed and objective, in :data:`COUPLED_TRACKS` (identical until the
    first Levy jump). Unpaired: different optimisers (they share at most their first draw, which
    their update rules forget), LMPSO's pool fractions (the pool acts from the first move), runs
    tuned on different objectives (they part at the first evaluation), and RL agents, whose
    training seed shares nothing with an optimiser's seed.
    """
    return (a["kind"] == b["kind"] == kinds.OptimizerKind.name and a["name"] == b["name"]
            and a["objective"] == b["objective"] and a["track"] in COUPLED_TRACKS and b["track"] in COUPLED_TRACKS)


def paired_by_seed(runs: pd.DataFrame, candidate: str, reference: str) -> bool:
    """:func:`coupled` of two controllers (labels of ``runs``' ``controller`` column; each label's
    first run identifies it)."""
    ids = runs[runs["controller"].isin([candidate, reference])].drop_duplicates("controller").set_index("controller")
    if candidate not in ids.index or reference not in ids.index:
        return False
    return coupled(ids.loc[candidate], ids.loc[reference])


def pairing_sentence(runs: pd.DataFrame) -> str | None:
    """What the data say about the pairing rule: the Spearman correlation of seed s's nominal costs
    between the controllers :func:`coupled` pairs and between those it does not."""
    from itertools import combinations

    ok = runs[(runs["mode"] == "nominal") & (runs["status"] == "ok") & (runs["kind"] == kinds.OptimizerKind.name)]
    pivot = ok.pivot_table(index="seed", columns="controller", values="cost")
    ids = ok.drop_duplicates("controller").set_index("controller")
    groups: dict[bool, list[float]] = {True: [], False: []}
    for a, b in combinations(sorted(pivot.columns), 2):
        both = pivot[[a, b]].dropna()
        if len(both) >= 3:
            groups[coupled(ids.loc[a], ids.loc[b])].append(stats.spearman(both[a], both[b]))
    if not groups[True] or not groups[False]:
        return None
    text = {same: (f"a median of {np.median(r):.2f} ({min(r):.2f} to {max(r):.2f}, {len(r)} "
                   f"pair{'s' if len(r) > 1 else ''} of controllers)") for same, r in groups.items()}
    return ("Pairing by seed (`docs/leaderboard.md`): seed s's nominal costs correlate (Spearman) by "
            f"{text[True]} between the runs paired here, LMPSO and its Levy-index variants (one computation until the "
            f"first Levy jump), and by {text[False]} between the runs compared unpaired: different optimisers, which "
            "share at most their first draw, and LMPSO's pool fractions, which act from the first move.")


def comparison_row(c: stats.Comparison) -> dict:
    """A :class:`stats.Comparison` as the columns of :data:`COMPARISON_COLUMNS` (Holm's left out)."""
    return {"test": c.test, "n_pairs": c.n if c.paired else 0, "n_ref": c.n_reference, "p_vs_ref": c.p_value,
            "diff_vs_ref_median": c.median_diff, "diff_vs_ref_low": c.median_diff_ci[0],
            "diff_vs_ref_high": c.median_diff_ci[1], "p_beats_ref": c.p_better, "p_beats_ref_low": c.p_better_ci[0],
            "p_beats_ref_high": c.p_better_ci[1], "posterior_worse": c.posterior[0], "posterior_rope": c.posterior[1],
            "posterior_better": c.posterior[2], "verdict": c.verdict}


def comparisons(runs: pd.DataFrame, reference: str = "lmpso", kind: str = kinds.OptimizerKind.name,
                track: str = "main", modes: tuple[str, ...] = MODES) -> pd.DataFrame:
    """Every controller of ``kind`` in ``track`` against ``reference`` in every mode.

    Paired by seed where the two are one computation until a late option acts (:func:`coupled`),
    unpaired otherwise. One row per (mode, controller); ``p_vs_ref_holm`` is Holm-corrected over
    all the rows: the declared family is every optimiser (or, with ``kind="rl"``, every RL agent
    and budget) against the reference in every mode of ``modes``, in that track.
    """
    data = runs[runs["track"] == track]
    ok = data[data["status"] == "ok"]
    names, jobs = [], []
    for mode in modes:
        in_mode = ok[ok["mode"] == mode]
        costs = {c: g.set_index("seed")["cost"] for c, g in in_mode[in_mode["kind"] == kind].groupby("controller")}
        ref = in_mode[in_mode["controller"] == reference]
        if ref.empty:
            continue
        costs[reference] = ref.set_index("seed")["cost"]
        for controller, series in costs.items():
            if controller == reference:
                continue
            names.append((mode, controller))
            jobs.append((series, costs[reference], paired_by_seed(in_mode, controller, reference)))
    rows = [{"mode": mode, "controller": controller, **comparison_row(c)}
            for (mode, controller), c in zip(names, stats.compare_many(jobs), strict=True)]
    table = pd.DataFrame(rows, columns=["mode", "controller", *COMPARISON_COLUMNS])
    adjusted = stats.holm({i: p for i, p in enumerate(table["p_vs_ref"])})
    table["p_vs_ref_holm"] = [adjusted[i] for i in range(len(table))]
    return table


#: The tests' names in a table's header (one test) or, as letters, in its cells (both).
_TEST_HEADERS = {"wilcoxon": "Wilcoxon", "mannwhitney": "Mann-Whitney U"}
_TEST_LETTERS = {"wilcoxon": "W", "mannwhitney": "U"}


def comparison_tests(table: pd.DataFrame, column: str = "test") -> tuple[str, ...]:
    """The tests behind ``table``'s comparisons (its ``column`` of test names), in :data:`stats.TESTS`' order."""
    present = set(table[column].dropna()) if column in table else set()
    return tuple(t for t in stats.TESTS if t in present)


def test_label(tests: tuple[str, ...]) -> str:
    """The tests' names in a header: one test's name, or each letter with its name."""
    if len(tests) == 1:
        return _TEST_HEADERS[tests[0]]
    return "; ".join(f"{_TEST_LETTERS[t]}: {_TEST_HEADERS[t]}" for t in tests) or "no test"


def comparison_headers(tests: tuple[str, ...], reference: str) -> list[str]:
    """The headers of :func:`comparison_cells`' four cells."""
    return [f"p vs {reference.upper()} ({test_label(tests)}, Holm)", f"cost shift vs {reference.upper()} [95 % CI]",
            "P(beats it) [95 % CI]", "verdict (ROPE 1 %)"]


def comparison_cells(r: pd.Series, tests: tuple[str, ...]) -> list[str]:
    """A row's comparison with the reference (:data:`COMPARISON_COLUMNS`) as four cells: the Holm p
    (with its test's letter when the table mixes tests), the shift, P(beats it), the verdict."""
    if not np.isfinite(r["diff_vs_ref_median"]):
        return [p_text(r["p_vs_ref_holm"]), "n/a", "n/a", "n/a"]
    letter = f" {_TEST_LETTERS[r['test']]}" if len(tests) > 1 else ""
    return [p_text(r["p_vs_ref_holm"]) + letter,
            f"{fmt(r['diff_vs_ref_median'])} [{fmt(r['diff_vs_ref_low'])}, {fmt(r['diff_vs_ref_high'])}]",
            f"{r['p_beats_ref']:.2f} [{r['p_beats_ref_low']:.2f}, {r['p_beats_ref_high']:.2f}]",
            verdict_text(r["verdict"], r["posterior_worse"], r["posterior_rope"], r["posterior_better"])]


def verdict_text(verdict: str, worse: float, within: float, better: float) -> str:
    """"better (P = 0.972)", or "undecided (P(better) = 0.947)" naming the likeliest outcome."""
    posterior = {"worse": worse, "equivalent": within, "better": better}
    if verdict in posterior:
        return f"{verdict} (P = {posterior[verdict]:.3f})"
    if not all(np.isfinite(v) for v in posterior.values()):
        return verdict
    likeliest = max(posterior, key=posterior.get)
    return f"undecided (P({likeliest}) = {posterior[likeliest]:.3f})"


#: What each test's cells mean, for the note under a table.
_TEST_NOTES = {
    "mannwhitney": ("unpaired (Mann-Whitney U): the shift is the Hodges-Lehmann shift (the median of all differences "
                    "run minus {ref} run; bootstrap interval resampling each side), P(beats it) the chance that a run "
                    "costs less than a {ref} run, the verdict the Bayesian bootstrap of the shift"),
    "wilcoxon": ("paired by seed (Wilcoxon signed-rank): the shift is the median paired difference, P(beats it) the "
                 "share of seeds on which it costs less, the verdict the Bayesian signed-rank test"),
}


def comparison_note(tests: tuple[str, ...], reference: str) -> str:
    """The sentence under a table of comparisons: what its cells mean, test by test."""
    if not tests:
        return f"No controller of this table is compared with {reference.upper()}."
    ref = reference.upper()
    parts = [(f"{_TEST_LETTERS[t]}, " if len(tests) > 1 else "") + _TEST_NOTES[t].format(ref=ref) for t in tests]
    return (f"Against {ref}, " + "; ".join(parts) + f" (ties half; negative shift: cheaper; verdict at a posterior "
            f"probability of 0.95, ROPE 1 % of {ref}'s median). Holm over the declared family, pairing rule and "
            "families: `docs/leaderboard.md`.")


def mode_table(runs: pd.DataFrame, mode: str, reference: str = "lmpso",
               paired: pd.DataFrame | None = None, best_known_cost: float = math.nan) -> pd.DataFrame:
    """The leaderboard of one mode: one row per controller (main experiment only).

    ``paired`` is :func:`comparisons`' table (computed if not given); its columns are joined
    to the compared controllers' rows. ``regret_pct`` is the median cost's excess over ``best_known_cost``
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
                "" if column in ("test", "verdict") else np.nan)
        rows.append(row)
    table = pd.DataFrame(rows).sort_values(["cost_median", "controller"]).reset_index(drop=True)
    table.insert(0, "rank", np.arange(1, len(table) + 1))
    return table


def groups_of(rows: pd.DataFrame, value: str, by: str = "controller") -> dict[str, np.ndarray]:
    """``by`` -> the values of ``value`` of its rows, for :func:`stats.kruskal` and :func:`stats.dunn`."""
    return {name: group[value].to_numpy(dtype=float) for name, group in rows.groupby(by)}


def rank_sentence(groups: dict[str, np.ndarray], subject: str) -> str | None:
    """"Kruskal-Wallis test across <subject>: H = ..., p = ... Mean ranks ..." for unpaired groups of
    values (lower is better), or None when the test cannot be computed."""
    stat, p, ranks = stats.kruskal(groups)
    if not np.isfinite(p):
        return None
    total = sum(np.count_nonzero(~np.isnan(np.asarray(v, dtype=float))) for v in groups.values())
    return (f"Kruskal-Wallis test across {subject}: H = {stat:.1f}, p = {p_text(p)}. Mean rank of the runs among all "
            f"{total} (1 = best): " + ", ".join(f"{k} {v:.1f}" for k, v in ranks.items()) + ".")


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
