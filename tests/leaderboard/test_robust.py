"""The robust objective: the mean cost over the training scenarios, in a run and in tune."""

import numpy as np
import pytest

from leaderboard import kinds
from leaderboard.cli import main


def test_robust_objective_is_the_mean_over_the_training_scenarios():
    from leaderboard import robust
    from thermal_env import DEFAULT_GAINS, evaluate

    X = np.stack([DEFAULT_GAINS.to_array(), np.array([2.0, 0.02, 20.0, 0.1, 5.0, 1.0, 0.01, 10.0])])
    values = kinds.objective_function("robust")(X)
    for row, value in zip(X, values, strict=True):
        expected = np.mean([evaluate(row, scenario)["cost"] for scenario in robust.training_set()])
        assert value == pytest.approx(expected, rel=1e-12)
        assert robust.gain_set_scores(row)["train_mean"] == pytest.approx(value, rel=1e-12)


def test_tune_with_the_robust_objective(capsys):
    import json

    from leaderboard import robust
    from thermal_env import evaluate

    assert main(["tune", "--optimizer", "random", "--objective", "robust", "--budget", "20", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    gains = list(out["gains"].values())
    mean = np.mean([evaluate(gains, scenario)["cost"] for scenario in robust.training_set()])
    assert out["objective"] == "robust" and out["fun"] == pytest.approx(mean, rel=1e-12)


def test_robust_scores_in_lanes_are_those_of_one_episode_per_scenario():
    """gain_set_scores runs the 216 episodes side by side (thermal_env.scenario_lanes): every
    score, and each of the 200 test costs, is the number of one evaluate_batch call per scenario."""
    from leaderboard import robust
    from thermal_env import evaluate_batch

    gains = np.array([2.0, 0.02, 20.0, 0.1, 5.0, 1.0, 0.01, 10.0])
    expected = robust.scores(lambda s: float(evaluate_batch(gains[None, :], s, workers=1)["cost"][0]))
    assert robust.gain_set_scores(gains) == expected
