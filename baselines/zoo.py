"""The RL agents' environments, registered as Gymnasium ids, so that RL Baselines3 Zoo trains them.

Each id is ``ThermalFOPDT-v0`` with the agent interface of one agent, a
:class:`thermal_env.EnvConfig` (action type, the Markov observation, the 1 s control interval
and, for the gains agents, the base gains and their authority), registered as its keyword
arguments (``EnvConfig.as_kwargs()``). ``hyperparams/ppo.yml`` and ``hyperparams/sac.yml`` are
keyed by these ids, in RL Zoo's format, so::

    python -m rl_zoo3.train --algo ppo --env ThermalFOPDTHeater-v0 --gym-packages baselines.zoo \\
        --conf-file hyperparams/ppo.yml

trains the PPO heater agent with the committed hyperparameters on SB3's ``DummyVecEnv`` of single
envs; ``python -m baselines.zoo_train`` with the same arguments runs the zoo's train on the native
vector env (:mod:`baselines.zoo_train`, ``benchmarks/bench_zoo_train.py`` measures both), and
``thermal-bench train-rl`` trains the committed agents on it.

The gains agents (``docs/baselines.md``):

* ``residual``: a residual on the Cohen-Coon PID (the best tuning rule on the nominal plant,
  no evaluation spent), each gain within +-50 % of it: K = K_CC (1 + 0.5 phi).
* ``wide``: phi spans the optimisers' whole search box, K = lower + (upper - lower)(1 + phi) / 2,
  so every tuned controller of the leaderboard is one constant action away.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from baselines.tuning_rules import cohen_coon
from thermal_env import EnvConfig, GainSet
from thermal_env.env import ThermalFOPDTEnv

__all__ = ["AGENT_ENVS", "register_agent_envs", "residual_gains", "wide_gains"]

#: seconds per decision of the gains agents: 10 samples, 1 000 decisions per episode (docs/baselines.md).
CONTROL_INTERVAL_S = 1.0
#: seconds per decision of the heater agents, and their training reward: the protocol that the diagnosis
#: (docs/baselines.md, benchmarks/diagnose_rl.py, tuning seeds) found best; the score stays the benchmark's cost.
HEATER_INTERVAL_S = 5.0
HEATER_REWARD = "abs_error"
#: the Markov observation's window, fixed so that an agent keeps its input size on plants with other dead times.
MARKOV_WINDOW_S = 30.0
RESIDUAL_AUTHORITY = 0.5


def residual_gains() -> np.ndarray:
    """Base gains of the residual agent: Cohen-Coon's PID, phi = +-1 moving each gain by +-50 %."""
    kp, ki, kd = (cohen_coon().to_array()[i] for i in range(3))
    a = RESIDUAL_AUTHORITY
    return GainSet(kp, ki, kd, 0.0, 0.0, a * kp, a * ki, a * kd).to_array()


def wide_gains() -> np.ndarray:
    """Base gains of the wide agent: the centre of the search box, phi = +-1 reaching its edges."""
    lower, upper = GainSet.bounds()
    centre, half = (lower + upper) / 2.0, (upper - lower) / 2.0
    return np.array([centre[0], centre[1], centre[2], 0.0, 0.0, half[0], half[1], half[2]])


def _agent(action_type: str, gains: np.ndarray | None = None, interval_s: float = CONTROL_INTERVAL_S,
           reward: str = "cost") -> EnvConfig:
    return EnvConfig(action_type=action_type, gains=gains, control_interval_s=interval_s, observation="markov",
                     markov_window_s=MARKOV_WINDOW_S, reward=reward)


#: id -> the agent interface of each agent.
AGENT_ENVS: dict[str, EnvConfig] = {
    "ThermalFOPDTHeater-v0": _agent("heater", interval_s=HEATER_INTERVAL_S, reward=HEATER_REWARD),
    "ThermalFOPDTGainsResidual-v0": _agent("gains", residual_gains()),
    "ThermalFOPDTGainsWide-v0": _agent("gains", wide_gains()),
}


def register_agent_envs() -> None:
    """Register :data:`AGENT_ENVS` (again, harmlessly, if they are registered)."""
    for env_id, config in AGENT_ENVS.items():
        if env_id not in gym.registry:  # as keywords: the spec stays JSON, and gym.make(env_id, noise_std_c=...) works
            gym.register(env_id, entry_point=ThermalFOPDTEnv, kwargs=config.as_kwargs(), disable_env_checker=True)


register_agent_envs()
