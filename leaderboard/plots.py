"""The leaderboard's figures: convergence, responses, beta sensitivity, final costs.

Figures are plain ``matplotlib.figure.Figure`` objects saved to PNG: no pyplot state and no
backend chosen at import, so importing this module changes nothing for the caller.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from thermal_env import simulate
from thermal_env.floors import full_heat_response
from thermal_env.spec import DISTURBANCE_TIME_S, SETPOINT_C

__all__ = ["convergence", "responses", "beta_sensitivity", "final_costs", "critical_difference"]


def _figure(*grid, figsize, **kwargs):
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(*grid, **kwargs)


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def convergence(histories: dict[str, np.ndarray], path: Path, floor: float) -> None:
    """Median best-so-far cost vs evaluations, with the interquartile band, per optimiser."""
    fig, ax = _figure(figsize=(7.5, 4.5))
    for i, (label, runs) in enumerate(sorted(histories.items())):
        evals = np.arange(1, runs.shape[1] + 1)
        q1, med, q3 = np.quantile(runs, [0.25, 0.5, 0.75], axis=0)
        ax.plot(evals, med, color=f"C{i}", label=f"{label} (n={runs.shape[0]})", lw=2 if label == "lmpso" else 1.2)
        ax.fill_between(evals, q1, q3, color=f"C{i}", alpha=0.15)
    ax.axhline(floor, color="k", ls=":", label="physical floor (ITAE)")
    ax.set_yscale("log")
    ax.set_xlabel("objective evaluations")
    ax.set_ylabel("best-so-far cost J (nominal)")
    ax.set_title("Convergence: median and interquartile range over seeds")
    ax.legend(fontsize=8, ncol=2)
    _save(fig, path)


def responses(schemes: dict[str, np.ndarray], mode: str, path: Path, title: str) -> None:
    """Temperature and heater of each scheme's gain set in ``mode``; the full-heat bound dotted."""
    fig, (top, bottom) = _figure(2, 1, figsize=(7.5, 5.5), sharex=True, height_ratios=(2, 1))
    for i, (label, gains) in enumerate(schemes.items()):
        traj = simulate(gains, mode)
        top.plot(traj.t, traj.y, color=f"C{i}", label=label, lw=1.3)
        bottom.plot(traj.t, traj.u, color=f"C{i}", lw=0.9)
    if mode != "disturbance":
        full = full_heat_response(mode)
        top.plot(traj.t, np.minimum(full, SETPOINT_C), "k:", lw=1, label="fastest possible (full heat)")
    else:
        top.axvline(DISTURBANCE_TIME_S, color="0.5", ls="--", lw=0.8)
        top.set_ylim(SETPOINT_C - 12, SETPOINT_C + 12)
        top.set_xlim(300, 1000)
    top.axhline(SETPOINT_C, color="0.5", lw=0.8)
    top.axhspan(0.98 * SETPOINT_C, 1.02 * SETPOINT_C, color="0.85", alpha=0.5, label="2 % band")
    top.set_ylabel("temperature rise y (degC)")
    top.set_title(title)
    top.legend(fontsize=8, loc="lower right")
    bottom.set_ylabel("heater u")
    bottom.set_xlabel("time (s)")
    _save(fig, path)


def beta_sensitivity(costs: dict[str, np.ndarray], path: Path) -> None:
    """Final nominal cost of LMPSO for each Levy index, over seeds."""
    fig, ax = _figure(figsize=(5.5, 4))
    labels = list(costs)
    ax.boxplot([costs[k] for k in labels], tick_labels=labels, showmeans=True)
    ax.set_ylabel("final cost J (nominal)")
    ax.set_title("LMPSO: sensitivity to the Levy index beta")
    _save(fig, path)


def final_costs(costs: dict[str, np.ndarray], path: Path, floor: float) -> None:
    """Box plot of the final cost of every optimiser over seeds."""
    order = sorted(costs, key=lambda k: np.median(costs[k]))
    fig, ax = _figure(figsize=(7.5, 4.2))
    ax.boxplot([costs[k] for k in order], tick_labels=order, showmeans=True)
    ax.axhline(floor, color="k", ls=":", label="physical floor (ITAE)")
    ax.set_yscale("log")
    ax.set_ylabel("final cost J (nominal)")
    ax.set_title("Final cost after the budget, over seeds")
    ax.legend(fontsize=8)
    ax.tick_params(axis="x", labelrotation=30)
    for label in ax.get_xticklabels():
        label.set_horizontalalignment("right")
    _save(fig, path)


def critical_difference(ranks, significance, path: Path, title: str) -> None:
    """Critical-difference diagram: mean ranks, with a bar joining optimisers the Nemenyi test
    cannot tell apart at 5 % (``scikit_posthocs.critical_difference_diagram``)."""
    import scikit_posthocs

    fig, ax = _figure(figsize=(7.5, 2.8))
    scikit_posthocs.critical_difference_diagram(ranks, significance, ax=ax)
    ax.set_title(title)
    _save(fig, path)
