"""``evaluate_policy``: score any controller that maps observations to actions."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from .env import ThermalFOPDTEnv
from .evaluate import Trajectory
from .loop import ScenarioLoops
from .scenario import Scenario
from .spec import N_SAMPLES, SAMPLE_TIME_S, U_MAX, U_MIN

__all__ = ["evaluate_policy", "evaluate_policy_many", "simulate_policy"]


def evaluate_policy(
    policy: Callable[[Any], Any],
    mode: str | Scenario = "nominal",
    *,
    action_type: str = "gains",
    gains=None,
    control_interval_s: float = SAMPLE_TIME_S,
    noise_std_c: float = 0.0,
    seed: int | None = 0,
    observation: str = "default",
    markov_window_s: float | None = None,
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
    action_type : {"gains", "heater"}
        What the actions are: fuzzy corrections (phi_p, phi_i, phi_d) applied to ``gains``, or
        the heater command mapped from [-1, 1] to [0, 200].
    gains : GainSet, mapping or array of 8 numbers, optional
        The base gains and output scalings for ``action_type="gains"`` (``DEFAULT_GAINS``).
    control_interval_s : float
        Seconds per action, a multiple of 0.1 s.
    noise_std_c : float
        Measurement noise (degC); drawn from ``seed``. The metrics are on the true temperature.
    seed : int or None
        Passed to ``env.reset``.
    observation, markov_window_s
        The env's observation (``"default"`` or ``"markov"``) and Markov window, see
        ``ThermalFOPDTEnv``.

    Returns
    -------
    dict of str to float
        The keys of :func:`~thermal_env.metric_names` for ``mode``, as :func:`~thermal_env.evaluate`.

    Examples
    --------
    >>> from thermal_env import DEFAULT_GAINS, FuzzyPIDPolicy, evaluate, evaluate_policy
    >>> evaluate_policy(FuzzyPIDPolicy(DEFAULT_GAINS), "composite", gains=DEFAULT_GAINS) == evaluate(DEFAULT_GAINS, "composite")
    True
    """
    env = ThermalFOPDTEnv(mode=mode, action_type=action_type, gains=gains, control_interval_s=control_interval_s,
                          noise_std_c=noise_std_c, observation=observation, markov_window_s=markov_window_s)
    return _rollout(policy, env, seed)[0]


def simulate_policy(
    policy: Callable[[Any], Any],
    mode: str | Scenario = "nominal",
    *,
    action_type: str = "gains",
    gains=None,
    control_interval_s: float = SAMPLE_TIME_S,
    noise_std_c: float = 0.0,
    seed: int | None = 0,
    observation: str = "default",
    markov_window_s: float | None = None,
) -> Trajectory:
    """Roll ``policy`` through one episode as :func:`evaluate_policy` does; its :class:`Trajectory`.

    The arguments are :func:`evaluate_policy`'s; the trajectory holds every 0.1 s sample and
    the metrics, like :func:`~thermal_env.simulate` for a gain set.
    """
    env = ThermalFOPDTEnv(mode=mode, action_type=action_type, gains=gains, control_interval_s=control_interval_s,
                          noise_std_c=noise_std_c, observation=observation, markov_window_s=markov_window_s,
                          render_mode="rgb_array")
    metrics, loop = _rollout(policy, env, seed)
    return Trajectory(t=np.arange(N_SAMPLES) * SAMPLE_TIME_S, metrics=metrics, **loop.trajectory())


def evaluate_policy_many(
    policy: Callable[[np.ndarray], Any],
    modes,
    *,
    action_type: str = "gains",
    gains=None,
    control_interval_s: float = SAMPLE_TIME_S,
    noise_std_c: float = 0.0,
    seed: int | None = 0,
    observation: str = "default",
    markov_window_s: float | None = None,
) -> list[dict[str, float]]:
    """Roll one batched ``policy`` through an episode of every mode at once; each episode's metrics.

    The episodes advance in lockstep, all of them in one kernel call per step
    (:class:`~thermal_env.loop.ScenarioLoops`: each keeps a state of its own, since the lanes of
    a vector env share their plant), and the policy is called once per step for all of them: a
    neural policy scored on hundreds of plants costs one forward pass per step, not hundreds.
    Each episode gives the bits :func:`evaluate_policy` gives for the same policy and scenario.

    Parameters
    ----------
    policy : callable
        ``policy(observations) -> actions`` on arrays: (n_modes, observation size) float32 to
        (n_modes, action size). With ``reset()``, it is called before the episodes.
    modes : sequence of str or Scenario
        The plants, at least one. With ``observation="markov"`` their dead times may differ only
        if ``markov_window_s`` fixes the observation's size.
    action_type, gains, control_interval_s, noise_std_c, seed, observation, markov_window_s
        As :func:`evaluate_policy`; ``seed`` seeds every episode alike.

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
    # One single env per mode validates the arguments and defines that episode's spaces.
    envs = [ThermalFOPDTEnv(mode=mode, action_type=action_type, gains=gains, control_interval_s=control_interval_s,
                            noise_std_c=noise_std_c, observation=observation, markov_window_s=markov_window_s)
            for mode in modes]
    sizes = sorted({env.observation_space.shape[0] for env in envs})
    if len(sizes) > 1:
        raise ValueError(f"the modes' Markov observations have sizes {sizes} (their dead times differ): "
                         "give markov_window_s to fix the size")
    reset = getattr(policy, "reset", None)
    if callable(reset):
        reset()
    return _lockstep(policy, envs, seed)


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
        loops.reset(np.stack([seeding.np_random(seed)[0].normal(0.0, t.noise_std_c, N_SAMPLES) for _ in envs]))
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
            raise ValueError("actions must be finite numbers in [-1, 1]")
        act = act.clip(-1.0, 1.0)
        if t.action_type == "heater":
            act = U_MIN + (act + 1.0) * 0.5 * (U_MAX - U_MIN)
        loops.advance(t.steps_per_action, act)
        if loops.done:  # one horizon: every episode ends at the same step
            return loops.metrics()
        obs = observe()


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
