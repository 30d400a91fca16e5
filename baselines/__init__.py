"""Controllers that no optimiser found: classical tuning rules, the empirical fuzzy PID, model-based references, RL.

``baselines.available()`` lists the gain-set baselines; ``baselines.get(name)`` returns the
GainSet. The RL agents live in :mod:`baselines.rl` (extra ``rl``), their envs in :mod:`baselines.zoo`.
"""

from __future__ import annotations

from collections.abc import Callable

from thermal_env import GainSet

from .empirical_fuzzy import empirical_fuzzy
from .tuning_rules import amigo, cohen_coon, itae_setpoint, simc, ziegler_nichols

__all__ = ["available", "get", "rule"]

_BASELINES: dict[str, Callable[[], GainSet]] = {
    "ziegler_nichols": ziegler_nichols,
    "cohen_coon": cohen_coon,
    "simc": simc,
    "amigo": amigo,
    "itae_setpoint": itae_setpoint,
    "empirical_fuzzy": empirical_fuzzy,
}


def available() -> list[str]:
    """Names of the gain-set baselines."""
    return list(_BASELINES)


def rule(name: str) -> Callable[[], GainSet]:
    """The function that computes the baseline ``name``'s gain set (its module is the rule's code)."""
    if name not in _BASELINES:
        raise ValueError(f"unknown baseline {name!r}; available: {available()}")
    return _BASELINES[name]


def get(name: str) -> GainSet:
    """The gain set of the baseline ``name`` (tuned on the nominal plant)."""
    return rule(name)()
