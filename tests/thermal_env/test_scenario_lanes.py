"""Gain sets over many scenarios in lanes: the bits of one scenario at a time."""

import numpy as np
import pytest

from thermal_env import DEFAULT_GAINS, PlantParams, Scenario, evaluate_batch, scenario_family
from thermal_env.gains import GainSet
from thermal_env.loop import batch_metrics
from thermal_env.scenario_lanes import scenario_costs, scenario_metrics


def _gain_sets(n: int) -> np.ndarray:
    low, high = np.asarray(GainSet.bounds(), dtype=float)
    rng = np.random.default_rng(7)
    return np.vstack([DEFAULT_GAINS.to_array(), low + (high - low) * rng.random((n - 1, 8))])


def _one_at_a_time(gains: np.ndarray, scenarios) -> np.ndarray:
    return np.stack([batch_metrics(gains, scenario) for scenario in scenarios], axis=1)


# the four modes (no load step, a load step, another plant, drifting coefficients), a dead time of
# whole samples, of zero and of a fraction of a sample, plants of their own with load steps
_SCENARIOS = (
    "nominal", "disturbance", "composite", "drift",
    Scenario(PlantParams(gain=1.5, time_constant_s=120.0, dead_time_s=0.0)),
    Scenario(PlantParams(gain=1.2, time_constant_s=90.0, dead_time_s=30.05), load_step=-5.0, load_time_s=300.0),
    *scenario_family("perturbed", 5, seed=3),
)


@pytest.mark.parametrize("n_gain_sets", [1, 2, 3])
def test_lanes_give_the_bits_of_one_scenario_at_a_time(n_gain_sets):
    # 11, 22 and 33 episodes: groups of 16, 8 and 4 lanes and single episodes
    gains = _gain_sets(n_gain_sets)
    got = scenario_metrics(gains, _SCENARIOS, workers=1)
    assert got.shape == (n_gain_sets, len(_SCENARIOS), 10)
    np.testing.assert_array_equal(got, _one_at_a_time(gains, _SCENARIOS))


def test_workers_share_the_episodes_with_the_same_bits():
    gains = _gain_sets(3)
    np.testing.assert_array_equal(scenario_metrics(gains, _SCENARIOS, workers=2),
                                  scenario_metrics(gains, _SCENARIOS, workers=1))


def test_other_set_ups_run_through_the_general_loop():
    warm = Scenario(PlantParams(gain=1.5, time_constant_s=120.0, dead_time_s=30.0), setpoint_c=60.0, ambient_c=20.0)
    short = Scenario(PlantParams(gain=1.5, time_constant_s=120.0, dead_time_s=30.0), horizon_s=500.0)
    scenarios = ("nominal", warm, short, "disturbance")
    gains = _gain_sets(2)
    np.testing.assert_array_equal(scenario_metrics(gains, scenarios), _one_at_a_time(gains, scenarios))


def test_costs_are_evaluate_batch_costs():
    gains = _gain_sets(2)
    costs = scenario_costs(gains, _SCENARIOS)
    for j, scenario in enumerate(_SCENARIOS):
        np.testing.assert_array_equal(costs[:, j], evaluate_batch(gains, scenario, workers=1)["cost"])


def test_bad_input_is_a_value_error():
    with pytest.raises(ValueError, match="scenarios"):
        scenario_metrics(DEFAULT_GAINS.to_array(), [])
    with pytest.raises(ValueError, match="workers"):
        scenario_metrics(DEFAULT_GAINS.to_array(), ["nominal"], workers=0)
    with pytest.raises(ValueError, match="mode"):
        scenario_metrics(DEFAULT_GAINS.to_array(), ["nowhere"])
