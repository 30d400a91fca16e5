"""thermal_env: the ThermalFOPDT-v0 benchmark (see docs/benchmark.md)."""

import gymnasium as _gym

from .controller import FuzzyPIDController
from .env import REWARD_SCALE, ThermalFOPDTEnv
from .env_config import EnvConfig
from .evaluate import METRIC_NAMES, Trajectory, evaluate, evaluate_batch, metric_names, simulate
from .families import scenario_family
from .floors import physical_floor
from .fuzzy import fuzzy_infer
from .gains import DEFAULT_GAINS, GAIN_NAMES, GainSet
from .identify import Identification, identify_fopdt
from .loop import ClosedLoop
from .policy import FuzzyPIDPolicy
from .process_file import dump_scenario, load_scenario
from .rollout import evaluate_policy, evaluate_policy_many, simulate_policy
from .scenario import COMPOSITE_PLANT, NOMINAL_PLANT, SCENARIOS, Drift, PlantParams, Scenario, as_scenario
from .spec import MODES, VERSION

__version__ = "0.1.0"

if VERSION not in _gym.registry:
    # No TimeLimit: the env truncates at its horizon, and its spec's max_episode_steps follows the control interval.
    _gym.register(id=VERSION, entry_point="thermal_env.env:ThermalFOPDTEnv",
                  vector_entry_point="thermal_env.vector:ThermalFOPDTVectorEnv")

__all__ = [
    "COMPOSITE_PLANT",
    "ClosedLoop",
    "DEFAULT_GAINS",
    "Drift",
    "EnvConfig",
    "FuzzyPIDController",
    "FuzzyPIDPolicy",
    "GAIN_NAMES",
    "GainSet",
    "Identification",
    "METRIC_NAMES",
    "MODES",
    "NOMINAL_PLANT",
    "PlantParams",
    "REWARD_SCALE",
    "SCENARIOS",
    "Scenario",
    "ThermalFOPDTEnv",
    "Trajectory",
    "VERSION",
    "as_scenario",
    "dump_scenario",
    "evaluate",
    "evaluate_batch",
    "evaluate_policy",
    "evaluate_policy_many",
    "fuzzy_infer",
    "identify_fopdt",
    "load_scenario",
    "metric_names",
    "physical_floor",
    "scenario_family",
    "simulate",
    "simulate_policy",
]
