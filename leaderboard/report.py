"""Turn the run records into ``runs.csv``, ``leaderboard.md`` / ``.csv`` and the figures.

One function per section of ``leaderboard.md``; the paper's claims, Table 3 and beta table come
from ``paper.py``, the tables and cell formatting from ``tables.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from thermal_env import GAIN_NAMES, MODES, GainSet, as_scenario, physical_floor

from . import findings, paper, plots, rl_report, robust_report, stats, targets, views
from . import submissions as submissions_module
from .archive import write_archive
from .claims import evaluate_claims
from .kinds.baseline import BaselineKind
from .kinds.clone import CloneKind
from .kinds.optimizer import OptimizerKind
from .kinds.rl import RLKind
from .plan import SENSITIVITY_BETAS, beta_label
from .records import RunRecord
from .results import Results
from .tables import (
    TABLE_METRICS,
    comparison_cells,
    comparison_headers,
    comparison_note,
    comparison_tests,
    comparisons,
    fmt,
    groups_of,
    main_experiment,
    markdown_table,
    median_run,
    mode_table,
    rank_sentence,
    run_gains,
    runs_table,
    summary_cell,
)

__all__ = ["runs_table", "write_report"]

def write_report(records: list[RunRecord], out: Path, config: dict, submissions: Path | None = None) -> dict[str, Path]:
    """Write runs.csv, leaderboard.csv, leaderboard.md, convergence_median.csv and the PNGs.

    Every file is a function of ``records``' results and ``config`` alone (no wall times, no
    count of stored runs): rerunning an unchanged leaderboard rewrites them byte for byte. The
    sections read one :class:`~leaderboard.results.Results`, built here once. ``submissions``: the
    folder of submission folders to merge (``leaderboard.submissions``; None: none).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = Results.of(records)
    every_run = results.runs
    every_run.to_csv(out / "runs.csv", index=False)
    write_archive(records, out / "ioh")  # every optimiser run's history, in IOHprofiler's format
    known = targets.best_known(every_run, dict.fromkeys([config["objective"], *MODES]))
    known.to_csv(out / "best_known.csv", index=False)
    best = known.set_index("objective")["best_known_cost"].to_dict() if len(known) else {}
    runs = every_run[every_run["track"].isin(("main", "beta", "elite"))]
    paired = pd.concat([comparisons(runs), comparisons(runs, kind=RLKind.name), comparisons(runs, kind=CloneKind.name)],
                       ignore_index=True)
    tables = {mode: mode_table(runs, mode, paired=paired, best_known_cost=best.get(mode, np.nan)) for mode in MODES}
    pd.concat(tables.values()).to_csv(out / "leaderboard.csv", index=False)

    histories = results.histories("main")
    conv_rows = []
    for label, runs_h in sorted(histories.items()):
        q1, med, q3 = np.quantile(runs_h, [0.25, 0.5, 0.75], axis=0)
        conv_rows += [{"optimizer": label, "evaluation": i + 1, "median": m, "q1": a, "q3": b}
                      for i, (m, a, b) in enumerate(zip(med, q1, q3, strict=True))]
    pd.DataFrame(conv_rows).to_csv(out / "convergence_median.csv", index=False)

    files = _figures(runs, results, out)
    files.update(_cd_figure(runs, out))
    budget_views = _budget_views(results, known, config, out, files)
    robust_views = _robust_views(results, out, files)
    files.update(rl_report.rl_figures(results, out))
    robust_views["rl"] = rl_report.rl_section(results, paired)
    comparisons_made: dict = {}  # the claims' comparisons, reused by the constriction PSO's family
    tested = evaluate_claims(runs, known=comparisons_made)
    merged = submissions_module.merge(submissions, every_run, config)
    submissions_module.write_merged(merged, out)  # submissions.csv, named in its section
    robust_views["submissions"] = submissions_module.section(merged)
    (out / "leaderboard.md").write_text(_markdown(runs, tables, config, files, budget_views, robust_views,
                                                  every_run["config_hash"].nunique(), (tested, comparisons_made)))
    files["findings"] = _findings(every_run, runs, tables, tested, robust_views["frames"], config, out)
    from .html_report import write_html  # the interactive report; after leaderboard.md, whose claims head it
    files.update(write_html(results, tables, config, out, submissions_module.html_table(merged)))
    return {"runs": out / "runs.csv", "leaderboard": out / "leaderboard.md", "best_known": out / "best_known.csv",
            **files}


