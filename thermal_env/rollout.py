"""``evaluate_policy``: score any controller that maps observations to actions."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from .env import ThermalFOPDTEnv
from .env_config import EnvConfig, as_env_config
from .evaluate import Trajectory
from .scenario import Scenario
from .spec import N_SAMPLES, SAMPLE_TIME_S
from .vector import ThermalFOPDTVectorEnv

__all__ = ["evaluate_policy", "evaluate_policy_many", "simulate_policy"]


def evaluate_policy(
    policy: Callable[[Any], Any],
    mode: str | Scenario = "nominal",
    *,
    config: EnvConfig | Mapping[str, Any] | None = None,
    seed: int | None = 0,
    **interface: Any,
) -> dict[str, float]:
    """Roll ``policy`` through one episode of ``ThermalFOPDT-v0``; the metrics of ``evaluate``.

    Parameters
    ----------
    policy : callable
        ``policy(observation) -> action`` in the env's spaces (see ``ThermalFOPDTEnv``), or an
        object with ``reset()`` (called before the episode) and ``__call__``: an RL agent's
        ``predict``, a model-based controller, :class:`~thermal_env.FuzzyPIDPolicy`.
    mode : str or Scenario
        A mode name or any :class:`~thermal_env.Scenario`.
    config : EnvConfig or mapping, optional
        The agent interface (:class:`~thermal_env.EnvConfig`: action type, base gains, control
        interval, measurement noise, observation, Markov window); ``EnvConfig()`` if neither it
        nor keywords are given. Measurement noise is drawn from ``seed``; the metrics are on the
        true temperature.
    seed : int or None
        Passed to ``env.reset``.
    **interface
        Instead of ``config``, its fields as keywords (``action_type="heater"``,
        ``gains=...``, ``control_interval_s=...``, ``noise_std_c=...``, ``observation=...``,
        ``markov_window_s=...``), as :func:`~thermal_env.env_config.as_env_config` reads them.
        Giving both ``config`` and keywords is a ``ValueError``.

    Returns
    -------
    dict of str to float
        The keys of :func:`~thermal_env.metric_names` for ``mode``, as :func:`~thermal_env.evaluate`.

    Examples
    --------
    >>> from thermal_env import DEFAULT_GAINS, FuzzyPIDPolicy, evaluate, evaluate_policy
    >>> evaluate_policy(FuzzyPIDPolicy(DEFAULT_GAINS), "composite", gains=DEFAULT_GAINS) == evaluate(DEFAULT_GAINS, "composite")
    True
    >>> from thermal_env import EnvConfig
    >>> config = EnvConfig(gains=DEFAULT_GAINS)
    >>> evaluate_policy(FuzzyPIDPolicy(DEFAULT_GAINS), "composite", config=config) == evaluate(DEFAULT_GAINS, "composite")
    True
    """
    env = ThermalFOPDTEnv(mode=mode, config=config, **interface)
    return _rollout(policy, env, seed)[0]


def simulate_policy(
    policy: Callable[[Any], Any],
    mode: str | Scenario = "nominal",
    *,
    config: EnvConfig | Mapping[str, Any] | None = None,
    seed: int | None = 0,
    **interface: Any,
) -> Trajectory:
    """Roll ``policy`` through one episode as :func:`evaluate_policy` does; its :class:`Trajectory`.

    The arguments (``config`` or its fields as keywords, ``seed``) are :func:`evaluate_policy`'s;
    the trajectory holds every 0.1 s sample and the metrics, like :func:`~thermal_env.simulate`
    for a gain set.
    """
    env = ThermalFOPDTEnv(mode=mode, config=config, render_mode="rgb_array", **interface)
    metrics, loop = _rollout(policy, env, seed)
    return Trajectory(t=np.arange(N_SAMPLES) * SAMPLE_TIME_S, metrics=metrics, **loop.trajectory())


def evaluate_policy_many(
    policy: Callable[[np.ndarray], Any],
    modes,
    *,
    config: EnvConfig | Mapping[str, Any] | None = None,
    seed: int | None = 0,
    **interface: Any,
) -> list[dict[str, float]]:
    """Roll one batched ``policy`` through an episode of every mode at once; each episode's metrics.

    The episodes advance in lockstep, one native vector env per scenario (the lanes of a vector
    env share their plant), so the policy is called once per step for all of them: a neural
    policy scored on hundreds of plants costs one forward pass per step, not hundreds. Each
    episode gives the bits :func:`evaluate_policy` gives for the same policy and scenario.

    Parameters
    ----------
    policy : callable
        ``policy(observations) -> actions`` on arrays: (n_modes, observation size) float32 to
        (n_modes, action size). With ``reset()``, it is called before the episodes.
    modes : sequence of str or Scenario
        The plants, at least one. With ``observation="markov"`` their dead times may differ only
        if ``markov_window_s`` fixes the observation's size.
    config, seed, **interface
        As :func:`evaluate_policy`: one agent interface for every mode; ``seed`` seeds every
        episode alike.

    Returns
    -------
    list of dict of str to float
        The metrics of each mode's episode, in the order of ``modes``.
    """
    modes = list(modes)
    if not modes:
        raise ValueError("modes must hold at least one mode or Scenario")
    if not callable(policy):
        raise ValueError(f"policy must be callable (observations -> actions), got {policy!r}")
    config = as_env_config(config, **interface)
    envs = [ThermalFOPDTVectorEnv(1, mode=mode, config=config) for mode in modes]
    sizes = sorted({env.single_observation_space.shape[0] for env in envs})
    if len(sizes) > 1:
        raise ValueError(f"the modes' Markov observations have sizes {sizes} (their dead times differ): "
                         "give markov_window_s to fix the size")
    reset = getattr(policy, "reset", None)
    if callable(reset):
        reset()
    obs = np.concatenate([env.reset(seed=seed)[0] for env in envs])
    while True:
        actions = np.asarray(policy(obs), dtype=np.float64).reshape(len(envs), -1)
        steps = [env.step(actions[i : i + 1]) for i, env in enumerate(envs)]
        if steps[0][3][0]:  # one horizon: every episode ends at the same step
            return [{name: float(values[0]) for name, values in step[4]["metrics"].items() if not name.startswith("_")}
                    for step in steps]
        obs = np.concatenate([step[0] for step in steps])


def _rollout(policy, env: ThermalFOPDTEnv, seed):
    if not callable(policy):
        raise ValueError(f"policy must be callable (observation -> action), got {policy!r}")
    reset = getattr(policy, "reset", None)
    if callable(reset):
        reset()
    obs, _ = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            return info["metrics"], env._loop  # the recording ClosedLoop, with render_mode
