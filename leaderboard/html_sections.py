"""The sections of the interactive report (``html_report``): the claims, a table per mode and
track, and the figures (``html_figures``) beside the tables they belong to.

Every number comes from the functions that write ``leaderboard.md`` (``tables``, ``robust_report``,
``rl_report``, ``views``, ``targets``), called on the same results; the claims from its text.
"""

from __future__ import annotations

import html
import re

import numpy as np
import pandas as pd

from thermal_env import GAIN_NAMES, MODES, as_scenario, physical_floor, simulate
from thermal_env.floors import full_heat_response

from . import html_figures as figs
from . import paper, rl_report, robust_report, targets, views
from .html_report import (
    Cell,
    Column,
    controller,
    frame_table,
    inline_markdown,
    integer,
    interval,
    label_name,
    number,
    ordered_tracks,
    p_value,
    summary,
    table_html,
    text,
    values,
    verdict,
)
from .kinds import LEARNED_KINDS, gain_set_kinds
from .kinds.baseline import BaselineKind
from .kinds.optimizer import OptimizerKind
from .kinds.rl import RLKind
from .results import Results
from .tables import main_experiment, median_run, run_gains

__all__ = ["sections", "response_data", "claim_lines", "FIGURE_IDS"]

#: The figures' element ids (plotly's ``div_id``), fixed so that a rerun writes the same bytes.
FIGURE_IDS = {"convergence": "fig-convergence", **{f"response_{m}": f"fig-response-{m}" for m in MODES},
              "rl_episodes": "fig-rl-episodes", "robust_test_costs": "fig-robust-test-costs",
              "runtime_ecdf": "fig-runtime-ecdf"}
_PLOTLY_CONFIG = {"displaylogo": False, "responsive": True}
_RESPONSE_TITLES = {"nominal": "Mode nominal: the set-point step", "disturbance": "Mode disturbance: 20 % load loss at 400 s",
                    "composite": "Mode composite: K -10 %, T +25 %", "drift": "Mode drift: K and T age over the run"}


def _figure(fig, key: str, note: str) -> str:
    body = fig.to_html(full_html=False, include_plotlyjs=False, div_id=FIGURE_IDS[key], config=_PLOTLY_CONFIG)
    return f'<div class="figure">{body}<p class="note">{note}</p></div>'


def sections(results: Results, tables: dict[str, pd.DataFrame], config: dict, markdown: str = "",
             submitted: str = "") -> list[tuple[str, str, str]]:
    """The page's sections, in order: ``(element id, title, HTML)``; the empty ones left out.

    ``markdown`` is ``leaderboard.md``'s text, for its claims section (:func:`claim_lines`).
    """
    runs = main_experiment(results.runs)
    colours = _colours(results.runs)
    known = targets.best_known(results.runs, dict.fromkeys([config["objective"], *MODES]))
    best = known.set_index("objective")["best_known_cost"].to_dict() if len(known) else {}
    out = [("claims", "What the paper claims, and what holds here", _claims(markdown))]
    out += [(f"mode-{mode}", f"Mode {mode}", _mode(mode, table)) for mode, table in tables.items()]
    out.append(("convergence", "Convergence", _convergence(results, best.get("nominal"), colours)))
    out.append(("responses", "Step responses", _responses(results, runs, tables, colours)))
    out.append(("rl", "RL agents", _rl(results, tables, colours)))
    out.append(("robust", "Robust track: held-out plants", _robust(results, colours)))
    out.append(("tracks", "The other tracks: long budget, Levy index, best-known searches",
                _tracks(results, known)))
    out.append(("fixed-target", "Fixed-target view", _fixed_target(results, best.get(config["objective"]), config,
                                                                    colours)))
    out.append(("submissions", "Submitted optimisers", submitted))  # leaderboard.submissions.html_table
    return [s for s in out if s[2]]


