"""What a gain-set run records besides its metrics: its stability margins and its robust-track scores.

A module of its own, imported only by the runs that execute it (the main and robust tracks),
so that the other runs' keys do not cover ``thermal_env.margins``.
"""

from __future__ import annotations

import numpy as np

from thermal_env.margins import linearised_pid, pid_margins

__all__ = ["gain_set_analysis"]


def gain_set_analysis(gains: np.ndarray, robust_scores: bool) -> dict:
    """``margins`` (Ms, gain, phase and delay margins) and, with ``robust_scores``, ``robust``."""
    analysis = {"margins": pid_margins(*linearised_pid(gains)).as_dict()}
    if robust_scores:
        from leaderboard.robust import gain_set_scores

        analysis["robust"] = gain_set_scores(gains)
    return analysis
