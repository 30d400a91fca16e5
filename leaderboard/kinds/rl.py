"""RL runs: a saved (or freshly trained) agent of ``baselines.rl`` at one budget of training episodes."""

from __future__ import annotations

import importlib.util

from .base import RunContext, RunKind, robust_episodes
from .policy import policy_episodes

__all__ = ["RLKind"]

#: Seconds per training episode (PPO 0.04-0.11 s, SAC 0.26-0.28 s measured on 2 cores) and per
#: evaluated episode in lockstep, for the progress display.
_TRAIN_EPISODE_S = 0.1
_EVAL_EPISODE_S = 0.15


def _has_sb3() -> bool:
    return importlib.util.find_spec("stable_baselines3") is not None


class RLKind(RunKind):
    """An RL agent evaluated deterministically; trained first if no agent of its key is saved.

    Its key covers the agent's own key (``baselines.rl.AgentRecipe.key``: the recipe, the
    training code, the training libraries and the behaviour fingerprint of its training env), so
    a retrained agent is evaluated again and an unchanged one is not.
    """

    name = "rl"
    order = 3
    libraries = ("numpy", "numba", "gymnasium", "stable-baselines3", "torch")

    @staticmethod
    def recipe(spec):
        """The :class:`baselines.rl.AgentRecipe` of ``spec`` (``options`` may ask for the tiny one)."""
        from baselines import rl

        return rl.tiny(spec.name, spec.seed) if dict(spec.options).get("tiny") else rl.recipe(spec.name, spec.seed)

    def perform(self, spec, context: RunContext) -> dict:
        from baselines import rl
        from optimizers.isolation import GLOBAL_RANDOM_LOCK

        recipe = self.recipe(spec)
        # stable-baselines3 seeds numpy's and torch's global generators: never beside a thread
        # that holds a private global state (optimizers.isolation).
        with GLOBAL_RANDOM_LOCK:
            agent = rl.load_or_train(recipe, spec.budget, context.rl_dir, progress=context.progress)
            record = policy_episodes(lambda mode: rl.agent_trajectory(agent, mode), lambda mode: rl.evaluate_agent(agent, mode))
            if spec.robust_scores:
                from leaderboard.robust import batch_scores

                record["robust"] = batch_scores(lambda scenarios: [m["cost"] for m in rl.evaluate_agent_many(agent, scenarios)])
        info = agent.info
        record["info"] = {"train_seconds": info["train_seconds"], "env_steps_per_s": info["env_steps_per_s"],
                          "curve": [c for c in info["curve"] if c[0] <= spec.budget],
                          "train_costs": [c for c in info["train_costs"] if c[0] <= spec.budget]}
        return record

    def entry_modules(self, spec) -> tuple[str, ...]:
        robust = ("leaderboard.robust",) if spec.robust_scores else ()
        # the vector env: the agent's cache check plays its training env for the fingerprint
        # (reached through gym.make_vec's registered entry point, which no import names)
        return (type(self).__module__, "baselines.rl", "thermal_env.vector", *robust)

    def dependencies(self, spec) -> dict:
        if not _has_sb3():
            return {"agent": "no 'rl' extra"}
        return {"agent": self.recipe(spec).digest()}

    def saved(self, spec, context: RunContext) -> bool:
        """Whether the agent of ``spec`` is saved in ``context.rl_dir`` for its current key."""
        if not _has_sb3():
            return False  # no 'rl' extra: the run fails, and its record says why
        from baselines import rl

        return rl.is_cached(self.recipe(spec), context.rl_dir)

    def runs_here(self, spec, context: RunContext) -> bool:
        # A Dask worker may not hold the agent files; an agent to train shows its progress here,
        # except the few-second tiny ones (tests, --quick), which train on the worker processes.
        return context.distributed or not (dict(spec.options).get("tiny") or self.saved(spec, context))

    def announce(self, spec, context: RunContext) -> str | None:
        if not _has_sb3() or self.saved(spec, context):
            return None
        recipe = self.recipe(spec)
        return (f"training the RL agent {recipe.name} seed {recipe.seed} ({recipe.budget_episodes:,} episodes; "
                f"not saved in {context.rl_dir}; 'thermal-bench train-rl --jobs 2' trains them all, two at a time)")

    def expected_cost(self, spec, context: RunContext) -> float:
        episodes = 4 + (robust_episodes() if spec.robust_scores else 0)
        training = 0.0 if self.saved(spec, context) else self.recipe(spec).budget_episodes * _TRAIN_EPISODE_S
        return episodes * _EVAL_EPISODE_S + training
