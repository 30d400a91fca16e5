"""The RL agents in the leaderboard: their section, training cost, figures and curves.

Each agent (``baselines.rl.AGENTS``) is a controller per budget, ``agent@B``, with one run per
training seed (n = 5 by default). The mode tables rank them beside everything else, and compare
them with LMPSO unpaired, every agent run against every LMPSO run (an agent's training seed k
shares no randomness with LMPSO's seed k; :func:`leaderboard.tables.comparisons` with
``kind="rl"``: a family of its own for Holm, so that the optimisers' corrected p-values do not
depend on how many agents there are). This module adds the summary across modes, the robust
track's comparison, the training time, the one-axis figure of episodes and the learning curves.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from thermal_env import MODES, physical_floor

from . import plots, robust_report
from .kinds import LEARNED_KINDS
from .kinds.baseline import BaselineKind
from .kinds.clone import CloneKind
from .kinds.rl import RLKind
from .tables import (
    comparison_headers,
    comparison_note,
    comparison_tests,
    fmt,
    main_experiment,
    markdown_table,
    p_text,
    values_cell,
    verdict_text,
)

if TYPE_CHECKING:
    from .records import RunRecord
    from .results import Results

__all__ = ["rl_section", "rl_robust_comparisons", "rl_curves", "rl_figures", "training_summary"]


def _rl(every_run: pd.DataFrame) -> pd.DataFrame:
    runs = main_experiment(every_run)
    return runs[runs["kind"].isin(LEARNED_KINDS) & (runs["status"] == "ok")]  # the cloned bounds beside the agents


def _agent_and_budget(label: str) -> tuple[str, int]:
    agent, _, budget = label.partition("@")
    return agent, int(budget)


def training_summary(results: Results) -> pd.DataFrame:
    """One row per trained agent and seed: its training time and env steps/s, counted once."""
    return pd.DataFrame([{"agent": agent, "seed": seed, "train_seconds": rec.info["train_seconds"],
                          "env_steps_per_s": rec.info["env_steps_per_s"], "episodes": rec.spec.budget}
                         for (agent, seed), rec in results.trainings().items()])


def rl_robust_comparisons(every_run: pd.DataFrame, reference: str = "lmpso") -> pd.DataFrame:
    """Each RL agent scored on the robust track against the robust-tuned ``reference``, on the test
    mean, unpaired (every agent run against every run of the reference), Holm over the agents."""
    scored = robust_report.scored_runs(every_run)
    ref = scored[(scored["track"] == "robust") & (scored["controller"] == reference)].set_index("seed")["robust_test_mean"]
    rows = [{"controller": controller,
             **robust_report.test_mean_cells(group.set_index("seed")["robust_test_mean"], ref, paired=False)}
            for controller, group in scored[scored["kind"].isin(LEARNED_KINDS)].groupby("controller")]
    return robust_report.add_holm(pd.DataFrame(rows))


def rl_section(results: Results, paired: pd.DataFrame, reference: str = "lmpso") -> list[str]:
    """The RL agents' section: per agent and budget, the cost in every mode, the paired comparison
    with ``reference`` on the nominal plant, the robust test mean and the training cost."""
    every_run = results.runs
    rl = _rl(every_run)
    if rl.empty:
        return []
    ref = main_experiment(every_run)
    ref = ref[(ref["controller"] == reference) & (ref["status"] == "ok")]
    nominal_pairs = paired[(paired["mode"] == "nominal")].set_index("controller") if len(paired) else pd.DataFrame()
    tests = comparison_tests(nominal_pairs[nominal_pairs.index.isin(rl["controller"])]) if len(paired) else ()
    against = comparison_headers(tests, reference)
    headers = ["agent", "episodes", "n", *[f"{m} cost" for m in MODES], "ITAE / floor",
               f"nominal {against[1]}", against[0], against[3], "nominal cost / MPC's", "runs below the MPC",
               "robust test mean"]
    mpc = _reference_cost(every_run, "mpc")
    rows = []
    labels = sorted(rl["controller"].unique(), key=lambda c: (_agent_and_budget(c)[0], _agent_and_budget(c)[1]))
    floor = physical_floor("nominal")["itae"]
    for label in labels:
        group = rl[rl["controller"] == label]
        agent, budget = _agent_and_budget(label)
        cells = [plots.display_name(agent), f"{budget:,}", str(group["seed"].nunique())]
        cells += [values_cell(group[group["mode"] == m]["cost"].to_numpy()) for m in MODES]
        cells.append(f"{np.median(group[group['mode'] == 'nominal']['itae']) / floor:.2f}")
        if label in nominal_pairs.index and np.isfinite(nominal_pairs.loc[label, "diff_vs_ref_median"]):
            r = nominal_pairs.loc[label]
            cells += [f"{fmt(r['diff_vs_ref_median'])} [{fmt(r['diff_vs_ref_low'])}, {fmt(r['diff_vs_ref_high'])}]",
                      p_text(r["p_vs_ref_holm"]),
                      verdict_text(r["verdict"], r["posterior_worse"], r["posterior_rope"], r["posterior_better"])]
        else:
            cells += ["n/a", "n/a", "n/a"]
        nominal_costs = group[group["mode"] == "nominal"]["cost"].to_numpy()
        cells += ([f"{np.median(nominal_costs) / mpc:.2f}", f"{int((nominal_costs < mpc).sum())} of {len(nominal_costs)}"]
                  if np.isfinite(mpc) else ["n/a", "n/a"])
        robust = group[group["mode"] == "nominal"]["robust_test_mean"].dropna().to_numpy()
        cells.append(values_cell(robust) if robust.size else "-")
        rows.append(cells)
    clones = ("", "Rows `clone_*` are the cloned bounds (`baselines/clone.py`, docs/baselines.md \"Cloned bounds\"): the "
              "agents' network on the agents' observation, trained by DAgger to imitate the MPC (heater) or the "
              "best-known tuned fuzzy PID (gains); their episodes are the expert-labelled DAgger episodes, n their "
              "seeds.") if (rl["kind"] == CloneKind.name).any() else ()
    md = ["## RL agents", "", _protocol_text(ref, rl), *clones, "", markdown_table(headers, rows), "",
          comparison_note(tests, reference) + _mpc_note(rl, mpc), ""]
    md += _training_lines(results) + _robust_lines(every_run, reference)
    return md


def _reference_cost(every_run: pd.DataFrame, name: str) -> float:
    """The nominal cost of the deterministic reference ``name`` (NaN if it has no run)."""
    runs = main_experiment(every_run)
    row = runs[(runs["controller"] == name) & (runs["mode"] == "nominal") & (runs["status"] == "ok")]
    return float(row["cost"].iloc[0]) if len(row) else math.nan


def _mpc_note(rl: pd.DataFrame, mpc: float) -> str:
    if not np.isfinite(mpc):
        return ""
    n_agent = int(rl[rl["mode"] == "nominal"].groupby("controller")["seed"].nunique().max())
    # the MPC is one deterministic run: against it only a sign test on the agent's runs is possible
    sign_p = min(1.0, 2.0 * 0.5 ** n_agent)
    text = (f" Against the MPC (one deterministic run, cost {fmt(mpc)}): the ratio of the agent's median nominal cost to "
            "it and how many of its runs cost less")
    if sign_p >= 0.05:
        return text + (f"; with {n_agent} runs an exact two-sided sign test cannot reach 5 % (its smallest p, all runs "
                       f"on one side, is {p_text(sign_p)}), so these are descriptive, not a test.")
    return text + f" (an exact two-sided sign test on {n_agent} runs reaches p = {p_text(sign_p)} when all lie on one side)."


def _interfaces() -> str:
    """How often each agent interface decides and what it is rewarded with, from ``baselines.zoo``."""
    from baselines.zoo import AGENT_ENVS

    rewards = {"cost": "the benchmark's cost increment", "abs_error": "the normalised absolute error"}
    parts = [f"{env_id.removeprefix('ThermalFOPDT').removesuffix('-v0')} decides every {c.control_interval_s:g} s, "
             f"rewarded with {rewards.get(c.reward, c.reward)}" for env_id, c in AGENT_ENVS.items()]
    return "; ".join(parts)


def _budgets(rl: pd.DataFrame) -> dict[str, list[int]]:
    """Each agent's saved budgets (episodes), from its rows' labels ``agent@B``."""
    found: dict[str, set[int]] = {}
    for label in rl[rl["kind"] == RLKind.name]["controller"].unique():
        agent, budget = _agent_and_budget(label)
        found.setdefault(plots.display_name(agent), set()).add(budget)
    return {agent: sorted(b) for agent, b in sorted(found.items())}


def _protocol_text(ref: pd.DataFrame, rl: pd.DataFrame) -> str:
    n_ref = ref[ref["mode"] == "nominal"]["seed"].nunique()
    n_agent = int(rl[rl["mode"] == "nominal"].groupby("controller")["seed"].nunique().max())
    # the exact two-sided Mann-Whitney p when every agent run is worse than every LMPSO run
    smallest = 2.0 / math.comb(n_agent + n_ref, n_agent)
    budgets = ", ".join(f"{a} {'/'.join(f'{b:,}' for b in bs)}" for a, bs in _budgets(rl).items())
    return ("Six agents (`baselines/rl.py`, `docs/baselines.md`): PPO and SAC (stable-baselines3) driving the heater, "
            "or the gains of a PID as a residual on the Cohen-Coon PID (+-50 %) or across the optimisers' whole search "
            f"box, all with the Markov observation (the commands in the 30 s dead-time pipeline); {_interfaces()} (the "
            "training reward; the score is the benchmark's cost for every row; the heater agents' protocol is the one "
            "the diagnosis found best, `docs/baselines.md`); hyperparameters in `hyperparams/ppo.yml` and "
            "`hyperparams/sac.yml` (RL Zoo's format), chosen on tuning seeds 100 and 101; trained on the nominal plant "
            "with seeds 0-4 on the native vector env (50 episodes at once), and saved at these training episodes: "
            f"{budgets}. Each agent is evaluated deterministically. Cells are median [IQR] over the "
            "training seeds. An agent's training seed k shares no randomness with LMPSO's seed k, so the comparison "
            f"with LMPSO is unpaired: the agent's {n_agent} runs against all {n_ref} of LMPSO's (with {n_agent} "
            f"against {n_ref}, the smallest two-sided Mann-Whitney p, every agent run worse than every LMPSO run, is "
            f"{p_text(smallest)}). Holm over every agent, budget and mode.")


def _training_lines(results: Results) -> list[str]:
    summary = training_summary(results)
    if summary.empty:
        return []
    per_agent = summary.groupby("agent").agg(seconds=("train_seconds", "median"), rate=("env_steps_per_s", "median"),
                                             episodes=("episodes", "max"), n=("seed", "count"))
    parts = [f"{plots.display_name(a)} {int(r['episodes']):,} episodes in {r['seconds']:.0f} s ({r['rate']:,.0f} env "
             f"steps/s)" for a, r in per_agent.iterrows()]
    total = summary["train_seconds"].sum()
    # the sum of the trainings' own times: core-minutes; the wall time of `train-rl --jobs 2` is
    # not recorded per agent, so it is not derived here (docs/speed.md has a measured one)
    return [f"Training, measured (median per seed, one core each): {'; '.join(parts)}. All {len(summary)} trainings: "
            f"{total / 60:.1f} core-minutes (`thermal-bench train-rl --jobs 2` runs two at a time).", ""]


def _robust_lines(every_run: pd.DataFrame, reference: str) -> list[str]:
    table = rl_robust_comparisons(every_run, reference)
    if table.empty or "p_holm" not in table:
        return []
    tests = comparison_tests(table.dropna(subset=["p"]))
    against = comparison_headers(tests, reference)
    headers = ["agent", "runs", f"{reference.upper()} runs", f"test-mean shift vs robust-tuned {reference.upper()} [95 % CI]",
               against[0], against[3]]
    rows = [[plots.display_name(r["controller"]), str(int(r["n"])),
             str(int(r["n_ref"])), f"{fmt(r['diff'])} [{fmt(r['low'])}, {fmt(r['high'])}]", p_text(r["p_holm"]),
             f"{r['verdict']} (P = {r['posterior']:.3f})"] for _, r in table.iterrows()]
    return ["On the robust track's 200 held-out plants (agents trained on the nominal plant only; their observation "
            "keeps its 30 s window whatever the plant's dead time), against the robust-tuned "
            f"{reference.upper()}, unpaired:", "", markdown_table(headers, rows), ""]


def rl_curves(results: Results) -> pd.DataFrame:
    """Every agent's learning curve: the deterministic nominal cost at each recorded training episode."""
    return _curves_table(results.trainings())


