"""Clone runs: a saved (or freshly trained) DAgger clone of ``baselines.clone``, the agents' policy
class imitating an expert (the MPC, the best-known tuned fuzzy PID): a bound on what that class
reaches on the agents' observation."""

from __future__ import annotations

import importlib.util

from .base import RunContext, RunKind
from .policy import policy_episodes

__all__ = ["CloneKind"]

#: Seconds of training per DAgger episode (measured on a loaded 2-core machine: the MPC's QP per
#: lane and step dominates) and per evaluated episode in lockstep, for the progress display.
_TRAIN_EPISODE_S = 0.5
_EVAL_EPISODE_S = 0.15


def _has_sb3() -> bool:
    return importlib.util.find_spec("stable_baselines3") is not None


class CloneKind(RunKind):
    """A DAgger clone evaluated deterministically, as an RL agent is; trained first if none of its key is saved.

    Its key covers the clone's own key (``baselines.clone.CloneRecipe.digest``: the recipe and
    expert, the code of ``baselines.clone``, ``baselines.model_based`` and ``baselines.rl``, the
    libraries and the training env's behaviour fingerprint).
    """

    name = "clone"
    order = 3  # beside the RL agents: the tables sort the two kinds together by name
    libraries = ("numpy", "numba", "gymnasium", "stable-baselines3", "torch")

    @staticmethod
    def recipe(spec):
        """The :class:`baselines.clone.CloneRecipe` of ``spec`` (``options`` may ask for the tiny one)."""
        from baselines import clone

        return clone.tiny(spec.name, spec.seed) if dict(spec.options).get("tiny") else clone.recipe(spec.name, spec.seed)

    def perform(self, spec, context: RunContext) -> dict:
        from baselines import clone, rl
        from optimizers.isolation import GLOBAL_RANDOM_LOCK

        recipe = self.recipe(spec)
        with GLOBAL_RANDOM_LOCK:  # as RLKind: torch's global generator is touched while a clone is built
            agent = clone.load_or_train(recipe, context.rl_dir, progress=context.progress)
            record = policy_episodes(lambda mode: rl.agent_trajectory(agent, mode), lambda mode: rl.evaluate_agent(agent, mode))
            if spec.robust_scores:
                from leaderboard.robust import batch_scores

                record["robust"] = batch_scores(lambda scenarios: [m["cost"] for m in rl.evaluate_agent_many(agent, scenarios)])
        info = agent.info
        record["info"] = {"train_seconds": info["train_seconds"], "expert_cost": info["expert_cost"],
                          "clip_fraction": info["clip_fraction"],
                          "curve": [[p["iteration"], p["cost"]] for p in info["curve"]]}
        return record

    def entry_modules(self, spec) -> tuple[str, ...]:
        robust = ("leaderboard.robust",) if spec.robust_scores else ()
        return (type(self).__module__, "baselines.clone", "baselines.rl", "baselines.model_based", "thermal_env.vector",
                *robust)

    def dependencies(self, spec) -> dict:
        if not _has_sb3():
            return {"clone": "no 'rl' extra"}
        return {"clone": self.recipe(spec).digest()}

    def saved(self, spec, context: RunContext) -> bool:
        """Whether the clone of ``spec`` is saved in ``context.rl_dir`` for its current key."""
        if not _has_sb3():
            return False
        from baselines import clone

        return clone.is_cached(self.recipe(spec), context.rl_dir)

    def runs_here(self, spec, context: RunContext) -> bool:
        return context.distributed or not (dict(spec.options).get("tiny") or self.saved(spec, context))

    def announce(self, spec, context: RunContext) -> str | None:
        if not _has_sb3() or self.saved(spec, context):
            return None
        recipe = self.recipe(spec)
        return (f"training the clone {recipe.name} seed {recipe.seed} (DAgger, {recipe.iterations} iterations of "
                f"{recipe.lanes} episodes; not saved in {context.rl_dir}; 'thermal-bench train-clone --jobs 2' trains "
                "them all, two at a time)")

    def expected_cost(self, spec, context: RunContext) -> float:
        from .base import robust_episodes

        episodes = 4 + (robust_episodes() if spec.robust_scores else 0)
        if self.saved(spec, context):
            return episodes * _EVAL_EPISODE_S
        recipe = self.recipe(spec)
        return episodes * _EVAL_EPISODE_S + recipe.lanes * recipe.iterations * _TRAIN_EPISODE_S
