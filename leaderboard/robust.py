"""The robust track: a training set of plants to tune on, a held-out test set to score on.

* **Training set**: ``scenario_family("perturbed", 16, seed=TRAIN_SEED)``; the ``robust``
  objective is the mean cost over it.
* **Test set**: ``scenario_family("perturbed", 200, seed=TEST_SEED)``, drawn with another seed,
  never seen in tuning. Every controller with a gain set or a model-based policy is scored on it:
  the mean cost, the CVaR at 20 % (the mean of the worst fifth, 40 scenarios), the worst cost,
  and the generalisation gap (test mean minus training mean).

Both sets are noise-free (``docs/benchmark.md``).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from thermal_env import Scenario, scenario_family
from thermal_env.scenario_lanes import scenario_costs

__all__ = ["TRAIN_SEED", "TEST_SEED", "TRAIN_SIZE", "TEST_SIZE", "CVAR_FRACTION", "training_set", "test_set",
           "cvar", "scores", "gain_set_scores"]

TRAIN_SEED, TRAIN_SIZE = 1000, 16
TEST_SEED, TEST_SIZE = 2000, 200
#: The share of worst test scenarios that the CVaR averages.
CVAR_FRACTION = 0.20


@functools.cache
def training_set() -> tuple[Scenario, ...]:
    """The 16 scenarios the ``robust`` objective averages over."""
    return tuple(scenario_family("perturbed", TRAIN_SIZE, TRAIN_SEED))


@functools.cache
def test_set() -> tuple[Scenario, ...]:
    """The 200 held-out scenarios."""
    return tuple(scenario_family("perturbed", TEST_SIZE, TEST_SEED))


def cvar(costs, fraction: float = CVAR_FRACTION) -> float:
    """The mean of the worst ``fraction`` of ``costs`` (at least one of them)."""
    costs = np.sort(np.asarray(costs, dtype=float))[::-1]
    return float(costs[: max(1, int(round(fraction * costs.size)))].mean())


def scores(cost: Callable[[Scenario], float]) -> dict:
    """The robust-track scores of a controller whose cost on a scenario is ``cost(scenario)``."""
    return batch_scores(lambda scenarios: [cost(s) for s in scenarios])


def batch_scores(costs: Callable[[tuple[Scenario, ...]], list[float]]) -> dict:
    """:func:`scores` of a controller whose costs on many scenarios come from one call (an RL
    agent's episodes in lockstep, ``thermal_env.evaluate_policy_many``)."""
    train = np.asarray(costs(training_set()), dtype=float)
    test = np.asarray(costs(test_set()), dtype=float)
    return {"train_mean": float(train.mean()), "test_mean": float(test.mean()), "test_cvar20": cvar(test),
            "test_worst": float(test.max()), "generalisation_gap": float(test.mean() - train.mean()),
            "test_costs": test.tolist()}


def gain_set_scores(gains: np.ndarray) -> dict:
    """:func:`scores` of a fuzzy PID gain set, on one core: its episodes on the scenarios side by
    side (``thermal_env.scenario_lanes``, the bits of one ``evaluate_batch`` call per scenario)."""
    X = np.asarray(gains, dtype=float)[None, :]
    return batch_scores(lambda scenarios: scenario_costs(X, scenarios, workers=1)[0].tolist())
