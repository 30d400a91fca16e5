"""``evaluate_policy``: score any controller that maps observations to actions."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .env import ThermalFOPDTEnv
from .evaluate import Trajectory
from .scenario import Scenario
from .spec import N_SAMPLES, SAMPLE_TIME_S

__all__ = ["evaluate_policy", "simulate_policy"]


def evaluate_policy(
    policy: Callable[[Any], Any],
    mode: str | Scenario = "nominal",
    *,
    action_type: str = "gains",
    gains=None,
    control_interval_s: float = SAMPLE_TIME_S,
    noise_std_c: float = 0.0,
    seed: int | None = 0,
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
    return _rollout(policy, mode, action_type, gains, control_interval_s, noise_std_c, seed, record=False)[0]


def simulate_policy(
    policy: Callable[[Any], Any],
    mode: str | Scenario = "nominal",
    *,
    action_type: str = "gains",
    gains=None,
    control_interval_s: float = SAMPLE_TIME_S,
    noise_std_c: float = 0.0,
    seed: int | None = 0,
) -> Trajectory:
    """Roll ``policy`` through one episode as :func:`evaluate_policy` does; its :class:`Trajectory`.

    The arguments are :func:`evaluate_policy`'s; the trajectory holds every 0.1 s sample and
    the metrics, like :func:`~thermal_env.simulate` for a gain set.
    """
    metrics, loop = _rollout(policy, mode, action_type, gains, control_interval_s, noise_std_c, seed, record=True)
    return Trajectory(t=np.arange(N_SAMPLES) * SAMPLE_TIME_S, metrics=metrics, **loop.trajectory())


def _rollout(policy, mode, action_type, gains, control_interval_s, noise_std_c, seed, *, record: bool):
    if not callable(policy):
        raise ValueError(f"policy must be callable (observation -> action), got {policy!r}")
    env = ThermalFOPDTEnv(mode=mode, action_type=action_type, gains=gains, control_interval_s=control_interval_s,
                          noise_std_c=noise_std_c, render_mode="rgb_array" if record else None)
    reset = getattr(policy, "reset", None)
    if callable(reset):
        reset()
    obs, _ = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            return info["metrics"], env._loop  # the recording ClosedLoop, when record
