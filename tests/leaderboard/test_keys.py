"""Run keys and agent keys follow what a run executes (leaderboard.keys, baselines.rl.AgentRecipe.digest);
``trained`` is the session's tiny PPO agent (conftest.py)."""

import importlib
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import baselines
import optimizers
import thermal_env
from leaderboard import keys, kinds, runner
from leaderboard.records import RunSpec
from leaderboard.store import RunStore
from thermal_env import provenance

ROOT = Path(__file__).resolve().parents[2]

#: One run of each gain-set shape: analysed (margins, robust scores) or not.
GAIN_SET_SPECS = (RunSpec("optimizer", "pso", "pso", 0, 40, robust_scores=True),
                  RunSpec("optimizer", "cmaes", "cmaes", 0, 40, track="long"),
                  RunSpec("optimizer", "lmpso", "lmpso", 0, 40, objective="robust", track="robust", robust_scores=True),
                  RunSpec("baseline", "simc", "simc", robust_scores=True))


def _clear_caches() -> None:
    provenance._file_digest.cache_clear()
    provenance._imported_modules.cache_clear()
    keys._closure.cache_clear()
    keys._digests.cache_clear()
    from baselines import rl

    rl._fingerprint.cache_clear()


@pytest.fixture
def edit(tmp_path, monkeypatch):
    """``edit(module, old, new)``: the keys now see ``module``'s source with ``old`` replaced by ``new``."""
    real = provenance.source_path
    edited: dict[str, Path] = {}

    def apply(module: str, old: str, new: str) -> None:
        source = real(module).read_text()
        assert old in source, (module, old)
        path = tmp_path / f"{module}.py"
        path.write_text(source.replace(old, new, 1))
        edited[module] = path
        _clear_caches()

    monkeypatch.setattr(provenance, "source_path", lambda module: edited.get(module) or real(module))
    yield apply
    _clear_caches()


def _keys(specs):
    return [spec.key() for spec in specs]


def _agent_keys():
    from baselines import rl

    return [rl.recipe(name).digest() for name in rl.AGENTS]


@pytest.mark.parametrize("module, old, new", [
    ("thermal_env.vector", "\nclass ", "\nUNUSED = 1\n\n\nclass "),  # the vector env
    ("thermal_env.rollout", "\ndef ", "\nUNUSED = 1\n\n\ndef "),  # the policy rollouts
    ("leaderboard.report", "\ndef ", "\nUNUSED = 1\n\n\ndef "),  # a report module
    ("leaderboard.runner", "worker processes died", "the worker processes died"),  # the pool code's message
    ("leaderboard.records", "\ndef ", "\nUNUSED = 1\n\n\ndef "),  # the record type
    ("thermal_env.kernel", '"""', '"""A docstring changed. '),  # a docstring of the kernel itself
    ("optimizers.swarm", "import numpy as np", "import numpy as np  # a comment"),
])
def test_an_edit_the_gain_set_runs_do_not_execute_recomputes_none_of_them(edit, module, old, new):
    before = _keys(GAIN_SET_SPECS)
    edit(module, old, new)
    assert _keys(GAIN_SET_SPECS) == before


def test_the_deployable_controller_is_in_the_keys_of_the_runs_whose_margins_use_it(edit):
    before = _keys(GAIN_SET_SPECS)
    edit("thermal_env.controller", "\nclass ", "\nUNUSED = 1\n\n\nclass ")
    after = _keys(GAIN_SET_SPECS)
    # the long-track run computes no margins; the others linearise the controller for them
    assert [a == b for a, b in zip(before, after, strict=True)] == [False, True, False, False]


def test_editing_pso_recomputes_exactly_the_optimisers_defined_in_it_or_derived_from_it(edit):
    from optimizers.pso import PSO

    specs = [RunSpec("optimizer", name, name, 0, 40, track="long") for name in optimizers.available()]
    before = _keys(specs)
    edit("optimizers.pso", "\nclass ", "\nUNUSED = 1\n\n\nclass ")
    changed = {spec.name for spec, a, b in zip(specs, before, _keys(specs), strict=True) if a != b}
    expected = {name for name in optimizers.available()
                if issubclass(optimizers.get(name), PSO) or optimizers.get(name).__module__ == "optimizers.pso"}
    assert changed == expected == {"pso", "pso_constriction"}


def test_editing_the_margins_retrains_no_agent_and_recomputes_the_analysed_runs(edit):
    agents, runs = _agent_keys(), _keys(GAIN_SET_SPECS)
    edit("thermal_env.margins", "\ndef ", "\nUNUSED = 1\n\n\ndef ")
    assert _agent_keys() == agents
    assert [a == b for a, b in zip(runs, _keys(GAIN_SET_SPECS), strict=True)] == [False, True, False, False]


