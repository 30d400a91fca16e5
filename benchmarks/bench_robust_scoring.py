"""Core-seconds of the robust track's scoring: one episode at a time against side by side.

Run: ``python benchmarks/bench_robust_scoring.py [--repeat 5] [--reference-repeat 2]``. Prints
numbers; asserts nothing (the tests check that both ways give the same bits). On one core:

* a gain set's robust-track scores (16 training + 200 test scenarios): one ``evaluate_batch``
  call per scenario (before) against ``leaderboard.robust.gain_set_scores``, the 216 episodes in
  lanes of their own plants (``thermal_env.scenario_lanes``);
* a reference's 216 robust-track episodes: one ``evaluate_policy`` per scenario (before) against
  all of them in lockstep (``evaluate_policy_many``, a fresh controller per episode).

Each pair is timed interleaved, best of the repeats, CPU seconds of this process beside the wall.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def _timed(fn) -> tuple[float, float]:
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - wall, time.process_time() - cpu


def best_of_pair(before, after, repeats: int) -> tuple[tuple[float, float], tuple[float, float]]:
    """Best (wall, CPU) of ``repeats`` calls of ``before`` and of ``after``, interleaved so that both
    see the same moments of a shared machine."""
    best_before = best_after = (np.inf, np.inf)
    for _ in range(repeats):
        best_before = min(best_before, _timed(before))
        best_after = min(best_after, _timed(after))
    return best_before, best_after


def _report(label: str, before: tuple[float, float], after: tuple[float, float]) -> None:
    print(f"{label:<42} before {before[0]:7.3f} s wall {before[1]:7.3f} s CPU | "
          f"after {after[0]:7.3f} s wall {after[1]:7.3f} s CPU | x{before[1] / after[1]:.2f}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="repeats of the gain-set pair (default 5)")
    parser.add_argument("--reference-repeat", type=int, default=2, help="repeats of each reference pair (default 2)")
    args = parser.parse_args(argv)
    if args.repeat < 1 or args.reference_repeat < 1:
        raise SystemExit("--repeat and --reference-repeat must be integers >= 1")

    from baselines import model_based
    from leaderboard import robust
    from leaderboard.kinds.reference import _lockstep_costs
    from thermal_env import DEFAULT_GAINS, evaluate_batch
    from thermal_env.rollout import evaluate_policy

    gains = DEFAULT_GAINS.to_array()
    scenarios = (*robust.training_set(), *robust.test_set())

    def gain_set_before():
        robust.scores(lambda s: float(evaluate_batch(gains[None, :], s, workers=1)["cost"][0]))

    robust.gain_set_scores(gains)  # compiles or loads the lanes
    _report("gain set, 216 scenarios", *best_of_pair(gain_set_before, lambda: robust.gain_set_scores(gains),
                                                     args.repeat))
    for name in model_based.REFERENCES:  # the MPC: the measurement behind leaving it one at a time
        def reference_before(name=name):
            for scenario in scenarios:
                policy, interval = model_based.reference_policy(name)
                evaluate_policy(policy, scenario, action_type="heater", control_interval_s=interval)

        _report(f"{name}, 216 episodes", *best_of_pair(reference_before, lambda name=name: _lockstep_costs(name, scenarios),
                                                       args.reference_repeat))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