def _colours(every_run: pd.DataFrame) -> dict[str, str]:
    """A colour per controller (and RL agent): optimisers of the main track first, then the other
    optimiser labels; baselines and references; RL agents, then their budgets; anything else."""
    of_kind = {kind: sorted(labels.unique()) for kind, labels in every_run.groupby("kind")["controller"]}
    main = set(main_experiment(every_run)["controller"])
    optimisers = of_kind.pop(OptimizerKind.name, [])
    rl = of_kind.pop(RLKind.name, [])
    rules = of_kind.pop(BaselineKind.name, []) + of_kind.pop("reference", [])
    return figs.colour_map([sorted(optimisers, key=lambda c: (c not in main, c)), rules,
                            sorted({label.partition("@")[0] for label in rl}) + rl,
                            sorted(label for labels in of_kind.values() for label in labels)])


#: A tested claim in leaderboard.md: ``**Claim: verdict.** the numbers``.
_CLAIM_LINE = re.compile(r"^\*\*(?P<claim>.+): (?P<verdict>[^:*]+)\.\*\* ?(?P<numbers>.*)$")


def claim_lines(markdown: str) -> list[str]:
    """The bullets of ``leaderboard.md``'s section on the paper's claims (none if it has none)."""
    lines = markdown.splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith("## What the paper claims")), None)
    if start is None:
        return []
    bullets = []
    for line in lines[start + 1:]:
        if line.startswith("## "):
            break
        if line.startswith("- "):
            bullets.append(line[2:])
    return bullets


def _claims(markdown: str) -> str:
    """The claims as ``leaderboard.md`` words them, a tested claim a row: read from the file, written
    just before, so that the claims' statistics are not computed twice."""
    rows, others = [], []
    for line in claim_lines(markdown):
        match = _CLAIM_LINE.match(line)
        if match:
            rows.append([text(match["claim"]), verdict(match["verdict"]),
                         Cell(inline_markdown(match["numbers"]), match["numbers"])])
        else:
            others.append(f"<li>{inline_markdown(line)}</li>")
    if not rows and not others:
        return ""
    table = table_html("t-claims", ["claim (the paper's words)", "verdict", "the numbers"], rows,
                       "Each claim tested on the main experiment's runs, the rule of each verdict in "
                       "leaderboard/claims.py (the same sentences as leaderboard.md).") if rows else ""
    return table + (f"\n<ul>{''.join(others)}</ul>" if others else "")


def _mode(mode: str, table: pd.DataFrame) -> str:
    floor = physical_floor(mode)
    disturbance = "peak_deviation" in floor
    reference = str(table["reference"].iloc[0]).upper() if "reference" in table and len(table) else "the reference"
    columns: list[Column] = [
        ("rank", ("rank",), lambda r: integer(r["rank"])),
        ("controller", ("controller",), lambda r: controller(r["controller"], f" ({r['n_failed']} failed)"
                                                             if r.get("n_failed", 0) else "")),
        ("kind", ("kind",), lambda r: text(r["kind"])),
        ("n", ("n",), lambda r: integer(r["n"])),
        ("cost", ("cost_median",), lambda r: summary(r, "cost")),
        ("regret %", ("regret_pct",), lambda r: number(r["regret_pct"], f"{r['regret_pct']:.2f}")),
        ("ITAE", ("itae_median",), lambda r: summary(r, "itae")),
        ("settling time s", ("settling_time_s_median",), lambda r: summary(r, "settling_time_s")),
        ("overshoot %", ("overshoot_pct_median",), lambda r: summary(r, "overshoot_pct")),
        ("Ms", ("ms_median",), lambda r: number(r["ms_median"], f"{r['ms_median']:.2f}")),
    ]
    if disturbance:
        columns += [("peak deviation degC", ("peak_deviation_median",), lambda r: summary(r, "peak_deviation")),
                    ("recovery s", ("recovery_time_s_median",), lambda r: summary(r, "recovery_time_s"))]
    columns += [
        ("ITAE / floor", ("itae_floor_ratio",), lambda r: number(r["itae_floor_ratio"], f"{r['itae_floor_ratio']:.2f}")),
        ("settling / floor", ("settling_floor_ratio",),
         lambda r: number(r["settling_floor_ratio"], f"{r['settling_floor_ratio']:.2f}")),
        (f"p vs {reference} (Holm)", ("p_vs_ref_holm",), lambda r: p_value(r["p_vs_ref_holm"])),
        (f"paired cost diff. vs {reference} [95 % CI]", ("diff_vs_ref_median", "diff_vs_ref_low", "diff_vs_ref_high"),
         lambda r: interval(r["diff_vs_ref_median"], r["diff_vs_ref_low"], r["diff_vs_ref_high"])),
        ("P(beats it) [95 % CI]", ("p_beats_ref", "p_beats_ref_low", "p_beats_ref_high"),
         lambda r: interval(r["p_beats_ref"], r["p_beats_ref_low"], r["p_beats_ref_high"])),
        ("verdict (ROPE 1 %)", ("verdict",), lambda r: verdict(r["verdict"])),
    ]
    floors = f"ITAE floor {floor['itae']:.0f}, settling-time floor {floor['settling_time_s']:.1f} s"
    if disturbance:
        floors += f"; peak-deviation reference {floor['peak_deviation']:.3f} degC (from steady state)"
    return frame_table(f"t-mode-{mode}", table, columns, html.escape(
        f"The main experiment in mode {mode}, ranked by median cost. Physical floors: {floors}."))


