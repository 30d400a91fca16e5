"""The references' robust-track episodes in lockstep: the bits of one episode at a time."""

import pytest

from thermal_env import scenario_family
from thermal_env.rollout import evaluate_policy


@pytest.mark.parametrize("name", ["smith_predictor", "mpc"])
def test_lockstep_costs_are_those_of_one_episode_per_scenario(name):
    from baselines import model_based
    from leaderboard.kinds.reference import _lockstep_costs

    scenarios = ["disturbance", *scenario_family("perturbed", 3, seed=2000)]
    expected = []
    for scenario in scenarios:
        policy, interval = model_based.reference_policy(name)
        expected.append(evaluate_policy(policy, scenario, action_type="heater", control_interval_s=interval)["cost"])
    assert _lockstep_costs(name, scenarios) == expected