def test_a_refactoring_of_the_env_retrains_nothing_and_a_changed_reward_retrains_the_agents_it_rewards(edit, monkeypatch):
    from baselines import rl

    agents = _agent_keys()
    edit("thermal_env.env", "\nclass ", "\nUNUSED = 1\n\n\nclass ")
    edit("thermal_env.loop", '"""', '"""Reworded. ')
    assert _agent_keys() == agents  # the source changed, the behaviour did not
    for module in (thermal_env.env, thermal_env.vector):
        monkeypatch.setattr(module, "REWARD_SCALE", 2e4)  # the scale of the cost reward only
    _clear_caches()
    changed = _agent_keys()
    by_cost = [rl.recipe(name).env_config.reward == "cost" for name in rl.AGENTS]
    assert any(by_cost) and not all(by_cost)  # the gains agents' reward is the cost, the heater agents' is not
    assert all((a != b) == cost for a, b, cost in zip(agents, changed, by_cost, strict=True))


def test_the_training_code_and_libraries_are_in_the_agent_key(edit, monkeypatch):
    from baselines import rl

    agents = _agent_keys()
    edit("baselines.sb3_vec_env", "\nclass ", "\nUNUSED = 1\n\n\nclass ")
    assert all(a != b for a, b in zip(agents, _agent_keys(), strict=True))
    assert rl.why_not_cached(rl.recipe("ppo_heater"), ROOT / "results" / "rl") == "code changed: baselines.sb3_vec_env"
    provenance._versions.cache_clear()
    real = provenance.importlib.metadata.version
    monkeypatch.setattr(provenance.importlib.metadata, "version", lambda d: "9.9" if d == "torch" else real(d))
    try:
        assert "torch" in rl.why_not_cached(rl.recipe("ppo_heater"), ROOT / "results" / "rl")
    finally:
        monkeypatch.undo()
        provenance._versions.cache_clear()


def test_the_committed_agents_are_saved_for_this_checkout():
    from baselines import rl

    if not (ROOT / "results" / "rl").is_dir():
        pytest.skip("no committed agents in this checkout")
    for name in rl.AGENTS:
        for seed in rl.SEEDS:
            assert rl.why_not_cached(rl.recipe(name, seed), ROOT / "results" / "rl") == "", (name, seed)


def test_a_record_holds_the_environment_and_its_key_covers_its_kinds_libraries():
    spec = RunSpec("optimizer", "cmaes", "cmaes", 0, 40, track="long")
    record = runner.execute_run(spec)
    assert record.ok, record.error
    assert list(record.versions) == list(keys.RECORDED_LIBRARIES)  # what runs.csv reports
    assert set(record.provenance["libraries"]) == {"numpy", "numba", "cma"}
    assert record.provenance["code"] == provenance.module_digests(keys.executed_modules(spec))
    assert "optimizers.registry" not in record.provenance["code"] and "thermal_env" not in record.provenance["code"]
    assert record.key == spec.key()
    assert keys.explain(record.provenance, {**record.provenance, "libraries": {"numpy": "0", "numba": "0", "cma": "0"}})


def _traced_files(call) -> set[Path]:
    """The project's source files whose functions ``call`` executes (every thread)."""
    seen: set[str] = set()

    def profile(frame, event, arg):
        if event == "call":
            seen.add(frame.f_code.co_filename)

    sys.setprofile(profile)
    threading.setprofile(profile)
    try:
        call()
    finally:
        sys.setprofile(None)
        threading.setprofile(None)
    files = {Path(f).resolve() for f in seen if f.endswith(".py")}
    return {f for f in files if f.is_relative_to(ROOT) and f.parts[len(ROOT.parts)] in kinds.PROJECT_PACKAGES}


def _allowed_files(spec) -> set[Path]:
    modules = [*keys.executed_modules(spec), *keys.NOT_IN_KEYS]
    inits = {p.resolve() for package in kinds.PROJECT_PACKAGES for p in (ROOT / package).rglob("__init__.py")}
    return {provenance.source_path(m).resolve() for m in modules} | inits


@pytest.mark.parametrize("spec", [
    RunSpec("optimizer", "lmpso", "lmpso", 0, 40, robust_scores=True),
    RunSpec("optimizer", "de", "de", 0, 40, objective="robust", track="robust", robust_scores=True),
    RunSpec("baseline", "cohen_coon", "cohen_coon", robust_scores=True),
    pytest.param(RunSpec("reference", "mpc", "mpc", robust_scores=True), marks=pytest.mark.slow),
], ids=lambda spec: spec.label)
def test_the_key_covers_every_module_a_run_executes(spec, monkeypatch):
    from leaderboard import robust

    small = tuple(thermal_env.scenario_family("perturbed", 2, 5))
    monkeypatch.setattr(robust, "training_set", lambda: small[:1])
    monkeypatch.setattr(robust, "test_set", lambda: small)
    context, kind = runner.context_for(), spec.run_kind
    kind.perform(spec, context)  # compiled and imported before the trace
    executed = _traced_files(lambda: kind.perform(spec, context))
    assert executed and executed <= _allowed_files(spec), sorted(map(str, executed - _allowed_files(spec)))


