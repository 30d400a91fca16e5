"""The leaderboard's figures: convergence, responses, beta sensitivity, final costs.

Figures are plain ``matplotlib.figure.Figure`` objects saved to PNG: no pyplot state and no
backend chosen at import, so importing this module changes nothing for the caller.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from thermal_env import as_scenario, simulate
from thermal_env.floors import full_heat_response

from .figure_cache import cached
from .kinds.optimizer import OptimizerKind

__all__ = ["convergence", "responses", "beta_sensitivity", "final_costs", "critical_difference", "gain_landing",
           "runtime_ecdf", "test_cost_distributions", "cost_vs_ms", "episodes_axis", "learning_curves",
           "display_name", "DISPLAY_NAMES"]

#: How the figures name the controllers.
DISPLAY_NAMES = {
    "pso": "PSO (paper's settings)", "pso_constriction": "PSO (constriction)", "ipso": "IPSO", "lmpso": "LMPSO",
    "random": "random search", "cmaes": "CMA-ES", "de": "DE", "ngopt": "NGOpt", "pyswarms": "pyswarms PSO",
    "ziegler_nichols": "Ziegler-Nichols PID", "cohen_coon": "Cohen-Coon PID", "simc": "SIMC PI", "amigo": "AMIGO PID",
    "itae_setpoint": "ITAE-rule PID", "empirical_fuzzy": "empirical fuzzy PID", "ppo_heater": "PPO heater",
    "ppo_gains_residual": "PPO gains (residual)", "ppo_gains_wide": "PPO gains (wide)", "sac_heater": "SAC heater",
    "sac_gains_residual": "SAC gains (residual)", "sac_gains_wide": "SAC gains (wide)",
    "best_known[cmaes_ipop]": "IPOP-CMA-ES (long search)",
    "best_known[de]": "DE (long search)", "smith_predictor": "Smith predictor (PI)", "mpc": "MPC",
}
_COST_LABEL = "cost J = ITAE + 1e-3 ISU"
_HEATER_LABEL = "heater command u (heater units, 0-200)"


def display_name(controller: str) -> str:
    """``controller``'s name in the figures and the report (the label itself for unknown ones).

    An RL label ``agent@B`` reads "agent, B episodes"; a variant ``name[options]`` (the Levy-index
    and elite-pool runs) reads as its base's display name with the options in brackets.
    """
    agent, _, budget = controller.partition("@")
    if budget:
        return f"{DISPLAY_NAMES.get(agent, agent)}, {budget} episodes"
    if controller in DISPLAY_NAMES:
        return DISPLAY_NAMES[controller]
    base, bracket, options = controller.partition("[")
    if bracket and options.endswith("]") and base in DISPLAY_NAMES:
        return f"{DISPLAY_NAMES[base]} [{options[:-1].replace(',', ', ')}]"
    return controller


def _figure(*grid, figsize, **kwargs):
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(*grid, **kwargs)


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _band(ax, x, runs: np.ndarray, color, label: str, **style) -> None:
    """The median of ``runs`` (seeds x points) against ``x``, with its interquartile band."""
    q1, med, q3 = np.quantile(runs, [0.25, 0.5, 0.75], axis=0)
    ax.plot(x, med, color=color, label=label, **style)
    ax.fill_between(x, q1, q3, color=color, alpha=0.15)


#: Line styles that, with the ten default colours, keep up to 40 series apart in print and in grey.
_LINE_STYLES = ("-", "--", "-.", (0, (1, 1)))


def _series_styles(labels: list[str]) -> dict[str, dict]:
    """A distinct colour and line style per label, in the order given (the best first)."""
    return {label: {"color": f"C{i % 10}", "ls": _LINE_STYLES[i % len(_LINE_STYLES)]} for i, label in enumerate(labels)}


def convergence(histories: dict[str, np.ndarray], path: Path, floor: float, leaders: int = 4) -> None:
    """Median best-so-far cost vs evaluations per optimiser (left, log axis), and a zoom on the
    last half of the budget (right, linear axis) with the interquartile bands of the ``leaders``
    best optimisers by final median; the legend lists the optimisers best first."""
    order = sorted(histories, key=lambda k: (float(np.median(histories[k][:, -1])), k))
    styles = _series_styles(order)
    fig, (whole, zoom) = _figure(1, 2, figsize=(12.5, 5.2), width_ratios=(1, 1))
    budget = max(runs.shape[1] for runs in histories.values())
    start = budget // 2
    low, high = np.inf, -np.inf
    for rank, label in enumerate(order):
        runs = histories[label]
        x = np.arange(1, runs.shape[1] + 1)
        median = np.median(runs, axis=0)
        name = f"{display_name(label)} (n={runs.shape[0]}): {median[-1]:,.0f}"
        whole.plot(x, median, lw=1.4, label=name, **styles[label])
        zoom.plot(x[start:], median[start:], lw=1.8 if rank < leaders else 1.0, **styles[label])
        if rank < leaders:
            q1, q3 = np.quantile(runs[:, start:], [0.25, 0.75], axis=0)
            zoom.fill_between(x[start:], q1, q3, color=styles[label]["color"], alpha=0.09, lw=0)
            low, high = min(low, q1.min()), max(high, median[start:].max())
    whole.axhline(floor, color="k", ls=":", lw=1, label=f"physical floor (ITAE): {floor:,.0f}")
    for ax in (whole, zoom):
        ax.set_xlabel("objective evaluations")
    whole.set_yscale("log")
    whole.set_ylabel(f"best-so-far nominal {_COST_LABEL}", fontsize=8)
    whole.set_title("Median over seeds, every optimiser", fontsize=10)
    whole.legend(fontsize=7, title="median final cost, best first", title_fontsize=7)
    margin = 0.05 * (high - low)
    zoom.set_ylim(low - margin, high + margin)
    zoom.set_xlim(start, budget)
    zoom.set_title(f"Zoom on the last half: the {leaders} best medians with their interquartile bands", fontsize=10)
    zoom.ticklabel_format(axis="y", style="plain")
    zoom.yaxis.set_major_formatter("{x:,.0f}")
    _save(fig, path)


def runtime_ecdf(evaluations: np.ndarray, curves: dict[str, tuple[np.ndarray, int]], path: Path, paper_budget: int,
                 title: str) -> None:
    """Share of (run, target) pairs reached against evaluations (log axis), per optimiser."""
    fig, ax = _figure(figsize=(7.5, 4.5))
    for i, (label, (share, n)) in enumerate(sorted(curves.items())):
        ax.step(evaluations, share, where="post", color=f"C{i % 10}", lw=2 if label == "lmpso" else 1.2,
                ls="-" if i < 10 else "--", label=f"{display_name(label)} (n={n})")
    ax.axvline(paper_budget, color="k", ls=":", label=f"the paper's budget ({paper_budget})")
    ax.set_xscale("log")
    ax.set_ylim(0, 1)
    ax.set_xlabel("objective evaluations")
    ax.set_ylabel("share of (run, target) pairs reached")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, ncol=2)
    _save(fig, path)


def responses(schemes: dict[str, np.ndarray | dict], mode, path: Path, title: str,
              xlim: tuple[float, float] | None = None) -> None:
    """Temperature and heater of each scheme in ``mode`` (a mode name or a Scenario).

    A scheme is a gain set (simulated here) or a mapping mode -> {"y": ..., "u": ...} of a
    recorded response (an RL agent's, a model-based controller's). Without a load step: the
    transient (0-300 s) and the full-heat bound; with one: its onset marked, the response after
    300 s. ``xlim`` overrides the window.
    """
    scenario = as_scenario(mode)
    fig, (top, bottom) = _figure(2, 1, figsize=(7.5, 5.5), sharex=True, height_ratios=(2, 1))
    t = np.arange(scenario.n_samples) * scenario.sample_time_s
    r, band = scenario.setpoint_c, 0.02 * abs(scenario.step_c)
    for i, (label, scheme) in enumerate(schemes.items()):
        if isinstance(scheme, dict):
            if mode not in scheme:
                continue
            y, u = np.asarray(scheme[mode]["y"]), np.asarray(scheme[mode]["u"])
        else:
            traj = simulate(scheme, mode)
            y, u = traj.y, traj.u
        style = "-" if i < 10 else "--"
        top.plot(t, y, style, color=f"C{i % 10}", label=label, lw=1.3)
        bottom.plot(t, u, style, color=f"C{i % 10}", lw=0.9)
    if not scenario.has_disturbance:
        full = full_heat_response(mode)
        bound = np.minimum(full, r) if scenario.step_c > 0 else np.maximum(full, r)
        top.plot(t, bound, "k:", lw=1, label="fastest possible (full heat)")
        top.set_xlim(*(xlim or (0, 300)))  # the transient: every scheme is in the band well before 300 s
    else:
        onset = scenario.load_time_s
        share = -scenario.load_step * scenario.plant.gain / scenario.step_c
        for ax in (top, bottom):
            ax.axvline(onset, color="0.5", ls="--", lw=0.8)
        top.annotate(f"{100 * share:.0f} % load loss", (onset, r + 9), xytext=(6, 0),
                     textcoords="offset points", fontsize=8, color="0.3")
        if xlim is None:
            top.set_ylim(r - 12, r + 12)
        top.set_xlim(*(xlim or (300, 1000)))
    top.axhline(r, color="0.5", lw=0.8)
    top.axhspan(r - band, r + band, color="0.85", alpha=0.5, label="2 % band")
    top.set_ylabel("temperature rise y (degC)" if scenario.ambient_c == 0.0 else "temperature y (degC)")
    top.set_title(title, fontsize=9)
    top.legend(fontsize=7, loc="lower right")
    low, high = scenario.heater_limits
    heater_label = _HEATER_LABEL if (low, high) == (0.0, 200.0) else f"heater command u ({low:g}-{high:g})"
    bottom.set_ylabel(heater_label, fontsize=8)
    bottom.set_xlabel("time (s)")
    _save(fig, path)


def _box_legend(ax, extra: list | None = None, **kwargs) -> None:
    """A legend for matplotlib's default box plot (median line, mean marker, fliers) and ``extra`` handles."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color="C1", label="median (line), quartiles (box), 1.5 IQR (whiskers)"),
               Line2D([], [], color="C2", marker="^", ls="", label="mean"),
               Line2D([], [], color="k", marker="o", mfc="none", ls="", label="beyond the whiskers")]
    ax.legend(handles=handles + (extra or []), fontsize=7, **kwargs)


