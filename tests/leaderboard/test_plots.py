"""The static figures: one naming for the PNGs and the page, and the mended figures draw from any data."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from leaderboard import plots
from leaderboard.html_report import label_name


@pytest.mark.parametrize(("label", "shown"), [
    ("ipso", "IPSO"), ("pso", "PSO (paper's settings)"), ("ppo_heater@600", "PPO heater, 600 episodes"),
    ("lmpso[elite=0.05]", "LMPSO [elite=0.05]"), ("lmpso[beta=1.5,x=2]", "LMPSO [beta=1.5, x=2]"),
    ("my_optimizer", "my_optimizer"), ("unknown[a=1]", "unknown[a=1]"),
])
def test_figures_and_page_share_one_naming(label: str, shown: str) -> None:
    assert plots.display_name(label) == shown
    assert label_name(label) == shown


def _histories(rng: np.random.Generator, labels: list[str], seeds: int, budget: int) -> dict[str, np.ndarray]:
    return {label: np.minimum.accumulate(2e5 + 1e6 * rng.random((seeds, budget)), axis=1) for label in labels}


def test_convergence_writes_both_panels(tmp_path) -> None:
    rng = np.random.default_rng(3)
    path = tmp_path / "convergence.png"
    plots.convergence(_histories(rng, ["ipso", "pso", "lmpso"], 5, 60), path, floor=1.5e5, leaders=2)
    assert path.stat().st_size > 10_000


def test_episodes_axis_keeps_the_untrained_policy(tmp_path) -> None:
    rng = np.random.default_rng(4)
    tracks = {name: [h] for name, h in _histories(rng, ["pso", "ipso"], 4, 50).items()}
    agents = {"ppo_heater": (np.array([0.0, 10.0, 40.0]), 1e6 * (1 + rng.random((3, 3))))}
    path = tmp_path / "episodes.png"
    plots.episodes_axis(tracks, agents, path, floor=1.5e5, rule=("simc", 2.6e5))
    assert path.stat().st_size > 10_000


def test_critical_difference_and_test_costs_take_code_names(tmp_path) -> None:
    labels = ["ipso", "lmpso", "random"]
    ranks = pd.Series([1.2, 1.9, 2.9], index=labels)
    significance = pd.DataFrame([[1, 0.5, 0.01], [0.5, 1, 0.02], [0.01, 0.02, 1]], index=labels, columns=labels)
    plots.critical_difference(ranks, significance, tmp_path / "cd.png", "title")
    rng = np.random.default_rng(5)
    costs = {"ipso (robust-tuned)": 1e5 * (1 + rng.random(20)), "simc": 2e5 * (1 + rng.random(20))}
    plots.test_cost_distributions(costs, list(costs), tmp_path / "box.png", {"ipso (robust-tuned)": "IPSO (robust)"})
    assert (tmp_path / "cd.png").stat().st_size > 5_000 and (tmp_path / "box.png").stat().st_size > 5_000