def _findings(every_run: pd.DataFrame, runs: pd.DataFrame, tables: dict[str, pd.DataFrame], tested: pd.DataFrame,
              robust: tuple[pd.DataFrame, pd.DataFrame], config: dict, out: Path) -> Path:
    """``findings.md``: README's findings table, filled from the same frames as ``leaderboard.md``."""
    budgets = {"main": config["budget"], "long": config.get("long_budget", 0)}
    groups = views.budget_groups(every_run, config["objective"], budgets) if budgets["long"] else {}
    long_table = views.long_budget_comparisons(every_run, config["objective"], budgets["long"]) if groups else pd.DataFrame()
    rows = findings.findings_rows(runs, tables["nominal"], tested, robust, (groups, long_table, budgets)) \
        if "nominal" in tables else []
    path = out / "findings.md"
    path.write_text(findings.findings_markdown(rows))
    return path


def _robust_views(results: Results, out: Path, files: dict[str, Path]) -> dict[str, list[str]]:
    """The robust track's section and claims line, the margins section, and their figures."""
    every_run = results.runs
    table = robust_report.robust_table(every_run)
    paired = robust_report.robust_comparisons(every_run) if not table.empty else pd.DataFrame()
    files.update(robust_report.robust_figures(results, table, out))
    if robust_report.margins_figure(every_run, out / "cost_vs_ms.png"):
        files["cost_vs_ms"] = out / "cost_vs_ms.png"
    if not table.empty:
        table.to_csv(out / "robust.csv", index=False)
    return {"frames": (table, paired), "section": robust_report.robust_section(every_run, table, paired),
            "claims": robust_report.robust_claim_lines(table, paired),
            "margins": robust_report.margins_section(every_run)}


def _budget_views(results: Results, known, config, out: Path, files: dict[str, Path]) -> list[str]:
    """The best-known costs, the ranking at both budgets and the fixed-target view (with its figure)."""
    every_run = results.runs
    objective = config["objective"]
    md = views.best_known_section(known, config.get("best_known_budget", 0))
    if not len(known) or objective not in set(known["objective"]):
        return md
    best = float(known.set_index("objective").loc[objective, "best_known_cost"])
    runtimes = views.runtimes_table(results, best)
    runtimes.to_csv(out / "runtimes.csv", index=False)
    budgets = {"main": config["budget"], "long": config.get("long_budget", 0)}
    md += views.budget_ranking_section(every_run, objective, best, budgets)
    md += views.long_budget_tests_section(every_run, objective, budgets)
    if budgets["long"] and views.long_cd_figure(every_run, objective, budgets, out / "critical_difference_long.png"):
        files["critical_difference_long"] = out / "critical_difference_long.png"
    figure = None
    if len(runtimes):
        shown = runtimes[runtimes["track"] == "long"]
        figure = files["runtime_ecdf"] = out / "runtime_ecdf.png"
        views.runtime_figure(shown if len(shown) else runtimes[runtimes["track"] == "main"], figure, config["budget"])
    return md + views.fixed_target_section(objective, best, runtimes, figure)


def _figures(runs, results: Results, out: Path) -> dict[str, Path]:
    histories, beta_histories = results.histories("main"), results.histories("beta")
    files = {}
    floor = physical_floor("nominal")["itae"]
    nominal_ok = main_experiment(runs)
    nominal_ok = nominal_ok[(nominal_ok["mode"] == "nominal") & (nominal_ok["status"] == "ok")]
    if histories:
        files["convergence"] = out / "convergence.png"
        plots.convergence(histories, files["convergence"], floor)
        final = {k: v[:, -1] for k, v in histories.items()}
        baselines = nominal_ok[nominal_ok["kind"] == BaselineKind.name].set_index("controller")["cost"].to_dict()
        files["final_costs"] = out / "final_costs.png"
        plots.final_costs(final, files["final_costs"], floor, baselines)
        optimizers_ok = nominal_ok[nominal_ok["kind"] == OptimizerKind.name]
        landing = {c: g[[f"gain_{n}" for n in GAIN_NAMES]].to_numpy() for c, g in optimizers_ok.groupby("controller")}
        files["gains"] = out / "gain_landing.png"
        plots.gain_landing(landing, *GainSet.bounds(), GAIN_NAMES, files["gains"])
    schemes = _response_schemes(runs, nominal_ok, results)
    if schemes:
        for mode, name, title in (("nominal", "step_nominal.png", "Step responses (median runs), nominal: the transient"),
                                  ("disturbance", "disturbance.png", "20 % load loss at 400 s (median runs)"),
                                  ("composite", "composite.png",
                                   "Perturbed plant: K -10 %, T +25 % (median runs): the transient")):
            files[mode] = out / name
            plots.responses(schemes, mode, files[mode], title)
    betas = {}
    for beta in SENSITIVITY_BETAS:
        if beta_label(beta) in beta_histories:
            betas[f"beta={beta}"] = beta_histories[beta_label(beta)][:, -1]
    if len(betas) == 3:
        files["beta"] = out / "beta_sensitivity.png"
        plots.beta_sensitivity(betas, files["beta"])
    return files


