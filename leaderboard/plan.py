"""Which runs a leaderboard consists of."""

from __future__ import annotations

import optimizers
from baselines import available as baseline_names

from .runner import OBJECTIVES, RunSpec

__all__ = ["build_specs", "BETAS", "SENSITIVITY_BETAS", "beta_label", "is_beta_variant"]

#: The Levy indices of the paper's sensitivity figure. Each runs LMPSO with exact stable steps
#: (``steps="stable"``): Mantegna's generator, LMPSO's default, gives no step at all at beta = 2.
SENSITIVITY_BETAS = (1.0, 1.5, 2.0)
#: The indices that need runs of their own (all three: the main LMPSO uses Mantegna's steps).
BETAS = SENSITIVITY_BETAS


def beta_label(beta: float) -> str:
    """The controller label of the sensitivity run of LMPSO with Levy index ``beta``."""
    return f"lmpso[stable,beta={beta}]"


def is_beta_variant(label: str) -> bool:
    """Whether ``label`` names a run of the beta sensitivity, not of the main experiment."""
    return label.startswith("lmpso[")


def build_specs(*, seeds: list[int], budget: int = 600, objective: str = "nominal", optimizer_names: list[str] | None = None,
                include_baselines: bool = True, include_ppo: bool = True, ppo_timesteps: int | None = None,
                include_beta: bool = True) -> list[RunSpec]:
    """Every optimiser over ``seeds``, the LMPSO beta variants, the baselines and the PPO agents."""
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {tuple(OBJECTIVES)}, got {objective!r}")
    names = optimizer_names or optimizers.available()
    unknown = [n for n in names if n not in optimizers.available()]
    if unknown:
        raise ValueError(f"unknown optimisers {unknown}; available: {optimizers.available()}")
    specs = [RunSpec("optimizer", name, name, seed, budget, objective) for name in names for seed in seeds]
    if include_beta and "lmpso" in names:
        specs += [RunSpec("optimizer", "lmpso", beta_label(beta), seed, budget, objective,
                          (("beta", beta), ("steps", "stable")))
                  for beta in BETAS for seed in seeds]
    if include_baselines:
        specs += [RunSpec("baseline", name, name) for name in baseline_names()]
    if include_ppo:
        from baselines.ppo import default_config

        for action_type in ("gains", "heater"):
            steps = ppo_timesteps or default_config(action_type).total_timesteps
            specs.append(RunSpec("ppo", action_type, f"ppo_{action_type}", 0, steps))
    return specs
