"""The one-off tuning of the model-based references on the robust track's training scenarios.

Grids over the Smith predictor's tau_c and the MPC's move weight and observer pole; each setting
is scored by its mean cost over the 16 training scenarios (``leaderboard.robust.training_set``,
never the test set) and on the nominal plant. ``baselines/model_based.py``'s defaults are the
best of these grids; ``docs/baselines.md`` quotes this script's output.

    python benchmarks/tune_references.py
"""

from __future__ import annotations

import itertools

import numpy as np

from baselines.model_based import HeaterPolicy, LinearMPC, MPCSettings, SmithPredictor
from leaderboard.robust import training_set
from thermal_env import evaluate_policy, physical_floor


def score(make, interval_s: float) -> tuple[float, float, float]:
    """(training mean cost, nominal ITAE / floor, nominal overshoot %) of a controller factory."""
    costs = [evaluate_policy(HeaterPolicy(make()), s, action_type="heater", control_interval_s=interval_s)["cost"]
             for s in training_set()]
    nominal = evaluate_policy(HeaterPolicy(make()), "nominal", action_type="heater", control_interval_s=interval_s)
    return float(np.mean(costs)), nominal["itae"] / physical_floor("nominal")["itae"], nominal["overshoot_pct"]


def main() -> None:
    print("Smith predictor: tau_c_s | training mean cost | nominal ITAE / floor | nominal overshoot %")
    for tau_c in (2.0, 5.0, 10.0, 15.0, 20.0, 30.0):
        mean, ratio, over = score(lambda tau_c=tau_c: SmithPredictor(tau_c_s=tau_c), 0.1)
        print(f"  {tau_c:5.1f} | {mean:10,.0f} | {ratio:.4f} | {over:.2f}")
    print("MPC: move_weight, observer_pole | training mean cost | nominal ITAE / floor | nominal overshoot %")
    for weight, pole in itertools.product((0.001, 0.01, 0.1), (0.7, 0.8, 0.85, 0.9, 0.95)):
        settings = MPCSettings(move_weight=weight, observer_pole=pole)
        mean, ratio, over = score(lambda settings=settings: LinearMPC(settings=settings), settings.interval_s)
        print(f"  {weight:5.3f}, {pole:4.2f} | {mean:10,.0f} | {ratio:.4f} | {over:.2f}")


if __name__ == "__main__":
    main()
