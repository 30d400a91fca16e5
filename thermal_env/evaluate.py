"""Score gain sets: ``evaluate``, ``evaluate_batch`` and ``simulate``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernel
from .fuzzy import fuzzy_table
from .gains import as_gain_array
from .spec import N_SAMPLES, SAMPLE_TIME_S, mode_profile

__all__ = ["METRIC_NAMES", "metric_names", "evaluate", "evaluate_batch", "simulate", "Trajectory"]

METRIC_NAMES = kernel.METRIC_NAMES

_PROFILES: dict[str, object] = {}


def _profile(mode: str):
    if mode not in _PROFILES:
        _PROFILES[mode] = mode_profile(mode)
    return _PROFILES[mode]


def metric_names(mode: str) -> tuple[str, ...]:
    """The metric keys that :func:`evaluate` returns in ``mode``."""
    if _profile(mode).segment_split < N_SAMPLES:
        return METRIC_NAMES
    return tuple(name for name in METRIC_NAMES if name not in kernel.DISTURBANCE_METRICS)


def metrics_dict(row: np.ndarray, mode: str) -> dict[str, float]:
    """The kernel's metric row (order ``METRIC_NAMES``) as the dict that ``evaluate`` returns for ``mode``."""
    return {name: float(row[METRIC_NAMES.index(name)]) for name in metric_names(mode)}


def evaluate_batch(gains, mode: str = "nominal") -> dict[str, np.ndarray]:
    """Score many gain sets at once: the optimisers' objective.

    Parameters
    ----------
    gains : array_like, shape (n, 8)
        One gain set per row, in the order ``GAIN_NAMES``; a single set is accepted too.
    mode : {"nominal", "disturbance", "composite", "drift"}

    Returns
    -------
    dict of str to ndarray
        Each metric of :func:`metric_names` (SPEC section 5) as an array of shape (n,).
        ``out["cost"]`` is the objective J = ITAE + 1e-3 ISU.
    """
    arr = as_gain_array(gains, batch=True)
    profile = _profile(mode)
    out = np.empty((arr.shape[0], len(METRIC_NAMES)))
    kernel.run_batch(arr, fuzzy_table(), profile.a, profile.b, profile.w, profile.delay_samples, profile.segment_split, out)
    return {name: out[:, METRIC_NAMES.index(name)] for name in metric_names(mode)}


def evaluate(gains, mode: str = "nominal") -> dict[str, float]:
    """Score one gain set in one mode (SPEC section 5).

    Parameters
    ----------
    gains : GainSet, mapping or array_like of 8 numbers
    mode : {"nominal", "disturbance", "composite", "drift"}

    Returns
    -------
    dict of str to float
        ``cost, itae, iae, ise, isu, overshoot_pct, settling_time_s, rise_time_s``, and in
        the disturbance mode also ``peak_deviation, recovery_time_s``.

    Examples
    --------
    >>> from thermal_env import DEFAULT_GAINS, evaluate
    >>> round(evaluate(DEFAULT_GAINS)["overshoot_pct"], 2) >= 0
    True
    """
    batch = evaluate_batch(as_gain_array(gains)[None, :], mode)
    return {name: float(values[0]) for name, values in batch.items()}


@dataclass(frozen=True)
class Trajectory:
    """A closed-loop response on the 0.1 s samples (all arrays of length N)."""

    t: np.ndarray
    y: np.ndarray
    u: np.ndarray
    e: np.ndarray
    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    metrics: dict[str, float]


def simulate(gains, mode: str = "nominal") -> Trajectory:
    """Run one episode and return the trajectory: time, temperature rise y (degC), heater
    command u, error e (degC) and the fuzzy-adjusted gains Kp, Ki, Kd at every sample."""
    arr = as_gain_array(gains)
    profile = _profile(mode)
    record = np.empty((len(kernel.TRAJ_NAMES), N_SAMPLES))
    out = np.empty(len(METRIC_NAMES))
    kernel.run_episode(arr, fuzzy_table(), profile.a, profile.b, profile.w, profile.delay_samples,
                       profile.segment_split, kernel.SOURCE_FUZZY, np.empty(0), record, out)
    metrics = metrics_dict(out, mode)
    rows = dict(zip(kernel.TRAJ_NAMES, record, strict=True))
    return Trajectory(t=np.arange(N_SAMPLES) * SAMPLE_TIME_S, metrics=metrics, **rows)
