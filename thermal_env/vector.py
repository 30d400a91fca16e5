"""``ThermalFOPDTVectorEnv``: N episodes of ``ThermalFOPDT-v0`` advanced by one kernel call.

``gym.make_vec("ThermalFOPDT-v0", num_envs=N, vectorization_mode="vector_entry_point", ...)``
returns it. The N episodes are the lanes of the compiled kernel's state (``kernel.step_lanes``,
the loop that ``evaluate_batch`` runs), so a step of all N envs is one call into compiled code
instead of N Python ``step`` calls. It gives the same observations, rewards and infos as N
single envs in a ``SyncVectorEnv`` seeded alike (``tests/thermal_env/test_vector_env.py``).

* Arguments: ``num_envs`` and the single env's, for every env: ``mode`` and the agent interface,
  ``config=EnvConfig(...)`` or its fields as keywords (``action_type``, ``gains``,
  ``control_interval_s``, ``noise_std_c``, ``observation``, ``markov_window_s``, ``reward``); ``randomize`` is not
  available (each env would need a plant of its own, and the lanes share one): use
  ``vectorization_mode="sync"``. For a policy scored on many plants, ``thermal_env.evaluate_policy_many``
  steps one episode per scenario in lockstep (``thermal_env.loop.ScenarioLoops``), each as a
  vector env of one env would.
* Seeding: ``reset(seed=s)`` seeds env i with ``s + i`` (a list gives each env its own), as
  ``SyncVectorEnv`` does; each env's measurement noise comes from its own generator.
* Autoreset: Gymnasium 1.x's default, next-step: the step after an episode ends resets that env,
  ignores its action and returns its first observation with reward 0. All episodes have the
  same length, so all envs end together.
* Infos: at the end of an episode, ``info["metrics"][name]`` is an array over envs, with the
  masks ``info["metrics"]["_" + name]`` and ``info["_metrics"]``, as ``SyncVectorEnv`` merges the
  single env's ``info["metrics"]``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .env import REWARD_SCALE, ThermalFOPDTEnv, abs_error_reward
from .env_config import EnvConfig
from .loop import ClosedLoops, metric_names

__all__ = ["ThermalFOPDTVectorEnv"]

class ThermalFOPDTVectorEnv(VectorEnv):
    """``num_envs`` episodes of ``ThermalFOPDT-v0`` in the kernel's lanes (see the module docstring)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, mode="nominal", *, config: EnvConfig | Mapping[str, Any] | None = None,
                 randomize: dict | None = None, max_episode_steps: int | None = None, render_mode: str | None = None,
                 **interface: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if randomize:
            raise ValueError("randomize is not available in the native vector env (its lanes share one plant); "
                             "use gym.make_vec(..., vectorization_mode='sync')")
        if render_mode is not None:
            raise ValueError(f"render_mode must be None in the native vector env, got {render_mode!r}")
        # One single env validates the arguments and defines the spaces and the observation.
        self._template = t = ThermalFOPDTEnv(mode=mode, config=config, **interface)
        #: The agent interface of every env.
        self.config = t.config
        self.num_envs = int(num_envs)
        self.single_observation_space, self.single_action_space = t.observation_space, t.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.max_episode_steps = max_episode_steps
        self.render_mode = None
        self._heater = t.action_type == "heater"
        self._reward_is_cost = t.reward_type == "cost"
        self._loops = ClosedLoops(self.num_envs, t.scenario, t.gains, source="heater" if self._heater else "phi",
                                  record=t.pipeline_length > 0)
        self._metric_names = metric_names(t.scenario)
        self._generators = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._low = t.observation_space.low[:5].astype(np.float64)
        self._high = t.observation_space.high[:5].astype(np.float64)
        self._steps = 0
        self._needs_reset = True
        self._autoreset = False

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, (int, np.integer)) else list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed must be an int or {self.num_envs} seeds, got {len(seeds)}")
            self._generators = [seeding.np_random(s)[0] for s in seeds]
        self._start_episodes()
        return self._observation()[0], {}

    def _start_episodes(self) -> None:
        std = self._template.noise_std_c
        n = self._template.scenario.n_samples
        noise = np.stack([g.normal(0.0, std, n) for g in self._generators]) if std > 0.0 else None
        self._loops.reset(noise)
        self._cost = np.zeros(self.num_envs)  # J so far, at the last observation
        self._steps = 0
        self._needs_reset = False
        self._autoreset = False

    def step(self, actions):
        if self._needs_reset:
            raise RuntimeError("call reset() before step()")
        if self._autoreset:  # next-step autoreset: every episode ended at the last step
            self._start_episodes()
            zeros = np.zeros(self.num_envs, dtype=bool)
            return self._observation()[0], np.zeros(self.num_envs), zeros, zeros.copy(), {}
        act = np.asarray(actions, dtype=np.float64)
        if act.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}, got {np.shape(actions)}")
        if not np.isfinite(act.sum()):  # one reduction: NaN or inf anywhere makes the sum non-finite
            check_finite_actions(act, "env")
        act = act.clip(-1.0, 1.0)
        if self._heater:
            u_min, u_max = self._template.scenario.heater_limits
            act = u_min + (act + 1.0) * 0.5 * (u_max - u_min)
        if self._reward_is_cost:
            self._loops.advance(self._template.steps_per_action, act)
            obs, after = self._observation()
            rewards = -(after - self._cost) / REWARD_SCALE
            self._cost = after.copy()
        else:  # the single env's abs_error_reward on every lane
            k_before, iae_before = self._loops.k, self._loops.iae
            self._loops.advance(self._template.steps_per_action, act)
            obs, _ = self._observation()
            duration_s = (self._loops.k - k_before) * self._template.scenario.sample_time_s
            rewards = abs_error_reward(self._loops.iae, iae_before, self._template._step_size_c, duration_s)
        self._steps += 1
        done = self._loops.done or (self.max_episode_steps is not None and self._steps >= self.max_episode_steps)
        info: dict[str, Any] = {}
        if done:
            info = self._final_info()
            self._autoreset = True
        return obs, rewards, np.zeros(self.num_envs, dtype=bool), np.full(self.num_envs, done), info

    def _final_info(self) -> dict[str, Any]:
        per_env = self._loops.metrics()
        every = np.ones(self.num_envs, dtype=bool)
        metrics = {}
        for name in self._metric_names:  # SyncVectorEnv's layout: each entry with its mask
            metrics[name] = np.array([m[name] for m in per_env])
            metrics[f"_{name}"] = every.copy()
        return {"metrics": metrics, "_metrics": every.copy()}

    def _observation(self) -> tuple[np.ndarray, np.ndarray]:
        base, cost = self._loops.observations(self._low, self._high)
        n = self._template.pipeline_length
        if not n:
            return base, cost
        pipeline = self._loops.pipeline(n, self._template.steps_per_action).astype(np.float32)
        return np.concatenate([base, pipeline], axis=1), cost

    def close_extras(self, **kwargs) -> None:
        self._template.close()


def check_finite_actions(act: np.ndarray, lane: str) -> None:
    """Raise the ``ValueError`` naming the first ``lane`` (env or mode) whose row of ``act`` is not finite.

    Called once a sum has overflowed or met a NaN; finite rows whose sum overflowed pass.
    """
    bad = np.flatnonzero(~np.isfinite(act).all(axis=1))
    if bad.size:
        others = f" (and {lane}s {bad[1:].tolist()})" if bad.size > 1 else ""
        raise ValueError(f"actions must be finite numbers in [-1, 1]: {lane} {bad[0]} got {act[bad[0]].tolist()}"
                         f"{others}")