def test_cost_distributions(costs: dict[str, np.ndarray], order: list[str], path: Path,
                            names: dict[str, str] | None = None) -> None:
    """Box plots of each entry's test-set costs (its median run's 200 scenarios), best on top;
    ``names`` maps an entry to its display name (the entry itself where missing)."""
    order = [k for k in order if k in costs][::-1]
    names = names or {}
    fig, ax = _figure(figsize=(8.0, 0.28 * len(order) + 1.6))
    ax.boxplot([costs[k] for k in order], tick_labels=[names.get(k, k) for k in order], showmeans=True,
               orientation="horizontal")
    ax.set_xscale("log")
    ax.set_xlabel(f"test-set {_COST_LABEL}", fontsize=8)
    ax.tick_params(axis="y", labelsize=7)
    _box_legend(ax, loc="upper right")  # the top rows' boxes and fliers end below 2e6
    ax.set_title("Held-out test set (200 perturbed plants): each controller's median run", fontsize=10)
    _save(fig, path)


def cost_vs_ms(points: dict[str, tuple[np.ndarray, np.ndarray, str]], path: Path) -> None:
    """Nominal cost against the maximum sensitivity Ms, one marker per run."""
    fig, ax = _figure(figsize=(7.5, 4.6))
    for i, (label, (ms, cost, kind)) in enumerate(sorted(points.items())):
        marker = "o" if kind == OptimizerKind.name else "*"
        ax.scatter(ms, cost, s=14 if kind == OptimizerKind.name else 110, marker=marker, color=f"C{i % 10}",
                   label=display_name(label), alpha=0.75, edgecolors="k" if kind != OptimizerKind.name else "none",
                   linewidths=0.5, zorder=2)
    ax.axvspan(1.2, 2.0, color="0.9", label="usual design range of Ms", zorder=0)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("maximum sensitivity Ms (linearised at the set-point, nominal plant)")
    ax.set_ylabel(f"nominal {_COST_LABEL}", fontsize=8)
    ax.set_title("Robustness against performance: every run of the main experiment", fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    _save(fig, path)


def beta_sensitivity(costs: dict[str, np.ndarray], path: Path) -> None:
    """Final nominal cost of LMPSO for each Levy index, over seeds."""
    fig, ax = _figure(figsize=(5.5, 4))
    labels = list(costs)
    ax.boxplot([costs[k] for k in labels], tick_labels=labels, showmeans=True)
    ax.set_ylabel(f"final nominal {_COST_LABEL}", fontsize=8)
    ax.set_title("LMPSO (exact stable steps): the Levy index beta")
    _save(fig, path)


def final_costs(costs: dict[str, np.ndarray], path: Path, floor: float, baselines: dict[str, float] | None = None) -> None:
    """Box plot of the final cost of every optimiser over seeds; the baselines as reference lines."""
    from matplotlib.lines import Line2D

    order = sorted(costs, key=lambda k: np.median(costs[k]))
    fig, ax = _figure(figsize=(7.5, 4.6))
    ax.boxplot([costs[k] for k in order], tick_labels=[display_name(k) for k in order], showmeans=True)
    handles = [Line2D([], [], color="C1", label="median (line), quartiles (box), 1.5 IQR (whiskers)"),
               Line2D([], [], color="C2", marker="^", ls="", label="mean"),
               Line2D([], [], color="k", marker="o", mfc="none", ls="", label="run beyond the whiskers")]
    ax.axhline(floor, color="k", ls=":")
    handles.append(Line2D([], [], color="k", ls=":", label="physical floor (ITAE)"))
    for i, (name, cost) in enumerate(sorted((baselines or {}).items(), key=lambda kv: kv[1])[:3]):
        ax.axhline(cost, color=f"C{4 + i}", ls="--", lw=0.9)
        handles.append(Line2D([], [], color=f"C{4 + i}", ls="--", label=f"{display_name(name)} (baseline)"))
    ax.set_yscale("log")
    ax.set_ylabel(f"final nominal {_COST_LABEL}", fontsize=8)
    ax.set_title("Final cost after the budget, over seeds")
    ax.legend(handles=handles, fontsize=7, loc="upper left")
    ax.tick_params(axis="x", labelrotation=30)
    for label in ax.get_xticklabels():
        label.set_horizontalalignment("right")
    _save(fig, path)


def gain_landing(gains: dict[str, np.ndarray], lower: np.ndarray, upper: np.ndarray, names, path: Path) -> None:
    """Where each optimiser's tuned gains land: every run's 8 gains, normalised to the box [0, 1]."""
    fig, ax = _figure(figsize=(8, 4.2))
    width = 0.8 / max(1, len(gains))
    for i, (label, X) in enumerate(gains.items()):
        scaled = (np.asarray(X) - lower) / (upper - lower)
        offset = -0.4 + (i + 0.5) * width
        for j in range(scaled.shape[1]):
            ax.plot(np.full(scaled.shape[0], j + offset), scaled[:, j], ".", ms=3, color=f"C{i % 10}",
                    label=display_name(label) if j == 0 else None)
    ax.set_xticks(range(len(names)), names)
    ax.set_ylim(-0.03, 1.03)
    ax.set_ylabel("gain, as a fraction of its range in the box")
    ax.set_title("Where the tuned gains land (every run)")
    ax.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.08))
    _save(fig, path)


