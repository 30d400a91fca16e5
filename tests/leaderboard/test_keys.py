"""The keys: what a stored run is looked up by (the code it runs and the library versions), and
the code digest in a saved RL agent's recipe (``trained``: the session's tiny PPO agent)."""

import pytest

import optimizers
from baselines import rl
from leaderboard import runner


def test_the_run_key_sees_a_code_change_of_a_plug_in_optimiser(tmp_path, monkeypatch):
    import importlib
    import sys

    from leaderboard.store import RunStore
    from thermal_env import provenance

    source = tmp_path / "my_optimiser.py"
    body = '''"""A plug-in optimiser."""
import numpy as np
from optimizers import Optimizer


class Shrinking(Optimizer):
    name = "shrinking"

    def _ask(self):
        return self.lower + SCALE * self.width * self.rng.random((self.popsize, self.dim))

    def _tell(self, X, F):
        pass
'''
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sys, "dont_write_bytecode", True)  # no stale .pyc for a file rewritten within a second
    specs = [runner.RunSpec("optimizer", "shrinking", "shrinking", seed, 40) for seed in (0, 1)]
    store = RunStore(tmp_path / "store")

    def run(text: str):
        source.write_text(text)
        provenance._code_digest.cache_clear()  # a new process would see the file afresh
        module = importlib.reload(importlib.import_module("my_optimiser"))
        optimizers.register("shrinking", module.Shrinking)
        return runner.run_all(specs, store, progress=False)

    try:
        first = run(body + "\nSCALE = 0.5\n")
        assert first.reused == 0
        documented = body.replace("A plug-in optimiser.", "A plug-in optimiser, documented.")
        assert run(documented + "\nSCALE = 0.5  # a comment\n").reused == 2  # comments and docstrings do not count
        changed = run(body + "\nSCALE = 0.25\n")
        assert changed.reused == 0  # recomputed, not served from the store
        assert [r["history"][-1] for r in changed.records] != [r["history"][-1] for r in first.records]
    finally:
        optimizers.registry._REGISTERED.clear()
        provenance._code_digest.cache_clear()


def test_the_run_key_holds_every_library_of_the_table():
    from thermal_env.provenance import LIBRARIES

    spec = runner.RunSpec("optimizer", "pso", "pso", 0, 40)
    record = runner.execute_run(spec)
    assert set(record["versions"]) == set(LIBRARIES) >= {"numpy", "numba", "scipy", "cma", "gymnasium", "nevergrad",
                                                          "pyswarms", "stable-baselines3", "torch"}
    assert record["key"] == spec.key() and len(record["code"]) == 12


@pytest.mark.slow
def test_the_recipe_key_holds_the_code_and_a_changed_recipe_is_not_cached(trained):
    from thermal_env.provenance import code_digest

    recipe, root, _ = trained
    assert recipe.as_dict()["code"] == code_digest("thermal_env", "baselines.rl", "baselines.zoo", "baselines.sb3_vec_env")
    changed = rl.tiny("ppo_heater")
    changed.hyperparams["learning_rate"] = 5e-4  # the YAML has 1e-3
    assert not rl.is_cached(changed, root)
