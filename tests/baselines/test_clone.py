"""DAgger clones (baselines.clone): the experts in the agents' action spaces, the MPC labelling beside
a learner, a tiny training saved and reloaded, and the clone run kind's key."""

import dataclasses
import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="the clones need the [rl] extra")

from baselines import clone  # noqa: E402
from baselines.zoo import AGENT_ENVS, wide_gains  # noqa: E402
from thermal_env import evaluate, evaluate_policy, provenance  # noqa: E402


def _one_sample(config):
    """The agent interface with a decision every 0.1 s sample, as ``evaluate``'s fuzzy engine decides."""
    return dataclasses.replace(config, control_interval_s=None)


def test_the_fuzzy_expert_driving_the_gains_env_reproduces_evaluate_of_its_gain_set():
    """On base gains whose box holds every gain the expert asks for, the mapping is exact: the
    env applies the tuned fuzzy PID's gains, and its cost is evaluate's."""
    base = wide_gains()
    base[5:8] *= 2.0  # phi = +-1 reaching twice the search box: nothing clips
    config = _one_sample(dataclasses.replace(AGENT_ENVS["ThermalFOPDTGainsWide-v0"], gains=base))
    tuned = clone.EXPERT_GAINS.to_array()
    clipped = []

    def expert(obs):
        action, clip = clone.fuzzy_expert_actions(obs[None], tuned, base)
        clipped.append(clip.any())
        return action[0]

    got = evaluate_policy(expert, "nominal", config=config)["cost"]
    assert not any(clipped)
    np.testing.assert_allclose(got, evaluate(clone.EXPERT_GAINS, "nominal")["cost"], rtol=1e-9)


@pytest.mark.parametrize("env_id", ["ThermalFOPDTGainsResidual-v0", "ThermalFOPDTGainsWide-v0"])
def test_the_fuzzy_expert_applies_the_tuned_gains_wherever_the_agents_box_reaches_them(env_id):
    base = AGENT_ENVS[env_id].gains
    tuned = clone.EXPERT_GAINS.to_array()
    rng = np.random.default_rng(3)
    obs = np.zeros((2000, 35), dtype=np.float32)
    obs[:, 0] = rng.uniform(-100.0, 100.0, 2000)
    obs[:, 1] = rng.uniform(-2.0, 2.0, 2000)
    action, clipped = clone.fuzzy_expert_actions(obs, tuned, base)
    phi = np.array([clone.FuzzyPIDPolicy(tuned)(o) for o in obs], dtype=float)
    wanted = np.maximum(0.0, tuned[:3] + tuned[5:8] * phi)
    applied = np.maximum(0.0, base[:3] + base[5:8] * action)
    np.testing.assert_allclose(applied[~clipped], wanted[~clipped], rtol=1e-12, atol=1e-12)
    assert np.all(np.abs(action) <= 1.0)
    # where it clips, the agent gets the box's nearest gain
    assert np.all(np.abs(action[clipped]) == 1.0)


def test_the_fuzzy_expert_rejects_base_gains_without_authority():
    base = wide_gains()
    base[6] = 0.0
    with pytest.raises(ValueError, match="output scalings"):
        clone.fuzzy_expert_actions(np.zeros((1, 35)), clone.EXPERT_GAINS.to_array(), base)


def test_the_mpc_expert_driving_the_heater_env_through_the_labelling_reproduces_the_reference_mpc():
    from baselines.model_based import NOMINAL_PLANT, HeaterPolicy, LinearMPC, MPCSettings, reference_policy

    r = clone.recipe("clone_mpc_heater", lanes=2, noise_levels=(0.0,))
    import gymnasium as gym

    venv = gym.make_vec("ThermalFOPDT-v0", num_envs=2, vectorization_mode="vector_entry_point", config=r.env_config)
    data = clone._rollout(r, venv, clone.make_expert(r), None, 1.0, np.random.default_rng(0))
    interval = r.env_config.control_interval_s  # the heater agents' decisions: the MPC moves as often
    policy = HeaterPolicy(LinearMPC(NOMINAL_PLANT, MPCSettings(interval_s=interval)))
    reference = evaluate_policy(policy, "nominal", config=r.env_config)["cost"]
    assert data["costs"].tolist() == [reference, reference]
    if interval == reference_policy("mpc")[1]:  # the reference MPC itself
        assert reference == evaluate_policy(reference_policy("mpc")[0], "nominal", action_type="heater",
                                            control_interval_s=interval)["cost"]
    steps, size = r.env_config.steps_per_episode, venv.single_observation_space.shape[0]
    assert data["obs"].shape == (2 * steps, size) and data["labels"].shape == (2 * steps, 1)


