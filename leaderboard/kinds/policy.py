"""What a policy's run records: its metrics in every mode and its recorded responses."""

from __future__ import annotations

from collections.abc import Callable

from thermal_env.evaluate import Trajectory
from thermal_env.spec import MODES

from .base import RESPONSE_MODES

__all__ = ["policy_episodes"]


def policy_episodes(simulate: Callable[[str], Trajectory], evaluate: Callable[[str], dict]) -> dict:
    """A policy's ``metrics`` in every mode and its ``trajectories`` in RESPONSE_MODES, one episode
    per mode (a recorded episode gives its mode's metrics too)."""
    trajectories = {mode: simulate(mode) for mode in RESPONSE_MODES}
    metrics = {mode: trajectories[mode].metrics if mode in trajectories else evaluate(mode) for mode in MODES}
    return {"metrics": metrics,
            "trajectories": {m: {"y": t.y.tolist(), "u": t.u.tolist()} for m, t in trajectories.items()}}
