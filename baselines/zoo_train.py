"""``rl_zoo3.train`` on the native vector env (extra ``rl``): ``python -m baselines.zoo_train ...``.

RL Baselines3 Zoo builds its training env with SB3's ``make_vec_env``: ``n_envs`` single envs in
a ``DummyVecEnv``, one Python ``step`` per env per step. This entry point runs the zoo's own
``train`` (every option of ``python -m rl_zoo3.train`` works as there) with an
:class:`~rl_zoo3.exp_manager.ExperimentManager` whose env creation returns, for the ids of
``ThermalFOPDT-v0`` and :data:`baselines.zoo.AGENT_ENVS`, the native vector env behind SB3's
interface (:class:`baselines.sb3_vec_env.SB3VecEnv`, all ``n_envs`` episodes in one kernel call
per step), in a ``VecMonitor`` (the zoo's episode logs) and, as the zoo does, in the YAML's
``VecNormalize`` (or the statistics of ``--trained-agent``) and frame stack::

    python -m baselines.zoo_train --algo ppo --env ThermalFOPDTHeater-v0 --gym-packages baselines.zoo \\
        --conf-file hyperparams/ppo.yml

Other env ids go to the zoo's own ``create_envs``. torch runs on one thread unless
``--num-threads`` says otherwise (on two cores torch's default threads are 10-25x slower).
``benchmarks/bench_zoo_train.py`` measures the env steps/s of both on the same YAML entry.
The YAML's ``env_wrapper`` (a per-env Gymnasium wrapper) has no native equivalent and is refused,
and so is ``randomize`` (the native env's lanes share one plant): train those with
``python -m rl_zoo3.train``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from unittest import mock

import gymnasium as gym
from rl_zoo3 import train as zoo_train
from rl_zoo3.exp_manager import ExperimentManager
from stable_baselines3.common.vec_env import VecEnv, VecFrameStack, VecMonitor

import baselines.zoo  # noqa: F401  (registers the agents' env ids)
from baselines.sb3_vec_env import SB3VecEnv
from thermal_env.env import ThermalFOPDTEnv
from thermal_env.vector import ThermalFOPDTVectorEnv

__all__ = ["NativeExperimentManager", "is_thermal_env", "main"]


def is_thermal_env(env_id: str) -> bool:
    """Whether ``env_id`` is registered with :class:`thermal_env.env.ThermalFOPDTEnv` as its entry point."""
    entry_point = gym.spec(env_id).entry_point
    return entry_point is ThermalFOPDTEnv or entry_point == "thermal_env.env:ThermalFOPDTEnv"


class NativeExperimentManager(ExperimentManager):
    """The zoo's ``ExperimentManager``, building the ThermalFOPDT envs as one native vector env."""

    def create_envs(self, n_envs: int, eval_env: bool = False, no_log: bool = False) -> VecEnv:
        """``n_envs`` episodes in an :class:`SB3VecEnv`, wrapped as the zoo wraps its ``DummyVecEnv``.

        The env's keyword arguments are the id's registered ones updated with the zoo's
        ``--env-kwargs`` (or ``--eval-env-kwargs``); env i is seeded with ``seed + i``, as SB3's
        ``make_vec_env`` seeds its envs.
        """
        env_id = self.env_name.gym_id
        if not is_thermal_env(env_id):
            return super().create_envs(n_envs, eval_env, no_log)
        if self.env_wrapper is not None:
            raise ValueError(f"env_wrapper ({self.env_wrapper}) wraps single envs, which the native vector env does not "
                             "have: train with python -m rl_zoo3.train")
        kwargs = {**gym.spec(env_id).kwargs, **(self.eval_env_kwargs if eval_env else self.env_kwargs)}
        env: VecEnv = SB3VecEnv(ThermalFOPDTVectorEnv(n_envs, **kwargs), seed=self.seed)
        log_dir = None if eval_env or no_log else self.save_path
        env = VecMonitor(env, None if log_dir is None else os.path.join(log_dir, "0"),
                         info_keywords=tuple(self.monitor_kwargs.get("info_keywords", ())))
        if self.vec_env_wrapper is not None:
            env = self.vec_env_wrapper(env)
        env = self._maybe_normalize(env, eval_env)
        if self.frame_stack is not None:
            env = VecFrameStack(env, self.frame_stack)
        return env


def main(argv: Sequence[str] | None = None, manager: type[ExperimentManager] = NativeExperimentManager) -> None:
    """Run ``rl_zoo3.train`` on ``argv`` (``sys.argv[1:]`` if None) with ``manager`` as its ExperimentManager.

    Parameters
    ----------
    argv : sequence of str, optional
        ``python -m rl_zoo3.train``'s arguments.
    manager : type
        :class:`NativeExperimentManager`, or another subclass of the zoo's ``ExperimentManager``
        (``benchmarks/bench_zoo_train.py`` times the zoo's own through here). It replaces the
        zoo's for the call only.
    """
    import torch

    if not (isinstance(manager, type) and issubclass(manager, ExperimentManager)):
        raise ValueError(f"manager must be a subclass of rl_zoo3's ExperimentManager, got {manager!r}")
    torch.set_num_threads(1)  # the zoo's --num-threads, when given, sets it again
    args = list(sys.argv[1:] if argv is None else argv)
    with mock.patch.object(zoo_train, "ExperimentManager", manager), \
            mock.patch.object(sys, "argv", [f"{__name__}", *args]):
        zoo_train.train()


if __name__ == "__main__":
    try:
        main()
    except KeyboardInterrupt:  # the zoo saves the model itself when learn is interrupted; this is before or after
        sys.exit("baselines.zoo_train: interrupted")