def test_bad_recipes_name_the_parameter():
    with pytest.raises(ValueError, match="clone must be one of"):
        clone.recipe("clone_lqr_heater")
    with pytest.raises(ValueError, match="beta_decay must be in"):
        clone.recipe("clone_mpc_heater", beta_decay=1.5)
    with pytest.raises(ValueError, match="noise_levels must be"):
        clone.recipe("clone_mpc_heater", noise_levels=(-0.1,))


def test_the_recipes_use_the_agents_policy_and_env():
    for name, (expert, env_id) in clone.CLONES.items():
        r = clone.recipe(name)
        assert r.env_config == AGENT_ENVS[env_id] and r.policy_kwargs["net_arch"] == [64, 64]
        assert bool(r.expert_gains) == (expert == "fuzzy")
        assert json.loads(json.dumps(r.as_dict())) == r.as_dict()


@pytest.fixture(scope="module")
def tiny_clone(tmp_path_factory):
    root = tmp_path_factory.mktemp("clones")
    r = clone.tiny("clone_fuzzy_gains_residual", seed=1)
    info = clone.train(r, root)
    return r, root, info


@pytest.mark.slow
def test_a_tiny_clone_trains_saves_and_reloads_as_an_agent(tiny_clone):
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.vec_env import VecNormalize

    from baselines import rl

    r, root, info = tiny_clone
    assert clone.is_cached(r, root) and [p["iteration"] for p in info["curve"]] == [0, 1]
    assert info["curve"][1]["samples"] == 2 * info["curve"][0]["samples"] == 2 * r.lanes * 1000
    agent = clone.load(r, root=root)
    assert type(agent.model) is ActorCriticPolicy and isinstance(agent.normalizer, VecNormalize)
    assert [m.out_features for m in agent.model.mlp_extractor.policy_net if hasattr(m, "out_features")] == [64, 64]
    assert agent.info["curve"][-1]["cost"] == rl.evaluate_agent(agent, "nominal")["cost"]  # the same network, reloaded
    again = clone.tiny("clone_fuzzy_gains_residual", seed=1)
    assert clone.why_not_cached(again, root) == ""
    changed = dataclasses.replace(again, epochs=3)
    assert "epochs changed" in clone.why_not_cached(changed, root)


@pytest.mark.slow
def test_the_clone_run_kind_evaluates_a_saved_clone_on_every_mode(tiny_clone):
    from leaderboard.kinds.base import RunContext
    from leaderboard.records import RunSpec
    from thermal_env import MODES

    r, root, info = tiny_clone
    spec = RunSpec("clone", r.name, f"{r.name}@8", r.seed, 8, options=(("tiny", True),))
    assert spec.run_kind.saved(spec, RunContext(root))
    record = spec.run_kind.perform(spec, RunContext(root))
    assert set(record["metrics"]) == set(MODES)
    assert record["metrics"]["nominal"]["cost"] == info["curve"][-1]["cost"]


@pytest.fixture
def edit(tmp_path, monkeypatch):
    """``edit(module, old, new)``: the keys now see ``module``'s source with ``old`` replaced by ``new``."""
    from leaderboard import keys

    real = provenance.source_path
    edited = {}

    def clear():
        provenance._file_digest.cache_clear()
        provenance._imported_modules.cache_clear()
        keys._closure.cache_clear()
        keys._digests.cache_clear()

    def apply(module, old, new):
        source = real(module).read_text()
        assert old in source, (module, old)
        path = tmp_path / f"{module}.py"
        path.write_text(source.replace(old, new, 1))
        edited[module] = path
        clear()

    monkeypatch.setattr(provenance, "source_path", lambda module: edited.get(module) or real(module))
    yield apply
    clear()


def test_the_clone_runs_key_changes_with_the_clones_code_and_not_with_its_docstring(edit):
    from leaderboard.records import RunSpec

    spec = RunSpec("clone", "clone_mpc_heater", "clone_mpc_heater@256", 0, 256)
    before, digest = spec.key(), clone.recipe("clone_mpc_heater").digest()
    edit("baselines.clone", '"""Cloned bounds', '"""Cloned bounds, a docstring edited')
    assert spec.key() == before and clone.recipe("clone_mpc_heater").digest() == digest
    edit("baselines.clone", "\ndef recipe(", "\nUNUSED = 1\n\n\ndef recipe(")
    assert spec.key() != before and clone.recipe("clone_mpc_heater").digest() != digest


