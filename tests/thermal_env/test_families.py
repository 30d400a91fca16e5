"""Scenario families: deterministic, distinct across seeds, inside their ranges, and simulated exactly."""

import numpy as np
import pytest

from leaderboard import robust
from thermal_env import NOMINAL_PLANT, scenario_family, simulate
from thermal_env.families import GENERALISATION_RATIOS, PERTURBATION
from thermal_env.spec import N_SAMPLES, SAMPLE_TIME_S, SETPOINT_C, U_MAX

GAINS = [1.33, 0.0111, 5.0, 0.03, 3.0, 0.5, 0.004, 5.0]


@pytest.mark.parametrize("name", ["perturbed", "generalisation"])
def test_families_are_deterministic_distinct_across_seeds_and_prefix_stable(name):
    assert scenario_family(name, 12, 3) == scenario_family(name, 12, 3)
    assert scenario_family(name, 5, 3) == scenario_family(name, 12, 3)[:5]
    plants = {s.plant for s in scenario_family(name, 12, 3)}
    assert len(plants) == 12 and plants.isdisjoint({s.plant for s in scenario_family(name, 12, 4)})


def test_perturbed_scenarios_stay_in_their_ranges():
    for s in scenario_family("perturbed", 300, 0):
        p = s.plant
        assert PERTURBATION["gain"][0] <= p.gain / NOMINAL_PLANT.gain <= PERTURBATION["gain"][1]
        assert PERTURBATION["time_constant"][0] <= p.time_constant_s / NOMINAL_PLANT.time_constant_s <= 1.25
        assert PERTURBATION["dead_time"][0] <= p.dead_time_s / NOMINAL_PLANT.dead_time_s <= PERTURBATION["dead_time"][1]
        assert -0.30 * SETPOINT_C / p.gain <= s.load_step <= 0.0 and 300.0 <= s.load_time_s <= 600.0
    assert any(s.plant.fractional_delay_s > 0 for s in scenario_family("perturbed", 10, 0))


def test_generalisation_covers_the_ratios_with_the_benchmarks_heater_authority():
    family = scenario_family("generalisation", 12, 0)
    ratios = [s.plant.dead_time_s / s.plant.time_constant_s for s in family]
    np.testing.assert_allclose(ratios, list(GENERALISATION_RATIOS) * 2, rtol=1e-12)
    for s in family:
        assert s.plant.gain * U_MAX == pytest.approx(3 * SETPOINT_C) and not s.has_disturbance
        assert 100.0 <= s.plant.time_constant_s + s.plant.dead_time_s <= 200.0


def closed_form(scenario, v: np.ndarray, samples: np.ndarray) -> np.ndarray:
    """y(t_k) of the continuous plant driven by v held over each 0.1 s, delayed by tau: a sum of
    first-order step responses, one per input piece (no recursion, no discretisation)."""
    p = scenario.plant
    t = samples[:, None] * SAMPLE_TIME_S
    starts = np.arange(v.size)[None, :] * SAMPLE_TIME_S + p.dead_time_s

    def rise(s):
        return np.where(s > 0, 1.0 - np.exp(-np.maximum(s, 0.0) / p.time_constant_s), 0.0)

    return (p.gain * v[None, :] * (rise(t - starts) - rise(t - starts - SAMPLE_TIME_S))).sum(axis=1)


@pytest.mark.parametrize("name, index", [("perturbed", 0), ("perturbed", 1), ("perturbed", 7), ("generalisation", 0),
                                         ("generalisation", 5)])
def test_every_family_member_agrees_with_the_closed_form_response(name, index):
    scenario = scenario_family(name, 8, 11)[index]
    trajectory = simulate(GAINS, scenario)
    v = trajectory.u.copy()
    v[scenario.load_sample:] += scenario.load_step
    samples = np.linspace(0, N_SAMPLES - 1, 250).astype(int)
    np.testing.assert_allclose(trajectory.y[samples], closed_form(scenario, v, samples), rtol=1e-8, atol=1e-8)


def test_the_robust_track_sets_are_disjoint_and_sized():
    train, test = robust.training_set(), robust.test_set()
    assert len(train) == 16 and len(test) == 200
    assert {s.plant for s in train}.isdisjoint({s.plant for s in test})
    assert robust.cvar(np.arange(10.0)) == pytest.approx(8.5)  # the worst fifth of 0..9: 9 and 8


@pytest.mark.parametrize("kwargs, message", [
    ({"name": "wide", "n": 3, "seed": 0}, "name must be one of"),
    ({"name": "perturbed", "n": 0, "seed": 0}, "n must be an integer >= 1"),
    ({"name": "perturbed", "n": 3, "seed": -1}, "seed must be an integer >= 0"),
])
def test_bad_arguments_name_the_parameter(kwargs, message):
    with pytest.raises(ValueError, match=message):
        scenario_family(**kwargs)
