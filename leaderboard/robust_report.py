"""The robust track and the stability margins in ``leaderboard.md`` (definitions: ``robust.py``,
``thermal_env.margins``): tables, paired statistics, figures and the claims line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

import thermal_env

from . import plots, robust, stats
from .kinds.optimizer import OptimizerKind
from .tables import (
    MARGIN_COLUMNS,
    comparison_headers,
    comparison_note,
    comparison_tests,
    coupled,
    fmt,
    groups_of,
    markdown_table,
    p_text,
    rank_sentence,
    run_gains,
    summary_cell,
    test_label,
    values_cell,
)

__all__ = ["robust_table", "robust_comparisons", "scored_runs", "test_mean_cells", "add_holm", "robust_section",
           "robust_claim_lines", "margins_section", "robust_figures", "margins_figure"]

_SCORES = ("robust_train_mean", "robust_test_mean", "robust_test_cvar20", "robust_test_worst",
           "robust_generalisation_gap")


def scored_runs(every_run: pd.DataFrame) -> pd.DataFrame:
    """One row per scored run (nominal mode's row), with ``tuned_on``: robust, nominal, or fixed."""
    rows = every_run[(every_run["mode"] == "nominal") & (every_run["status"] == "ok")
                     & every_run["track"].isin(("main", "robust"))].dropna(subset=["robust_test_mean"]).copy()
    rows["tuned_on"] = np.where(rows["kind"] != OptimizerKind.name, "-",
                                np.where(rows["track"] == "robust", "training set", rows["objective"]))
    rows["entry"] = np.where(rows["kind"] != OptimizerKind.name, rows["controller"],
                             rows["controller"] + np.where(rows["track"] == "robust", " (robust-tuned)",
                                                           " (" + rows["objective"] + "-tuned)"))
    return rows


def robust_table(every_run: pd.DataFrame) -> pd.DataFrame:
    """Median scores per entry (controller and what it was tuned on), best test mean first."""
    rows = []
    for entry, group in scored_runs(every_run).groupby("entry"):
        row = {"entry": entry, "controller": group["controller"].iloc[0], "kind": group["kind"].iloc[0],
               "tuned_on": group["tuned_on"].iloc[0], "n": len(group)}
        for column in (*_SCORES, "cost", "ms"):
            row[f"{column}_median"], row[f"{column}_q1"], row[f"{column}_q3"] = stats.summarise(group[column].to_numpy())
        rows.append(row)
    if not rows:
        return pd.DataFrame()
    return pd.DataFrame(rows).sort_values(["robust_test_mean_median", "entry"]).reset_index(drop=True)


def robust_comparisons(every_run: pd.DataFrame, reference: str = "lmpso") -> pd.DataFrame:
    """Robust-tuned optimisers against robust-tuned ``reference`` on the test mean, and each against
    its own nominal-tuned runs (unpaired unless ``tables.coupled``: none are), each column
    Holm-corrected over its rows."""
    scored = scored_runs(every_run)
    tuned = scored[scored["track"] == "robust"]
    nominal = scored[(scored["track"] == "main") & (scored["kind"] == OptimizerKind.name)]
    by = {c: g.set_index("seed")["robust_test_mean"] for c, g in tuned.groupby("controller")}
    own = {c: g.set_index("seed")["robust_test_mean"] for c, g in nominal.groupby("controller")}
    identity = {(track, c): g.iloc[0] for (track, c), g in scored.groupby(["track", "controller"])}
    rows, slots, jobs = [], [], []  # the comparisons run at once (stats.compare_many), then fill their rows
    for controller, series in by.items():
        rows.append({"controller": controller})
        if controller != reference and reference in by:
            paired = coupled(identity["robust", controller], identity["robust", reference])
            slots.append((len(rows) - 1, ""))
            jobs.append((series, by[reference], paired))
        if controller in own:
            paired = coupled(identity["robust", controller], identity["main", controller])
            slots.append((len(rows) - 1, "_own"))
            jobs.append((series, own[controller], paired))
    for (row, suffix), c in zip(slots, stats.compare_many(jobs), strict=True):
        rows[row].update({f"{k}{suffix}": v for k, v in _cells(c).items()})
    return add_holm(pd.DataFrame(rows), ("p", "p_own"))


def test_mean_cells(candidate: pd.Series, reference: pd.Series, paired: bool) -> dict:
    """A comparison of test means (``stats.compare``), as the robust tables' cells: the test, the
    candidate's runs, the pairs (0 unpaired) and the reference's runs used, p, the shift and its interval, the verdict and
    its posterior probability."""
    return _cells(stats.compare(candidate, reference, paired=paired))


def _cells(c: stats.Comparison) -> dict:
    return {"test": c.test, "n": c.n, "n_pairs": c.n if c.paired else 0, "n_ref": c.n_reference, "p": c.p_value,
            "diff": c.median_diff, "low": c.median_diff_ci[0], "high": c.median_diff_ci[1], "verdict": c.verdict,
            "posterior": max(c.posterior)}


def add_holm(table: pd.DataFrame, columns=("p",)) -> pd.DataFrame:
    """``table`` with ``<column>_holm``: each p-value column Holm-corrected over its rows."""
    for column in columns:
        if column in table:
            adjusted = stats.holm(table[column].dropna().to_dict())
            table[f"{column}_holm"] = [adjusted.get(i, np.nan) for i in table.index]
    return table


def robust_section(every_run: pd.DataFrame, table: pd.DataFrame, paired: pd.DataFrame) -> list[str]:
    """The robust track's table and comparisons."""
    if table.empty:
        return []
    headers = ["rank", "controller", "tuned on", "n", "test mean cost", "CVaR 20 %", "worst", "training mean",
               "gap (test - training)", "nominal cost", "Ms"]
    rows = [[str(i + 1), r["entry"], r["tuned_on"], str(r["n"]), summary_cell(r, "robust_test_mean"),
             summary_cell(r, "robust_test_cvar20"), summary_cell(r, "robust_test_worst"), summary_cell(r, "robust_train_mean"),
             summary_cell(r, "robust_generalisation_gap"), summary_cell(r, "cost"),
             "n/a" if not np.isfinite(r["ms_median"]) else f"{r['ms_median']:.2f}"] for i, r in table.iterrows()]
    md = ["## Robust track: held-out plants", "", (
        f"Optimisers tuned on the mean cost over {robust.TRAIN_SIZE} `perturbed` training scenarios (seed "
        f"{robust.TRAIN_SEED}) with the paper's budget, and every other controller as it is, scored on "
        f"{robust.TEST_SIZE} held-out `perturbed` scenarios (seed {robust.TEST_SEED}): K and T x U(0.75, 1.25), "
        "tau x U(0.7, 1.3), a load loss of U(0, 30) % of the steady demand at U(300, 600) s (`docs/benchmark.md`). "
        "Test mean, CVaR at 20 % (mean of the worst 40 scenarios), worst scenario, training mean and the generalisation "
        "gap, median [IQR] over seeds; nominal-tuned optimisers are the main experiment's runs; the model-based "
        "references know only the nominal model; the RL agents, trained on the nominal plant, are scored at their "
        "largest budget."), "", markdown_table(headers, rows), ""]
    return md + _comparison_lines(paired) + _rank_line(every_run)


def _rank_line(every_run: pd.DataFrame) -> list[str]:
    scored = scored_runs(every_run)
    tuned = scored[scored["track"] == "robust"]
    sentence = rank_sentence(groups_of(tuned, "robust_test_mean"), "the robust-tuned optimisers (test mean, unpaired)")
    return [sentence, ""] if sentence else []


def _comparison_lines(paired: pd.DataFrame) -> list[str]:
    if paired.empty or "p_holm" not in paired:
        return []
    tests = comparison_tests(paired.dropna(subset=["p"]))
    headers = ["robust-tuned optimiser", "test-mean shift vs LMPSO [95 % CI]", comparison_headers(tests, "lmpso")[0],
               "verdict (ROPE 1 %)", "test-mean shift vs its nominal-tuned runs [95 % CI]",
               f"p ({test_label(comparison_tests(paired, 'test_own'))}, Holm)"]
    rows = []
    for _, r in paired.iterrows():
        vs = (["-", "-", "-"] if not np.isfinite(r.get("diff", np.nan)) else
              [f"{fmt(r['diff'])} [{fmt(r['low'])}, {fmt(r['high'])}]", p_text(r["p_holm"]),
               f"{r['verdict']} (P = {r['posterior']:.3f})"])
        own = (["-", "-"] if not np.isfinite(r.get("diff_own", np.nan)) else
               [f"{fmt(r['diff_own'])} [{fmt(r['low_own'])}, {fmt(r['high_own'])}]", p_text(r["p_own_holm"])])
        rows.append([r["controller"], *vs, *own])
    return [f"On the test mean cost; negative: cheaper. {comparison_note(tests, 'lmpso')} Against its own nominal-tuned "
            "runs (the main experiment's seeds), each robust-tuned optimiser is compared the same way (tuned on another "
            "objective, its runs part from them at the first evaluation), Holm over that column.", "",
            markdown_table(headers, rows), ""]


def robust_claim_lines(table: pd.DataFrame, paired: pd.DataFrame) -> list[str]:
    """What the robust track says about the paper's robustness claim (for the claims section)."""
    from .claims import ALPHA, not_detectable_text

    if table.empty or paired.empty or "p_holm" not in paired:
        return []
    entries = table.set_index("entry")
    best = table.iloc[0]
    line = (f"Robustness on held-out plants (the robust track): the best controller by median test cost is "
            f"**{best['entry']}** ({fmt(best['robust_test_mean_median'])}).")
    pair = paired.set_index("controller")
    if {"lmpso (robust-tuned)", "ipso (robust-tuned)"} <= set(entries.index) and "ipso" in pair.index:
        r = pair.loc["ipso"]
        shift = "median paired difference" if r["test"] == "wilcoxon" else "Hodges-Lehmann shift"
        # r's shift is IPSO minus LMPSO: the claim (LMPSO lower) is the positive side
        verdict = (not_detectable_text(-r["diff"], -r["high"], -r["low"], higher=False) if not r["p_holm"] < ALPHA
                   else ("holds" if r["diff"] > 0 else "contradicted"))
        line += (f" Tuned on the training set, LMPSO's median test cost is "
                 f"{fmt(entries.loc['lmpso (robust-tuned)', 'robust_test_mean_median'])} against IPSO's "
                 f"{fmt(entries.loc['ipso (robust-tuned)', 'robust_test_mean_median'])} (IPSO minus LMPSO, {shift}: "
                 f"{fmt(r['diff'])} [{fmt(r['low'])}, {fmt(r['high'])}], {stats.TESTS[r['test']]}, Holm p = "
                 f"{p_text(r['p_holm'])}). The paper's claim of superior robustness on held-out plants: *{verdict}*.")
    return [line]


def margins_section(runs: pd.DataFrame) -> list[str]:
    """Median stability margins per controller of the main experiment (nominal plant)."""
    ok = runs[(runs["mode"] == "nominal") & (runs["status"] == "ok") & (runs["track"] == "main")].dropna(subset=["ms"])
    if ok.empty:
        return []
    rows = []
    for controller, group in sorted(ok.groupby("controller"), key=lambda item: item[1]["ms"].median()):
        rows.append([controller, str(len(group)), *[values_cell(group[c].to_numpy()) for c in MARGIN_COLUMNS]])
    return ["## Stability margins (nominal plant)", "", (
        "Of each controller's linear form on the nominal plant: the tuning rules' PID, and the fuzzy PID linearised at "
        "e = ec = 0 (the gains its fuzzy engine gives at the set-point), from the exact loop frequency response with "
        "the dead time up to the 0.1 s sample's Nyquist frequency (`thermal_env.margins`; checked against python-control "
        "and the hand-worked SIMC loop, Ms = 1.59). Ms = max |1 / (1 + L)| (1.2-2 is the usual design range); gain "
        "margin; phase margin in degrees; delay margin in seconds (the extra dead time that destabilises the loop). "
        "Ms = inf marks a run whose linear form gives an unstable closed loop (the Nyquist criterion on the exact "
        "loop, delay included); its other margins mean nothing, and the cost-against-Ms figure leaves it out. "
        "The Smith predictor and the MPC have no entry here (their loops are not a PID). Median [IQR] over seeds."), "",
        markdown_table(["controller", "n", "Ms", "gain margin", "phase margin deg", "delay margin s"], rows), ""]


def margins_figure(runs: pd.DataFrame, path: Path) -> bool:
    """Nominal cost against Ms for every run of the main experiment."""
    ok = runs[(runs["mode"] == "nominal") & (runs["status"] == "ok") & (runs["track"] == "main")].dropna(subset=["ms"])
    if ok.empty:
        return False
    points = {c: (g["ms"].to_numpy(), g["cost"].to_numpy(), g["kind"].iloc[0]) for c, g in ok.groupby("controller")}
    plots.cost_vs_ms(points, path)
    return True


def robust_figures(results, table: pd.DataFrame, out: Path) -> dict[str, Path]:
    """The test-set cost distributions, and the responses on a worst-case test scenario."""
    if table.empty:
        return {}
    every_run = results.runs
    scored = scored_runs(every_run)
    test_costs = results.test_costs()
    files = {"robust_test_costs": out / "robust_test_costs.png"}
    names = {e: plots.display_name(c) + e[len(c):] for e, c in zip(table["entry"], table["controller"], strict=True)}
    plots.test_cost_distributions(_median_test_costs(scored, test_costs), table["entry"].tolist(),
                                  files["robust_test_costs"], names)
    fuzzy = scored[scored["kind"] == OptimizerKind.name]
    robust_runs, nominal_runs = fuzzy[fuzzy["track"] == "robust"], fuzzy[fuzzy["track"] == "main"]
    if robust_runs.empty or nominal_runs.empty:
        return files
    best_robust = robust_runs.sort_values(["robust_test_mean", "config_hash"]).iloc[0]
    best_nominal = nominal_runs.sort_values(["robust_test_mean", "config_hash"]).iloc[0]
    worst = int(np.argmax(test_costs[best_robust["config_hash"]]))
    scenario = robust.test_set()[worst]
    schemes = {f"best robust-tuned: {best_robust['entry']} seed {best_robust['seed']}": run_gains(best_robust),
               f"best nominal-tuned: {best_nominal['entry']} seed {best_nominal['seed']}": run_gains(best_nominal)}
    if (every_run["controller"] == "mpc").any():
        from baselines.model_based import reference_policy

        policy, interval = reference_policy("mpc")
        trajectory = thermal_env.simulate_policy(policy, scenario, action_type="heater", control_interval_s=interval)
        schemes["MPC (nominal model)"] = {scenario: {"y": trajectory.y, "u": trajectory.u}}
    files["robust_worst_case"] = out / "robust_worst_case.png"
    plots.responses(schemes, scenario, files["robust_worst_case"],
                    f"The best robust-tuned fuzzy PID's worst test scenario\n({scenario.name})", xlim=(0, 1000))
    return files


def _median_test_costs(scored: pd.DataFrame, test_costs: dict[str, list]) -> dict[str, np.ndarray]:
    """Per entry, the 200 test costs of its median run (by test mean); ``test_costs`` by run hash."""
    out = {}
    for entry, group in scored.groupby("entry"):
        ordered = group.sort_values(["robust_test_mean", "seed"])
        median = ordered.iloc[(len(ordered) - 1) // 2]
        out[entry] = np.array(test_costs[median["config_hash"]])
    return out