def test_the_leaderboard_plans_every_clone_and_seed_beside_the_rl_agents():
    from leaderboard import plan

    specs = plan.clone_specs([0, 1, 2, 3, 4], robust_scores=True)
    assert len(specs) == 3 * 5 and all(s.kind == "clone" and s.robust_scores and s.track == "main" for s in specs)
    r = clone.recipe("clone_mpc_heater")
    assert {s.label for s in specs if s.name == "clone_mpc_heater"} == {f"clone_mpc_heater@{r.lanes * r.iterations}"}
    tiny = plan.clone_specs([0], tiny=True)
    assert all(dict(s.options) == {"tiny": True} and not s.robust_scores for s in tiny)
    with_rl = plan.build_specs(seeds=[0], budget=40, optimizer_names=["pso"], include_baselines=False, include_beta=False,
                               include_elite=False, include_references=False, rl_seeds=[0])
    assert {s.kind for s in with_rl} == {"optimizer", "rl", "clone"}
    without = plan.build_specs(seeds=[0], budget=40, optimizer_names=["pso"], include_baselines=False, include_rl=False,
                               include_beta=False, include_elite=False, include_references=False)
    assert "clone" not in {s.kind for s in without}


def test_train_clone_dry_run_names_what_it_would_train(tmp_path, capsys):
    from leaderboard.cli import main

    assert main(["train-clone", "--dry-run", "--seeds", "1", "--clones", "clone_mpc_heater", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "clone_mpc_heater seed 0: train (not saved in" in out and "0 of 1 clones reused, 1 to train" in out
    assert main(["train-clone", "--dry-run", "--clones", "clone_lqr"]) == 2
    assert "--clones: unknown ['clone_lqr']" in capsys.readouterr().err


@pytest.mark.slow
def test_the_key_covers_every_module_a_clone_run_executes(tiny_clone, monkeypatch):
    from leaderboard import robust, runner
    from leaderboard.records import RunSpec
    from tests.leaderboard.test_keys import _allowed_files, _traced_files
    from thermal_env import scenario_family

    small = tuple(scenario_family("perturbed", 2, 5))
    monkeypatch.setattr(robust, "training_set", lambda: small[:1])
    monkeypatch.setattr(robust, "test_set", lambda: small)
    r, root, _ = tiny_clone
    spec = RunSpec("clone", r.name, f"{r.name}@8", r.seed, 8, options=(("tiny", True),), robust_scores=True)
    context, kind = runner.context_for(root), spec.run_kind
    executed = _traced_files(lambda: kind.perform(spec, context))
    assert executed and executed <= _allowed_files(spec), sorted(map(str, executed - _allowed_files(spec)))


def test_the_committed_clones_are_saved_for_this_checkout():
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "results" / "rl"
    if not (root / "clone_mpc_heater").is_dir():
        pytest.skip("no committed clones in this checkout")
    for name in clone.CLONES:
        for seed in clone.SEEDS:
            assert clone.why_not_cached(clone.recipe(name, seed), root) == "", (name, seed)


@pytest.mark.slow
def test_the_rl_section_lists_the_clones_beside_the_agents(tiny_clone, tmp_path):
    import pandas as pd

    from leaderboard import rl_report, runner
    from leaderboard.records import RunSpec
    from leaderboard.results import Results
    from leaderboard.store import RunStore
    from leaderboard.tables import comparisons

    r, root, _ = tiny_clone
    specs = [RunSpec("optimizer", "lmpso", "lmpso", seed, 20) for seed in (0, 1)]
    specs.append(RunSpec("clone", r.name, f"{r.name}@8", r.seed, 8, options=(("tiny", True),)))
    outcome = runner.run_all(specs, RunStore(tmp_path / "store"), rl_dir=str(root), progress=False)
    results = Results.of(outcome.records)
    paired = pd.concat([comparisons(results.runs), comparisons(results.runs, kind="clone")], ignore_index=True)
    md = "\n".join(rl_report.rl_section(results, paired))
    assert "## RL agents" in md and "Rows `clone_*` are the cloned bounds" in md
    assert "| clone_fuzzy_gains_residual | 8 | 1 |" in md
