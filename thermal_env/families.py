"""Families of scenarios: many plants drawn by rule, for robust tuning and held-out testing.

``scenario_family(name, n, seed)`` returns ``n`` :class:`~thermal_env.Scenario` objects, the
same for the same arguments on any machine (numpy's ``default_rng(seed)``; the draws are made
in a fixed order, one scenario after the other, so the first m of a family of n are the family
of m). The families (``docs/benchmark.md`` defines every distribution):

* ``perturbed``: the nominal plant with K and T each scaled by U(0.75, 1.25) and the dead time by
  U(0.70, 1.30) (fractional dead times allowed: they are discretised exactly), and a load loss
  of U(0, 30) % of the drawn plant's steady heater demand (r / K) at a time drawn from
  U(300, 600) s.
* ``generalisation``: an Astrom-Hagglund-style batch of FOPDT processes with the normalised
  dead time tau / T in :data:`GENERALISATION_RATIOS` (0.1 to 2, cycled: scenario i has ratio
  i mod 6), K = 1.5 so that K u_max = 3 r as in the benchmark, and T + tau drawn from
  U(100, 200) s; no load step.

Measurement noise is not part of a scenario: pass ``noise_std_c`` to the env or to
``evaluate_policy`` (the robust track of the leaderboard is noise-free, see
``docs/benchmark.md``).
"""

from __future__ import annotations

import numpy as np

from .scenario import NOMINAL_PLANT, PlantParams, Scenario
from .spec import SETPOINT_C

__all__ = ["scenario_family", "FAMILIES", "GENERALISATION_RATIOS", "PERTURBATION"]

#: The ranges of the ``perturbed`` family: multipliers of the nominal K, T and tau; the load loss
#: as a fraction of the steady heater demand; its time in seconds.
PERTURBATION = {"gain": (0.75, 1.25), "time_constant": (0.75, 1.25), "dead_time": (0.70, 1.30),
                "load_fraction": (0.0, 0.30), "load_time_s": (300.0, 600.0)}

#: The normalised dead times tau / T of the ``generalisation`` family.
GENERALISATION_RATIOS = (0.1, 0.25, 0.5, 1.0, 1.5, 2.0)

#: T + tau of the ``generalisation`` family, seconds.
_APPARENT_TIME_S = (100.0, 200.0)


def _perturbed(rng: np.random.Generator, i: int) -> Scenario:
    p = PERTURBATION
    k, t, tau, fraction, when = (rng.uniform(*p[key]) for key in ("gain", "time_constant", "dead_time",
                                                                  "load_fraction", "load_time_s"))
    plant = PlantParams(NOMINAL_PLANT.gain * k, NOMINAL_PLANT.time_constant_s * t, NOMINAL_PLANT.dead_time_s * tau)
    load = -fraction * SETPOINT_C / plant.gain
    return Scenario(plant, load_step=load, load_time_s=when,
                    name=f"perturbed {i}: K={plant.gain:.3f}, T={plant.time_constant_s:.1f} s, "
                         f"tau={plant.dead_time_s:.2f} s, load {100 * fraction:.1f} % at {when:.0f} s")


def _generalisation(rng: np.random.Generator, i: int) -> Scenario:
    ratio = GENERALISATION_RATIOS[i % len(GENERALISATION_RATIOS)]
    apparent = rng.uniform(*_APPARENT_TIME_S)
    plant = PlantParams(NOMINAL_PLANT.gain, apparent / (1.0 + ratio), apparent * ratio / (1.0 + ratio))
    return Scenario(plant, name=f"generalisation {i}: tau/T={ratio:g}, T={plant.time_constant_s:.1f} s, "
                                f"tau={plant.dead_time_s:.1f} s")


#: The families by name.
FAMILIES = {"perturbed": _perturbed, "generalisation": _generalisation}


def scenario_family(name: str, n: int, seed: int) -> list[Scenario]:
    """``n`` scenarios of the family ``name``, deterministic in ``seed``.

    Parameters
    ----------
    name : {"perturbed", "generalisation"}
    n : int
        How many scenarios, >= 1.
    seed : int
        The seed of ``numpy.random.default_rng``, >= 0.

    Examples
    --------
    >>> from thermal_env import evaluate_batch, scenario_family, DEFAULT_GAINS
    >>> train = scenario_family("perturbed", 16, seed=0)
    >>> costs = [evaluate_batch([DEFAULT_GAINS.to_array()], s)["cost"][0] for s in train]
    """
    if name not in FAMILIES:
        raise ValueError(f"name must be one of {tuple(FAMILIES)}, got {name!r}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    rng = np.random.default_rng(seed)
    return [FAMILIES[name](rng, i) for i in range(n)]