@pytest.mark.slow
def test_the_key_covers_every_module_an_rl_run_executes(trained, monkeypatch):
    from leaderboard import robust

    small = tuple(thermal_env.scenario_family("perturbed", 2, 5))
    monkeypatch.setattr(robust, "training_set", lambda: small[:1])
    monkeypatch.setattr(robust, "test_set", lambda: small)
    spec = RunSpec("rl", "ppo_heater", "ppo_heater@8", 0, 8, options=(("tiny", True),), robust_scores=True)
    context, kind = runner.context_for(trained[1]), spec.run_kind
    executed = _traced_files(lambda: kind.perform(spec, context))
    assert executed and executed <= _allowed_files(spec), sorted(map(str, executed - _allowed_files(spec)))


def test_the_run_key_sees_a_code_change_of_a_plug_in_optimiser(tmp_path, monkeypatch):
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
    specs = [RunSpec("optimizer", "shrinking", "shrinking", seed, 40, track="long") for seed in (0, 1)]
    store = RunStore(tmp_path / "store")

    def run(text: str):
        source.write_text(text)
        _clear_caches()  # a new process would see the file afresh
        module = importlib.reload(importlib.import_module("my_optimiser"))
        optimizers.register("shrinking", module.Shrinking)
        return runner.run_all(specs, store, progress=False)

    try:
        first = run(body + "\nSCALE = 0.5\n")
        assert first.reused == 0
        assert "my_optimiser" in first.records[0].provenance["code"]
        documented = body.replace("A plug-in optimiser.", "A plug-in optimiser, documented.")
        assert run(documented + "\nSCALE = 0.5  # a comment\n").reused == 2  # comments and docstrings do not count
        changed = run(body + "\nSCALE = 0.25\n")
        assert changed.reused == 0  # recomputed, not served from the store
        assert [r.history[-1] for r in changed.records] != [r.history[-1] for r in first.records]
    finally:
        optimizers.registry._REGISTERED.clear()
        _clear_caches()


def test_a_plug_in_run_kind_is_performed_keyed_and_shown_by_its_own_object(tmp_path, monkeypatch):
    class Constant(kinds.RunKind):
        """A gain-set kind that scores one fixed gain set."""

        name, order, gain_set = "constant", 5, True

        def perform(self, spec, context):
            gains = thermal_env.DEFAULT_GAINS.to_array()
            return {"gains": gains.tolist(), "metrics": {m: thermal_env.evaluate(gains, m) for m in thermal_env.MODES}}

        def entry_modules(self, spec):
            return ("thermal_env.evaluate",)

    monkeypatch.setitem(kinds._table(), "constant", Constant())
    spec = RunSpec("constant", "default", "default_gains")
    outcome = runner.run_all([spec], RunStore(tmp_path / "store"), progress=False)
    record = outcome.records[0]
    assert record.ok and record.metrics["nominal"] == thermal_env.evaluate(thermal_env.DEFAULT_GAINS, "nominal")
    assert "constant" in kinds.gain_set_kinds() and kinds.available()[-1] == "constant"
    assert "thermal_env.kernel" in record.provenance["code"]
    with pytest.raises(ValueError, match="unknown run kind 'nope'"):
        kinds.get("nope")


def test_the_registries_are_never_in_a_key():
    for spec in GAIN_SET_SPECS:
        modules = keys.executed_modules(spec)
        assert not set(modules) & {"optimizers.registry", "optimizers", "baselines", "thermal_env", "leaderboard.kinds"}
        assert "leaderboard.runner" not in modules and "leaderboard.report" not in modules
    assert np.isfinite(kinds.get("optimizer").expected_cost(GAIN_SET_SPECS[0], runner.context_for()))
    assert baselines.rule("simc").__module__ in keys.executed_modules(GAIN_SET_SPECS[3])


@pytest.mark.slow  # the session's tiny trained agent
def test_the_agent_key_holds_the_training_code_libraries_and_env_and_a_changed_recipe_is_not_cached(trained):
    from baselines import rl
    from thermal_env.fingerprint import behaviour_fingerprint
    from thermal_env.provenance import library_versions, module_digests

    recipe, root, _ = trained
    provenance_of = recipe.as_dict()["provenance"]
    assert provenance_of["code"] == module_digests(["baselines.rl", "baselines.sb3_vec_env"])
    assert provenance_of["libraries"] == library_versions(["stable-baselines3", "torch", "gymnasium", "numpy"])
    assert provenance_of["env_fingerprint"] == behaviour_fingerprint(recipe.n_envs, recipe.env_kwargs())
    assert rl.why_not_cached(recipe, root) == ""
    changed = rl.tiny("ppo_heater")
    changed.hyperparams["learning_rate"] = 5e-4  # the YAML has 1e-3
    assert not rl.is_cached(changed, root) and rl.why_not_cached(changed, root) == "hyperparams changed"