def _curves_table(trainings: dict[tuple[str, int], RunRecord]) -> pd.DataFrame:
    return pd.DataFrame(sorted(({"agent": agent, "seed": seed, "episodes": int(episodes), "nominal_cost": cost}
                                for (agent, seed), rec in trainings.items()
                                for episodes, cost in rec.info["curve"]),
                               key=lambda row: (row["agent"], row["seed"], row["episodes"])))


def rl_figures(results: Results, out: Path) -> dict[str, Path]:
    """The one-axis figure and the learning curves, and ``rl_curves.csv``."""
    every_run = results.runs
    histories = {track: results.histories(track) for track in ("main", "long")}
    trainings = results.trainings()
    curves = _curves_table(trainings)
    if curves.empty:
        return {}
    curves.to_csv(out / "rl_curves.csv", index=False)
    floor = physical_floor("nominal")["itae"]
    agents = {}
    for agent, group in curves.groupby("agent", sort=False):
        table = group.pivot_table(index="seed", columns="episodes", values="nominal_cost").dropna(axis=1)
        agents[agent] = (table.columns.to_numpy(dtype=float), table.to_numpy())
    shown = [name for name in ("pso", "ipso", "lmpso", "cmaes") if name in histories.get("main", {})]
    optimisers = {name: [h[name] for h in (histories.get("main", {}), histories.get("long", {})) if name in h]
                  for name in shown}
    baselines = main_experiment(every_run)
    baselines = baselines[(baselines["kind"] == BaselineKind.name) & (baselines["mode"] == "nominal")]
    rule = None
    if len(baselines):
        best = baselines.sort_values("cost").iloc[0]
        rule = (best["controller"], float(best["cost"]))
    files = {"rl_episodes_axis": out / "rl_episodes_axis.png", "rl_learning_curves": out / "rl_learning_curves.png"}
    plots.episodes_axis(optimisers, agents, files["rl_episodes_axis"], floor, rule)
    per_agent: dict[str, dict] = {}
    for (agent, seed), rec in trainings.items():
        curve, train = np.array(rec.info["curve"]), np.array(rec.info["train_costs"] or [[0, np.nan]])
        per_agent.setdefault(agent, {})[seed] = (curve[:, 0], curve[:, 1], train[:, 0], train[:, 1])
    plots.learning_curves(per_agent, files["rl_learning_curves"], floor)
    return files
