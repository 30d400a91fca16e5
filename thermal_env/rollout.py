"""``evaluate_policy``: score any controller that maps observations to actions."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from .env import ThermalFOPDTEnv
from .env_config import EnvConfig, as_env_config
from .evaluate import Trajectory
from .loop import ScenarioLoops
from .sb3_compat import as_action_function, as_observation_normalizer
from .scenario import Scenario
from .vector import check_finite_actions

__all__ = ["evaluate_policy", "evaluate_policy_many", "simulate_policy"]


def evaluate_policy(
    policy: Callable[[Any], Any] | Any,
    mode: str | Scenario = "nominal",
    *,
    config: EnvConfig | Mapping[str, Any] | None = None,
    seed: int | None = 0,
    vec_normalize: str | os.PathLike | Any | None = None,
    **interface: Any,
) -> dict[str, float]:
    """Roll ``policy`` through one episode of ``ThermalFOPDT-v0``; the metrics of ``evaluate``.

    Parameters
    ----------
    policy : callable or SB3 model
        ``policy(observation) -> action`` in the env's spaces (see ``ThermalFOPDTEnv``), or an
        object with ``reset()`` (called before the episode) and ``__call__``: a model-based
        controller, :class:`~thermal_env.FuzzyPIDPolicy`. Or stable-baselines3's conventions
        (:func:`~thermal_env.sb3_compat.as_action_function`): a model (anything with
        ``predict(obs, deterministic=True) -> (action, state)``, such as ``PPO``, ``SAC`` or
        ``model.policy``) or its bound ``model.predict``, both called deterministically.
    mode : str or Scenario
        A mode name or any :class:`~thermal_env.Scenario`.
    config : EnvConfig or mapping, optional
        The agent interface (:class:`~thermal_env.EnvConfig`: action type, base gains, control
        interval, measurement noise, observation, Markov window); ``EnvConfig()`` if neither it
        nor keywords are given. Measurement noise is drawn from ``seed``; the metrics are on the
        true temperature.
    seed : int or None
        Passed to ``env.reset``.
    vec_normalize : str, os.PathLike, VecNormalize or None
        The observation statistics the policy was trained with: the ``.pkl`` that
        ``VecNormalize.save`` writes, or the ``VecNormalize`` itself. Its ``normalize_obs``, with
        the statistics frozen as saved, is applied to each observation before the policy; the
        metrics are the plant's as always (reward normalisation plays no part). The statistics
        must have the env's observation shape.
    **interface
        Instead of ``config``, its fields as keywords (``action_type="heater"``,
        ``gains=...``, ``control_interval_s=...``, ``noise_std_c=...``, ``observation=...``,
        ``markov_window_s=...``), as :func:`~thermal_env.env_config.as_env_config` reads them.
        Giving both ``config`` and keywords is a ``ValueError``.

    Returns
    -------
    dict of str to float
        The keys of :func:`~thermal_env.metric_names` for ``mode``, as :func:`~thermal_env.evaluate`.

    Notes
    -----
    Not SB3's ``stable_baselines3.common.evaluation.evaluate_policy(model, env)``, which returns
    the mean and standard deviation of the episode return over ``n_eval_episodes`` episodes of
    the env it is given, with that env's wrappers (a ``VecNormalize`` there normalises and may
    keep updating its statistics). This one plays one deterministic episode of the benchmark's
    mode and returns the benchmark's metrics and cost on the true temperature, with the
    statistics frozen (docs/baselines.md, "Evaluating your own agent").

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
    return _rollout(policy, env, seed, vec_normalize)[0]


def simulate_policy(
    policy: Callable[[Any], Any] | Any,
    mode: str | Scenario = "nominal",
    *,
    config: EnvConfig | Mapping[str, Any] | None = None,
    seed: int | None = 0,
    vec_normalize: str | os.PathLike | Any | None = None,
    **interface: Any,
) -> Trajectory:
    """Roll ``policy`` through one episode as :func:`evaluate_policy` does; its :class:`Trajectory`.

    The arguments (``policy``, ``config`` or its fields as keywords, ``seed``, ``vec_normalize``) are
    :func:`evaluate_policy`'s;
    the trajectory holds every 0.1 s sample and the metrics, like :func:`~thermal_env.simulate`
    for a gain set.
    """
    env = ThermalFOPDTEnv(mode=mode, config=config, render_mode="rgb_array", **interface)
    metrics, loop = _rollout(policy, env, seed, vec_normalize)
    scenario = loop.scenario
    return Trajectory(t=np.arange(scenario.n_samples) * scenario.sample_time_s, metrics=metrics, **loop.trajectory())