def _response_schemes(runs: pd.DataFrame, nominal_ok: pd.DataFrame, results: Results) -> dict[str, np.ndarray | dict]:
    """The paper's schemes A-E, the best tuning rule and the best reference optimiser (their gain
    sets), and the best RL agent (its recorded responses)."""
    schemes = {}
    for letter, controller in paper.SCHEMES.items():
        if (nominal_ok["controller"] == controller).any():
            schemes[f"{letter}: {plots.display_name(controller)}"] = run_gains(median_run(runs, controller))
    medians = nominal_ok.groupby("controller")["cost"].median()
    kinds = nominal_ok.groupby("controller")["kind"].first()
    rules = medians[(kinds == BaselineKind.name) & ~medians.index.isin(list(paper.SCHEMES.values()))]
    references = medians[(kinds == OptimizerKind.name) & ~medians.index.isin(list(paper.SCHEMES.values()))]
    for what, pool in (("best tuning rule", rules), ("best reference optimiser", references)):
        if len(pool):
            best = pool.idxmin()
            schemes[f"{what}: {plots.display_name(best)}"] = run_gains(median_run(runs, best))
    agents = [r for r in results.successful(RLKind.name) if r.trajectories]
    by_label: dict[str, list[RunRecord]] = {}
    for rec in sorted(agents, key=lambda r: (r.metrics["nominal"]["cost"], r.spec.seed)):
        by_label.setdefault(rec.spec.label, []).append(rec)
    if by_label:  # the best agent by median cost, shown by its median seed
        runs_of = min(by_label.values(), key=lambda rs: (np.median([r.metrics["nominal"]["cost"] for r in rs]),
                                                         rs[0].spec.label))
        median = runs_of[(len(runs_of) - 1) // 2]
        schemes[f"best RL agent: {plots.display_name(median.spec.label)} (median seed, "
                f"{median.spec.seed})"] = median.trajectories
    return schemes


def _optimiser_costs(runs: pd.DataFrame, mode: str = "nominal") -> dict[str, np.ndarray]:
    main = main_experiment(runs)
    main = main[(main["mode"] == mode) & (main["kind"] == OptimizerKind.name) & (main["status"] == "ok")]
    return groups_of(main, "cost")


def _cd_figure(runs: pd.DataFrame, out: Path) -> dict[str, Path]:
    costs = _optimiser_costs(runs)
    _, p, ranks = stats.kruskal(costs)
    if not np.isfinite(p):
        return {}
    path = out / "critical_difference.png"
    plots.critical_difference(ranks, stats.dunn(costs), path,
                              f"Nominal cost: mean rank of {sum(map(len, costs.values()))} runs "
                              "(Kruskal-Wallis, Dunn-Holm 5 %)")
    return {"critical_difference": path}


def _markdown(runs: pd.DataFrame, tables: dict[str, pd.DataFrame], config: dict, files: dict[str, Path],
              budget_views: list[str], robust_views: dict[str, list[str]], total_runs: int,
              tested: tuple[pd.DataFrame, dict]) -> str:
    md = _header_section(runs, config, total_runs)
    if "nominal" in tables:
        md += paper.claims_section(runs, tables["nominal"], robust_views["claims"], *tested)
    for mode, table in tables.items():
        md += _mode_section(runs, mode, table)
    md += robust_views["rl"] + robust_views["section"] + robust_views["margins"] + budget_views
    md += paper.beta_section(runs) + paper.elite_section(runs)
    md += paper.table3_section(runs)
    md += robust_views.get("submissions", [])
    md += _failed_section(runs)
    md += _figures_section(files)
    md.append("Raw data: `runs.csv` (one row per controller, seed and mode, every track), `leaderboard.csv`, "
              "`best_known.csv`, `convergence_median.csv`.")
    return "\n".join(md) + "\n"


def _header_section(runs: pd.DataFrame, config: dict, total_runs: int) -> list[str]:
    setting = json.dumps(config)
    return ["# ThermalFOPDT-v0 leaderboard", "", (
        f"Generated by `thermal-bench leaderboard` with `{setting}`: {total_runs} runs on every track (`runs.csv`), "
        f"{runs['config_hash'].nunique()} of them in the main experiment and its sensitivity tracks "
        "(wall times: `timing.json` and the run store, not committed). Every optimiser tunes the 8 gains with "
        f"a budget of {config['budget']} evaluations of the `{config['objective']}` objective, once per seed; the best "
        "gain set of each run is then evaluated in every mode. Baselines are deterministic (n = 1); each RL agent "
        "(`agent@episodes`) is one run per training seed. Cells are median [first quartile, third quartile] over seeds."
        + (f" Besides the main experiment: every optimiser again with {config['long_budget']:,} evaluations over "
           f"{config['long_seeds']} seeds (the ranking at 10x the budget), and the searches of the best-known costs "
           f"({config['best_known_budget']:,} evaluations each)." if config.get("long_budget") else "")
    ), ""]


def _mode_section(runs: pd.DataFrame, mode: str, table: pd.DataFrame) -> list[str]:
    floor = physical_floor(mode)
    floor_text = f"ITAE floor {floor['itae']:.0f}, settling-time floor {floor['settling_time_s']:.1f} s"
    md = [f"## Mode `{mode}`", "", f"Physical floors (no controller can beat them): {floor_text}.", ""]
    disturbance = "peak_deviation" in floor
    if disturbance:
        md += [_peak_reference_line(runs, mode, floor["peak_deviation"]), ""]
        md += [f"Settling time and overshoot are the set-point step's, over the step segment t < "
               f"{as_scenario(mode).load_time_s:g} s before the load step (SPEC section 5); the load step's own "
               "response is in the peak-deviation and recovery columns.", ""]
    reference = table["reference"].iloc[0] if len(table) else "lmpso"
    tests = comparison_tests(table)
    headers = ["rank", "controller", "kind", "n", "cost", "regret %", "ITAE", "settling time s", "overshoot %", "Ms"]
    if disturbance:
        headers += ["peak deviation degC", "recovery s"]
    headers += ["ITAE / floor", "settling / floor", *comparison_headers(tests, reference)]
    rows = []
    for _, r in table.iterrows():
        cells = [str(r["rank"]), r["controller"] + (f" ({r['n_failed']} failed)" if r["n_failed"] else ""),
                 r["kind"], str(r["n"])]
        cells += [summary_cell(r, "cost"), f"{r['regret_pct']:.2f}"]
        cells += [summary_cell(r, m) for m in TABLE_METRICS if m != "cost"]
        cells.append("n/a" if not np.isfinite(r["ms_median"]) else f"{r['ms_median']:.2f}")
        if disturbance:
            cells += [summary_cell(r, "peak_deviation"), summary_cell(r, "recovery_time_s")]
        cells += [f"{r['itae_floor_ratio']:.2f}", f"{r['settling_floor_ratio']:.2f}", *comparison_cells(r, tests)]
        rows.append(cells)
    md += [markdown_table(headers, rows), "", comparison_note(tests, reference), "", _rank_line(runs, mode), ""]
    return md


def _peak_reference_line(runs: pd.DataFrame, mode: str, reference_c: float) -> str:
    """The peak-deviation reference, and the runs of the mode's table that beat it."""
    main = main_experiment(runs)
    ok = main[(main["mode"] == mode) & (main["status"] == "ok")]
    below = ok[ok["peak_deviation"] < reference_c]["peak_deviation"]
    text = (f"Reference, not a floor: a peak deviation of {reference_c:.3f} degC, the drop that the load loss causes "
            "before any feedback controller at steady state can answer it (`thermal_env.floors`); a controller still "
            "moving at the load step can deviate less")
    if below.empty:
        return text + ", and no run of this table does."
    return text + f", as {len(below)} runs of this table do (lowest {fmt(below.min())} degC)."


def _rank_line(runs: pd.DataFrame, mode: str) -> str:
    costs = _optimiser_costs(runs, mode)
    sentence = rank_sentence(costs, "optimisers (every run; unpaired)")
    if sentence:
        return sentence
    return (f"Kruskal-Wallis test across optimisers: not computed; it needs at least 3 optimisers of 2 runs "
            f"(here {len(costs)} optimisers).")


def _failed_section(runs: pd.DataFrame) -> list[str]:
    failed = runs[runs["status"] != "ok"].drop_duplicates("config_hash")
    if not len(failed):
        return []
    return ["## Failed runs", "", *[f"- {r['controller']} seed {r['seed']}: {r['error']}" for _, r in failed.iterrows()], ""]


def _figures_section(files: dict[str, Path]) -> list[str]:
    if not files:
        return []
    md = ["## Figures", ""]
    for key, path in files.items():
        md += [f"![{key}]({path.name})", ""]
    return md