def critical_difference(ranks, significance, path: Path, title: str) -> None:
    """Critical-difference diagram: mean ranks, with a bar joining optimisers the Nemenyi test
    cannot tell apart at 5 % (``scikit_posthocs.critical_difference_diagram``), by display name."""
    import pandas as pd
    import scikit_posthocs

    ranks = pd.Series(ranks)
    ranks.index = [display_name(k) for k in ranks.index]
    significance = significance.rename(index=display_name, columns=display_name)
    fig, ax = _figure(figsize=(8.5, 2.9))
    scikit_posthocs.critical_difference_diagram(ranks, significance, ax=ax, label_fmt_left="{label} ({rank:.1f})",
                                                label_fmt_right="({rank:.1f}) {label}")
    ax.set_title(title)
    _save(fig, path)


def episodes_axis(optimisers: dict[str, list[np.ndarray]], agents: dict[str, tuple[np.ndarray, np.ndarray]], path: Path,
                  floor: float, rule: tuple[str, float] | None = None) -> None:
    """Optimisers and RL agents on one axis of episodes: median and IQR of each optimiser's
    best-so-far cost against evaluations (one list entry per track: the paper's budget, then the
    long one) and of each agent's deterministic nominal cost against training episodes.

    The episode axis is symmetric-logarithmic (linear below 1), so that the untrained policies
    (episode 0) keep their place; the optimisers' medians are drawn widest first, with a marker
    each, so that a curve that coincides with another still shows as its rim; the legend sits
    outside the axes.
    """
    fig, ax = _figure(figsize=(12, 5.6))
    markers = "sDv^"
    for i, (label, tracks) in enumerate(optimisers.items()):
        for j, runs in enumerate(tracks):
            start = 1 if j == 0 else tracks[j - 1].shape[1] + 1
            evals = np.arange(1, runs.shape[1] + 1)
            keep = evals >= start
            budget = f", {runs.shape[1]:,}-evaluation runs" if j else ""
            q1, med, q3 = np.quantile(runs[:, keep], [0.25, 0.5, 0.75], axis=0)
            marks = np.unique(np.geomspace(1, keep.sum(), 9).astype(int) - 1)
            ax.plot(evals[keep], med, color=f"C{i}", ls="-" if j == 0 else "--", lw=1.2 + 1.1 * (len(optimisers) - i - 1),
                    alpha=0.9, marker=markers[i % len(markers)], markevery=list(marks), ms=5, zorder=2 + i,
                    label=f"{display_name(label)}{budget} (n={runs.shape[0]})")
            ax.fill_between(evals[keep], q1, q3, color=f"C{i}", alpha=0.06, lw=0)
    for i, (label, (episodes, costs)) in enumerate(agents.items(), start=len(optimisers)):
        _band(ax, episodes, costs, f"C{i % 10}", f"{display_name(label)} (n={costs.shape[0]})", lw=1.4, marker="o",
              ms=4, zorder=10)
    ax.axhline(floor, color="k", ls=":", label="physical floor (ITAE)")
    if rule is not None:
        ax.axhline(rule[1], color="0.5", ls="-.", label=f"{display_name(rule[0])} (no episodes)")
    ax.set_xscale("symlog", linthresh=1, linscale=0.6)
    ax.set_xlim(-0.15, None)
    ax.set_yscale("log")
    ax.set_xlabel("episodes: objective evaluations (optimisers), training episodes (RL agents; 0 = untrained)")
    ax.set_ylabel(f"nominal {_COST_LABEL}", fontsize=8)
    ax.set_title("Optimisers and RL agents on one axis of episodes (median and IQR over seeds)", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    _save(fig, path)


def learning_curves(curves: dict[str, dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]], path: Path,
                    floor: float) -> None:
    """Per agent: each seed's deterministic nominal cost (lines) and training-episode median cost
    (dots) against training episodes. ``curves[agent][seed] = (episodes, cost, train_episodes, train_cost)``."""
    names = list(curves)
    cols = 3
    rows = -(-len(names) // cols)
    fig, axes = _figure(rows, cols, figsize=(4 * cols, 3.2 * rows), squeeze=False)
    for ax, name in zip(axes.ravel(), names, strict=False):
        for k, (seed, (episodes, cost, train_episodes, train_cost)) in enumerate(sorted(curves[name].items())):
            ax.plot(train_episodes, train_cost, ".", color=f"C{k}", ms=2, alpha=0.4)
            ax.plot(episodes, cost, "-o", color=f"C{k}", ms=3, lw=1, label=f"seed {seed}")
        ax.axhline(floor, color="k", ls=":")
        ax.set_yscale("log")
        ax.set_title(display_name(name), fontsize=9)
        ax.set_xlabel("training episodes", fontsize=8)
        ax.set_ylabel("nominal cost J", fontsize=8)
        ax.legend(fontsize=6)
    for ax in axes.ravel()[len(names):]:
        ax.set_visible(False)
    fig.suptitle("RL learning curves: deterministic policy (lines), training episodes' median (dots)", fontsize=10)
    _save(fig, path)


# Each figure is drawn only when its PNG is not already what these inputs make (``figure_cache``):
# a rerun served by the run store then skips the drawing.
(convergence, runtime_ecdf, responses, test_cost_distributions, cost_vs_ms, beta_sensitivity, final_costs, gain_landing,
 critical_difference, episodes_axis, learning_curves) = map(cached, (
    convergence, runtime_ecdf, responses, test_cost_distributions, cost_vs_ms, beta_sensitivity, final_costs,
    gain_landing, critical_difference, episodes_axis, learning_curves))