def evaluate_policy_many(
    policy: Callable[[np.ndarray], Any] | Any,
    modes,
    *,
    config: EnvConfig | Mapping[str, Any] | None = None,
    seed: int | None = 0,
    vec_normalize: str | os.PathLike | Any | None = None,
    **interface: Any,
) -> list[dict[str, float]]:
    """Roll one batched ``policy`` through an episode of every mode at once; each episode's metrics.

    The episodes advance in lockstep, all of them in one kernel call per step
    (:class:`~thermal_env.loop.ScenarioLoops`: each keeps a state of its own, since the lanes of
    a vector env share their plant), and the policy is called once per step for all of them: a
    neural policy scored on hundreds of plants costs one forward pass per step, not hundreds.
    Each episode gives the bits :func:`evaluate_policy` gives for the same policy and scenario.

    Parameters
    ----------
    policy : callable or SB3 model
        ``policy(observations) -> actions`` on arrays: (n_modes, observation size) float32 to
        (n_modes, action size). With ``reset()``, it is called before the episodes. An SB3 model
        or its ``predict`` as in :func:`evaluate_policy` (SB3's ``predict`` takes a batch).
    modes : sequence of str or Scenario
        The plants, at least one. With ``observation="markov"`` their dead times may differ only
        if ``markov_window_s`` fixes the observation's size.
    config, seed, vec_normalize, **interface
        As :func:`evaluate_policy`: one agent interface for every mode; ``seed`` seeds every
        episode alike; ``vec_normalize`` normalises the batch of observations.

    Returns
    -------
    list of dict of str to float
        The metrics of each mode's episode, in the order of ``modes``.
    """
    modes = list(modes)
    if not modes:
        raise ValueError("modes must hold at least one mode or Scenario")
    act = as_action_function(policy)
    config = as_env_config(config, **interface)
    # One single env per mode validates the arguments and defines that episode's spaces.
    envs = [ThermalFOPDTEnv(mode=mode, config=config) for mode in modes]
    setups = {(env.scenario.heater_limits, env.scenario.sample_time_s, env.scenario.horizon_s) for env in envs}
    if len(setups) > 1 or any(env.observation_space != envs[0].observation_space for env in envs[1:]) \
            and len({env.observation_space.shape[0] for env in envs}) == 1:
        raise ValueError("the modes must share their heater limits, sample time, horizon and observation bounds "
                         "(they are stepped as one batch); evaluate the others with their own call")
    sizes = sorted({env.observation_space.shape[0] for env in envs})
    if len(sizes) > 1:
        raise ValueError(f"the modes' Markov observations have sizes {sizes} (their dead times differ): "
                         "give markov_window_s to fix the size")
    normalize = as_observation_normalizer(vec_normalize, envs[0].observation_space.shape)
    _reset(policy)
    return _lockstep(act if normalize is None else _normalized(act, normalize), envs, seed)


def _lockstep(policy, envs: list[ThermalFOPDTEnv], seed) -> list[dict[str, float]]:
    """The episodes of ``envs`` (alike but for their scenarios) in lockstep, one kernel call per step.

    Each episode is what ``ThermalFOPDTVectorEnv(1, ...)`` of its scenario, reset with ``seed``,
    gives: the same noise, observations, clipping and heater mapping, the same arithmetic on the
    same rows (``tests/test_vector_env.py``), without a vector env and its Python per scenario.
    """
    t = envs[0]
    n = len(envs)
    loops = ScenarioLoops([env.scenario for env in envs], t.gains,
                          source="heater" if t.action_type == "heater" else "phi", record=t.pipeline_length > 0)
    if t.noise_std_c > 0.0:  # each episode's own generator, seeded as a vector env seeds its env 0
        n_samples = t.scenario.n_samples
        loops.reset(np.stack([seeding.np_random(seed)[0].normal(0.0, t.noise_std_c, n_samples) for _ in envs]))
    low = t.observation_space.low[:5].astype(np.float64)
    high = t.observation_space.high[:5].astype(np.float64)
    n_actions = t.action_space.shape[0]

    def observe() -> np.ndarray:
        base, _ = loops.observations(low, high)
        if not t.pipeline_length:
            return base
        return np.concatenate([base, loops.pipeline(t.pipeline_length, t.steps_per_action).astype(np.float32)], axis=1)

    obs = observe()
    while True:
        act = np.asarray(policy(obs), dtype=np.float64).reshape(n, -1)
        if act.shape[1] != n_actions:
            raise ValueError(f"actions must have shape {(1, n_actions)} per mode, got {(1, act.shape[1])}")
        if not np.isfinite(act.sum(axis=1)).all():  # as each env checks its row
            check_finite_actions(act, "mode")
        act = act.clip(-1.0, 1.0)
        if t.action_type == "heater":
            u_min, u_max = t.scenario.heater_limits
            act = u_min + (act + 1.0) * 0.5 * (u_max - u_min)
        loops.advance(t.steps_per_action, act)
        if loops.done:  # one horizon: every episode ends at the same step
            return loops.metrics()
        obs = observe()


def _reset(policy) -> None:
    reset = getattr(policy, "reset", None)
    if callable(reset):
        reset()


def _normalized(act: Callable[[np.ndarray], Any], normalize: Callable[[np.ndarray], np.ndarray]):
    def normalized_act(obs: np.ndarray) -> Any:
        return act(normalize(obs))

    return normalized_act


def _rollout(policy, env: ThermalFOPDTEnv, seed, vec_normalize=None):
    act = as_action_function(policy)
    normalize = as_observation_normalizer(vec_normalize, env.observation_space.shape)
    if normalize is not None:
        act = _normalized(act, normalize)
    _reset(policy)
    obs, _ = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(act(obs))
        if terminated or truncated:
            return info["metrics"], env._loop  # the recording ClosedLoop, with render_mode
