"""Reference runs: the model-based controllers that know the nominal model (Smith predictor, MPC)."""

from __future__ import annotations

import numpy as np

from thermal_env.rollout import evaluate_policy, evaluate_policy_many, simulate_policy
from thermal_env.spec import MODES

from .base import RESPONSE_MODES, RunContext, RunKind, process_scenario, robust_episodes
from .policy import policy_episodes

__all__ = ["ReferenceKind"]


class _EachItsOwn:
    """Policies of one episode each as one batched policy: row i of the observations goes to policy i."""

    def __init__(self, policies: list) -> None:
        self.policies = policies

    def reset(self) -> None:
        for policy in self.policies:
            policy.reset()

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        return np.stack([policy(row) for policy, row in zip(self.policies, observations, strict=True)])


def _lockstep_costs(name: str, scenarios) -> list[float]:
    """The cost of the reference ``name`` on each scenario, every episode with a fresh controller
    of its own, all of them in lockstep (``evaluate_policy_many``: one kernel call per step instead
    of an env step per episode; the bits of one ``evaluate_policy`` per scenario)."""
    from baselines import model_based

    policies, intervals = zip(*(model_based.reference_policy(name) for _ in scenarios), strict=True)
    metrics = evaluate_policy_many(_EachItsOwn(list(policies)), scenarios, action_type="heater",
                                   control_interval_s=intervals[0])
    return [m["cost"] for m in metrics]

#: Seconds of one Python-level episode of a reference policy (measured: about 0.17 s for the
#: Smith predictor at 0.1 s and for the MPC at 1 s), for the progress display.
_EPISODE_S = 0.17
#: The references whose robust-track episodes run in lockstep. Not the MPC: its QP solves, not the
#: env, take its time, and 216 solvers side by side measured 12 % slower than one at a time
#: (``benchmarks/bench_robust_scoring.py``); the Smith predictor's took a quarter of the time.
_LOCKSTEP = ("smith_predictor",)


class ReferenceKind(RunKind):
    """A model-based reference of ``baselines.model_based``, played through the env as a heater policy."""

    name = "reference"
    order = 2
    libraries = ("numpy", "numba", "gymnasium", "osqp", "scipy")  # osqp and scipy.sparse: the MPC

    def perform(self, spec, context: RunContext) -> dict:
        from baselines import model_based

        scenario = process_scenario(spec)
        if scenario is not None:  # the reference on the user's process, holding its plant as the model
            policy, interval = model_based.reference_policy(spec.name, scenario)
            trajectory = simulate_policy(policy, scenario, action_type="heater", control_interval_s=interval)
            return {"metrics": {"process": trajectory.metrics},
                    "trajectories": {"process": {"y": trajectory.y.tolist(), "u": trajectory.u.tolist()}}}

        def episode(scenario, simulate: bool = False):
            policy, interval = model_based.reference_policy(spec.name)
            run = simulate_policy if simulate else evaluate_policy
            return run(policy, scenario, action_type="heater", control_interval_s=interval)

        record = {**policy_episodes(lambda mode: episode(mode, simulate=True), episode)}
        if spec.robust_scores:
            from leaderboard.robust import batch_scores

            if spec.name in _LOCKSTEP:
                record["robust"] = batch_scores(lambda scenarios: _lockstep_costs(spec.name, scenarios))
            else:
                record["robust"] = batch_scores(lambda scenarios: [episode(s)["cost"] for s in scenarios])
        return record

    def entry_modules(self, spec) -> tuple[str, ...]:
        robust = ("leaderboard.robust",) if spec.robust_scores else ()
        process = ("thermal_env.process_file",) if spec.process else ()
        return (type(self).__module__, "baselines.model_based", *robust, *process)

    def expected_cost(self, spec, context: RunContext) -> float:
        episodes = len(set(MODES) | set(RESPONSE_MODES)) + (robust_episodes() if spec.robust_scores else 0)
        return episodes * _EPISODE_S
