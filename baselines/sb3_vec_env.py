"""``SB3VecEnv``: the native vector env as a stable-baselines3 ``VecEnv`` (extra ``rl``).

stable-baselines3 steps a ``VecEnv`` with same-step autoreset: when an episode ends, ``step``
returns the next episode's first observation, and ``infos[i]["terminal_observation"]`` holds the
last one, with ``infos[i]["TimeLimit.truncated"]`` for a time-limit end (SB3's
``DummyVecEnv`` and its ``VecEnv`` docs). The native vector env resets on the next step instead
(Gymnasium 1.x); this adapter resets at once, so SB3 trains on all N episodes with one kernel call
per step::

    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO
    from baselines.sb3_vec_env import SB3VecEnv

    torch.set_num_threads(1)  # on two cores torch's default threads make this 10-25x slower
    venv = SB3VecEnv(gym.make_vec("ThermalFOPDT-v0", num_envs=16, vectorization_mode="vector_entry_point",
                                  action_type="heater", control_interval_s=1.0, observation="markov"))
    PPO("MlpPolicy", venv, n_steps=64).learn(10_000)

Errors of one env (a NaN or infinite action) come from the native vector env, which names the
env's index and its action. ``python -m baselines.zoo_train`` trains RL Zoo's recipes on it, and
``thermal_env.evaluate_policy(model, mode, config=..., vec_normalize=...)`` scores the result
(docs/baselines.md, "Evaluating your own agent").
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from thermal_env.vector import ThermalFOPDTVectorEnv

__all__ = ["SB3VecEnv"]


class SB3VecEnv(VecEnv):
    """A :class:`thermal_env.vector.ThermalFOPDTVectorEnv` behind SB3's ``VecEnv`` interface."""

    def __init__(self, venv: ThermalFOPDTVectorEnv, seed: int | None = None) -> None:
        venv = getattr(venv, "unwrapped", venv)
        if not isinstance(venv, ThermalFOPDTVectorEnv):
            raise ValueError(f"venv must be a ThermalFOPDTVectorEnv (gym.make_vec(..., vectorization_mode="
                             f"'vector_entry_point')), got {type(venv).__name__}")
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._seed = seed
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed = None  # SB3 seeds once (VecEnv.seed); later resets continue the generators
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)

    def step_wait(self):
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        infos = [{"TimeLimit.truncated": bool(truncated[i] and not terminated[i])} for i in range(self.num_envs)]
        if dones.any():
            metrics = info.get("metrics", {})
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = obs[i]
                infos[i]["metrics"] = {k: float(v[i]) for k, v in metrics.items() if not k.startswith("_")}
            obs, _ = self.venv.reset()  # same-step autoreset, as SB3 expects
        return obs, rewards.astype(np.float32), dones, infos

    def seed(self, seed: int | None = None):
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list:
        return [getattr(self.venv, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        return [getattr(self.venv, method_name)(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)
