"""thermal_env: the ThermalFOPDT-v0 benchmark (see docs/benchmark.md)."""

import gymnasium as _gym

from .env import REWARD_SCALE, ThermalFOPDTEnv
from .evaluate import METRIC_NAMES, Trajectory, evaluate, evaluate_batch, metric_names, simulate
from .floors import physical_floor
from .fuzzy import fuzzy_infer
from .gains import DEFAULT_GAINS, GAIN_NAMES, GainSet
from .policy import FuzzyPIDPolicy
from .spec import MODES, N_SAMPLES, VERSION

__version__ = "0.1.0"

if VERSION not in _gym.registry:
    _gym.register(id=VERSION, entry_point="thermal_env.env:ThermalFOPDTEnv", max_episode_steps=N_SAMPLES)

__all__ = [
    "DEFAULT_GAINS",
    "FuzzyPIDPolicy",
    "GAIN_NAMES",
    "GainSet",
    "METRIC_NAMES",
    "REWARD_SCALE",
    "MODES",
    "ThermalFOPDTEnv",
    "Trajectory",
    "VERSION",
    "evaluate",
    "evaluate_batch",
    "fuzzy_infer",
    "metric_names",
    "physical_floor",
    "simulate",
]