def _convergence(results: Results, best_known: float | None, colours: dict[str, str]) -> str:
    histories = results.histories("main")
    if not histories:
        return ""
    fig = figs.convergence_figure(histories, results.histories("beta"), physical_floor("nominal")["itae"],
                                  best_known, colours)
    return _figure(fig, "convergence", "Best-so-far nominal cost of every optimiser of the main experiment; the "
                   "Levy-index runs of LMPSO wait in the legend (dashed). Drag the range slider to zoom on the "
                   "evaluations, the buttons to zoom on the best costs; hover for the numbers.")


def response_data(results: Results, runs: pd.DataFrame, order: list[str]) -> dict[str, dict[str, tuple]]:
    """mode -> controller -> (y, u): each gain set's median run (by nominal cost) simulated with
    ``thermal_env.simulate``, each policy's (RL agent, reference) median run as recorded; in ``order``."""
    out: dict[str, dict[str, tuple]] = {mode: {} for mode in MODES}
    kinds = runs.drop_duplicates("controller").set_index("controller")["kind"]
    policies: dict[str, list] = {}
    for rec in results.successful(track="main"):
        if rec.trajectories:
            policies.setdefault(rec.spec.label, []).append(rec)
    succeeded = set(runs.loc[(runs["status"] == "ok") & (runs["mode"] == "nominal"), "controller"])
    for label in order:
        if label not in succeeded:  # every run failed: nothing to show
            continue
        if label in kinds.index and kinds[label] in gain_set_kinds():
            gains = run_gains(median_run(runs, label))
            for mode in MODES:
                trajectory = simulate(gains, mode)
                out[mode][label] = (trajectory.y, trajectory.u)
        elif label in policies:
            ordered = sorted(policies[label], key=lambda r: (r.metrics["nominal"]["cost"], r.spec.seed))
            median = ordered[(len(ordered) - 1) // 2]
            for mode, response in median.trajectories.items():
                if mode in out:
                    out[mode][label] = (np.asarray(response["y"]), np.asarray(response["u"]))
    return out


def _shown_responses(nominal: pd.DataFrame) -> set[str]:
    """The paper's schemes A-E, and the best of each other kind (as ``step_nominal.png`` shows them)."""
    shown = set(paper.SCHEMES.values())
    others = nominal[~nominal["controller"].isin(shown)]
    for kind in (BaselineKind.name, OptimizerKind.name, RLKind.name, "reference"):
        of_kind = others[others["kind"] == kind]
        if len(of_kind):
            shown.add(of_kind.iloc[0]["controller"])
    return shown


def _responses(results: Results, runs: pd.DataFrame, tables: dict[str, pd.DataFrame], colours: dict[str, str]) -> str:
    if "nominal" not in tables or runs.empty:
        return ""
    nominal = tables["nominal"]
    data = response_data(results, runs, list(nominal["controller"]))
    shown = _shown_responses(nominal)
    parts = []
    for mode in MODES:
        if not data[mode]:
            continue
        scenario = as_scenario(mode)
        r = scenario.setpoint_c
        reference = {"sample_time_s": scenario.sample_time_s, "setpoint_c": r, "band_c": 0.02 * abs(scenario.step_c)}
        if scenario.has_disturbance:
            reference.update(load_time_s=scenario.load_time_s, x_range=(300, scenario.horizon_s), y_range=(r - 12, r + 12))
        else:
            reference.update(full_heat=np.minimum(full_heat_response(mode), r), x_range=(0, 300))
        fig = figs.response_figure(_RESPONSE_TITLES.get(mode, f"Mode {mode}"), data[mode], shown, colours, reference)
        parts.append(_figure(fig, f"response_{mode}", "Median run (by nominal cost) of every controller of the main "
                             "experiment, the legend in the nominal ranking's order: gain sets simulated from their "
                             "gains, the RL agents and the model-based references as recorded (they have no drift "
                             "run). Zoom with the mouse; double-click to return."))
    return "\n".join(parts)


def _agent_budget(label: str) -> tuple[str, int]:
    agent, _, budget = label.partition("@")
    return agent, int(budget) if budget.isdigit() else 0


def _rl(results: Results, tables: dict[str, pd.DataFrame], colours: dict[str, str]) -> str:
    """Each agent and budget: its cost in every mode, the comparison with the reference, the robust test mean."""
    rows_of = {mode: t[t["kind"].isin(LEARNED_KINDS)].set_index("controller") for mode, t in tables.items()}
    labels = sorted(rows_of.get("nominal", pd.DataFrame()).index, key=_agent_budget)
    if not labels:
        return ""
    scored = results.runs[results.runs["kind"].isin(LEARNED_KINDS) & (results.runs["mode"] == "nominal")
                          & (results.runs["track"] == "main") & (results.runs["status"] == "ok")]
    headers = ["agent", "episodes", "n", *[f"{m} cost" for m in rows_of], "nominal diff. vs LMPSO [95 % CI]",
               "p (Holm)", "verdict", "robust test mean"]
    rows = []
    for label in labels:
        agent, budget = _agent_budget(label)
        nominal = rows_of["nominal"].loc[label]
        cells = [controller(agent), integer(budget), integer(nominal["n"])]
        cells += [summary(rows_of[m].loc[label], "cost") if label in rows_of[m].index else number(np.nan) for m in rows_of]
        cells += [interval(*(nominal.get(c, np.nan) for c in ("diff_vs_ref_median", "diff_vs_ref_low", "diff_vs_ref_high"))),
                  p_value(nominal.get("p_vs_ref_holm", np.nan)), verdict(nominal.get("verdict", ""))]
        cells.append(values(scored[scored["controller"] == label]["robust_test_mean"].dropna()))
        rows.append(cells)
    md = table_html("t-rl", headers, rows, "The RL agents of the main experiment: median [IQR] over training seeds; "
                    "the comparison with LMPSO as in the mode tables.")
    return md + _episodes(results, colours)


def _episodes(results: Results, colours: dict[str, str]) -> str:
    curves = rl_report.rl_curves(results)
    if curves.empty:
        return ""
    agents = {}
    for agent, group in curves.groupby("agent", sort=True):
        table = group.pivot_table(index="seed", columns="episodes", values="nominal_cost").dropna(axis=1)
        agents[agent] = (table.columns.to_numpy(dtype=float), table.to_numpy())
    main, long = results.histories("main"), results.histories("long")
    optimisers = {label: [h[label] for h in (main, long) if label in h] for label in sorted(main)}
    nominal = main_experiment(results.runs)
    baselines = nominal[(nominal["kind"] == BaselineKind.name) & (nominal["mode"] == "nominal")
                        & (nominal["status"] == "ok")]
    rule = None
    if len(baselines):
        best = baselines.sort_values(["cost", "controller"]).iloc[0]
        rule = (best["controller"], float(best["cost"]))
    shown = {"pso", "ipso", "lmpso", "cmaes", *agents}
    fig = figs.episodes_figure(optimisers, agents, physical_floor("nominal")["itae"], rule, shown, colours)
    return _figure(fig, "rl_episodes", "Optimisers: median best-so-far cost against evaluations (the paper's budget, "
                   "then the long-budget runs, dashed); RL agents: the deterministic policy's nominal cost against "
                   "training episodes, the untrained policy at the left. The other optimisers wait in the legend.")


def _robust(results: Results, colours: dict[str, str]) -> str:
    every_run = results.runs
    table = robust_report.robust_table(every_run)
    if table.empty:
        return ""
    table = table.assign(rank=np.arange(1, len(table) + 1))
    suffix = {e: e[len(c):] for e, c in zip(table["entry"], table["controller"], strict=True)}
    columns: list[Column] = [
        ("rank", ("rank",), lambda r: integer(r["rank"])),
        ("controller", ("entry", "controller"), lambda r: controller(r["controller"], suffix[r["entry"]])),
        ("tuned on", ("tuned_on",), lambda r: text(r["tuned_on"])), ("n", ("n",), lambda r: integer(r["n"])),
        *[(header, (f"{name}_median",), lambda r, name=name: summary(r, name)) for header, name in (
            ("test mean cost", "robust_test_mean"), ("CVaR 20 %", "robust_test_cvar20"), ("worst", "robust_test_worst"),
            ("training mean", "robust_train_mean"), ("gap (test - training)", "robust_generalisation_gap"),
            ("nominal cost", "cost"))],
        ("Ms", ("ms_median",), lambda r: number(r["ms_median"], f"{r['ms_median']:.2f}")),
    ]
    parts = [frame_table("t-robust", table, columns, "Every controller on the held-out perturbed plants, ranked by "
                         "median test mean (docs/leaderboard.md, the robust track).")]
    costs = robust_report._median_test_costs(robust_report.scored_runs(every_run), results.test_costs())
    names = {e: label_name(c) + suffix[e] for e, c in zip(table["entry"], table["controller"], strict=True)}
    entry_colours = {e: colours[c] for e, c in zip(table["entry"], table["controller"], strict=True)}
    fig = figs.robust_costs_figure(costs, table["entry"].tolist(), names, entry_colours)
    parts.append(_figure(fig, "robust_test_costs", "The test costs of each entry's median run (by test mean), best "
                         "on top; hover a box for its quartiles, median, mean and fences."))
    return "\n".join(parts)


def _track_rows(ok: pd.DataFrame, best: dict[str, float]) -> list[list[Cell]]:
    """One row per controller and objective of one track's successful runs: its cost on the
    objective it was tuned on (``targets.objective_costs``), the regret, the nominal settling time."""
    settling = ok[ok["mode"] == "nominal"].set_index("config_hash")["settling_time_s"]
    rows = []
    for objective in sorted(ok["objective"].unique()):
        costs = targets.objective_costs(ok[ok["objective"] == objective], objective)
        for label, group in costs.groupby("controller"):
            cost = group["objective_cost"].to_numpy()
            regret = targets.regret_pct(np.median(cost), best[objective]) if objective in best else np.nan
            rows.append([controller(label), text(objective), integer(group["budget"].max()), integer(len(group)),
                         values(cost), number(cost.min()), number(regret, f"{regret:.2f}"),
                         values(settling.reindex(group["config_hash"]).dropna().to_numpy())])
    return rows


def _tracks(results: Results, known: pd.DataFrame) -> str:
    """A table per track beyond the main and robust ones, and the best-known costs."""
    every_run = results.runs
    best = known.set_index("objective")["best_known_cost"].to_dict() if len(known) else {}
    parts = []
    for track in ordered_tracks(every_run):
        if track in ("main", "robust"):
            continue
        rows = _track_rows(every_run[(every_run["track"] == track) & (every_run["status"] == "ok")], best)
        if rows:
            parts.append(f"<h3>Track {html.escape(track)}</h3>\n" + table_html(
                f"t-track-{track}", ["controller", "tuned on", "budget", "n", "cost on its objective", "best run",
                                     "regret % (median)", "nominal settling time s"], rows))
    if len(known):
        searches = [c for c in known.columns if c.startswith("search:")]
        columns: list[Column] = [
            ("objective", ("objective",), lambda r: text(r["objective"])),
            ("best-known cost", ("best_known_cost",), lambda r: number(r["best_known_cost"])),
            ("found by", ("controller", "track", "seed"),
             lambda r: Cell(f"{controller(r['controller']).html}, seed {int(r['seed'])} ({html.escape(r['track'])} "
                            "track)", label_name(r["controller"]))),
            *[(label_name(c[7:]), (c,), lambda r, c=c: number(r[c])) for c in searches],
            ("gain set (" + ", ".join(GAIN_NAMES) + ")", tuple(f"gain_{n}" for n in GAIN_NAMES),
             lambda r: text(", ".join(f"{r[f'gain_{n}']:.6g}" for n in GAIN_NAMES)))]
        parts.append("<h3>Best-known costs</h3>\n" + frame_table(
            "t-best-known", known, columns, "The lowest cost any gain set reaches on each objective: the regret "
            "columns and the fixed targets are relative to it."))
    return "\n".join(parts)


def _fixed_target(results: Results, best: float | None, config: dict, colours: dict[str, str]) -> str:
    if best is None or not np.isfinite(best):
        return ""
    runtimes = views.runtimes_table(results, best)
    if runtimes.empty:
        return ""
    headers = ["optimiser", *[f"ERT to {f:g}x ({f * best:,.0f})" for f in targets.TARGET_FACTORS]]
    parts, evaluations, curves = [], {}, {}
    for track in ("main", "long"):
        rows_of_track = runtimes[runtimes["track"] == track]
        if rows_of_track.empty:
            continue
        matrices = views._runtime_matrices(rows_of_track)
        rows = []
        for label, (matrix, budgets) in matrices.items():
            cells = [controller(label)]
            for j in range(matrix.shape[1]):
                ert, hits = targets.expected_running_time(matrix[:, j], budgets)
                shown = f"{ert:,.0f}" if np.isfinite(ert) else "inf"
                cells.append(number(ert, f"{shown} ({hits}/{len(budgets)})"))
            rows.append(cells)
        parts.append(f"<h3>Track {track}: budget {rows_of_track['budget'].max():,} evaluations</h3>\n"
                     + table_html(f"t-ert-{track}", headers, rows, "Expected running time (evaluations) to each "
                                  "target, COCO's definition; in brackets the runs that reach it."))
        evaluations[track] = np.unique(np.geomspace(1, rows_of_track["budget"].max(), 400).round())
        curves[track] = {label: (targets.runtime_ecdf(matrix, evaluations[track]), len(budgets))
                         for label, (matrix, budgets) in matrices.items()}
    shown_track = "long" if "long" in curves else "main"
    title = f"Runtime ECDF: targets {', '.join(f'{f:g}' for f in targets.TARGET_FACTORS)} x the best-known cost"
    fig = figs.runtime_ecdf_figure(evaluations, curves, config["budget"], shown_track, colours, title)
    parts.append(_figure(fig, "runtime_ecdf", f"The share of (run, target) pairs each optimiser reaches within x "
                         f"evaluations; the {shown_track} track drawn, the other in the legend."))
    return "\n".join(parts)
