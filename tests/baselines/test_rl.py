"""RL agents: recipes from the YAML files, tiny trainings saved and reloaded bit for bit, the
leaderboard's RL runs, the train-rl command, and RL Zoo reading the same files."""

import json
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines import rl  # noqa: E402
from thermal_env import MODES  # noqa: E402


def test_recipes_come_from_the_yaml_files():
    for name, (algo, env_id) in rl.AGENTS.items():
        r = rl.recipe(name)
        entry = rl.read_hyperparams(algo, env_id)
        assert r.algo == algo and r.n_envs == entry["n_envs"] == 50
        assert r.budget_episodes == round(entry["n_timesteps"] / r.env_config.steps_per_episode)
        assert r.hyperparams["gamma"] == entry["gamma"] and "n_envs" not in r.hyperparams
        assert r.env_kwargs()["observation"] == "markov"
    assert rl.snapshot_budgets(rl.recipe("ppo_heater")) == [600, 3000, 10000]
    assert rl.snapshot_budgets(rl.recipe("sac_heater")) == [600]


def test_bad_recipes_name_the_parameter():
    with pytest.raises(ValueError, match="agent must be one of"):
        rl.recipe("dqn_heater")
    with pytest.raises(ValueError, match="budget_episodes must be a positive multiple of n_envs = 50"):
        rl.recipe("ppo_heater", budget_episodes=610)


def test_the_gains_agents_reach_the_search_box_and_cohen_coon():
    from baselines.tuning_rules import cohen_coon
    from baselines.zoo import residual_gains, wide_gains
    from thermal_env import GainSet

    lower, upper = GainSet.bounds()
    wide = wide_gains()
    np.testing.assert_allclose(wide[:3] - wide[5:], lower[:3])  # phi = -1: the box's lower corner
    np.testing.assert_allclose(wide[:3] + wide[5:], upper[:3])
    residual = residual_gains()
    np.testing.assert_allclose(residual[:3], cohen_coon().to_array()[:3])
    np.testing.assert_allclose(residual[5:], 0.5 * residual[:3])


@pytest.mark.slow
def test_a_trained_agent_is_saved_and_reloads_to_the_same_episodes(trained):
    recipe, root, info = trained
    assert rl.is_cached(recipe, root)
    assert [c[0] for c in info["curve"]] == [0, 8] and info["env_steps_per_s"] > 0
    assert [c[0] for c in info["train_costs"]] == [4, 8]
    agent = rl.load(recipe, 8, root)
    assert agent.info["curve"][-1][1] == rl.evaluate_agent(agent, "nominal")["cost"]  # the curve's last point
    # a batch of observations goes through torch's matmul in another order than one row: the last bits differ
    many = [m["cost"] for m in rl.evaluate_agent_many(agent, MODES)]
    np.testing.assert_allclose(many, [rl.evaluate_agent(agent, mode)["cost"] for mode in MODES], rtol=1e-6)
    with pytest.raises(ValueError, match="no snapshot at 600 episodes"):
        rl.load(recipe, 600, root)


def test_an_interrupted_training_leaves_nothing(tmp_path, monkeypatch):
    def ctrl_c(r, directory, progress):  # a training interrupted after writing part of its files
        (directory / "config.json").write_text("{}")
        raise KeyboardInterrupt

    monkeypatch.setattr(rl, "_train_into", ctrl_c)
    recipe = rl.tiny("ppo_heater")
    with pytest.raises(KeyboardInterrupt):
        rl.train(recipe, tmp_path)
    assert not rl.is_cached(recipe, tmp_path)
    assert list((tmp_path / "ppo_heater").iterdir()) == []


@pytest.mark.slow
def test_sac_trains_on_the_vector_env(tmp_path):
    recipe = rl.tiny("sac_gains_wide")
    info = rl.train(recipe, tmp_path)
    agent = rl.load(recipe, 8, tmp_path)
    assert rl.evaluate_agent(agent)["cost"] == info["curve"][-1][1]


def _predict_and_act_agree(agent):
    rng = np.random.default_rng(0)
    size = agent.model.observation_space.shape[0]
    assert rl._deterministic_actions(agent.model) is not None  # the direct path, not predict
    for n in (1, 16, 200):
        raw = (rng.normal(size=(n, size)) * [10.0, 1.0, 1e3, 50.0, 0.3, *[50.0] * (size - 5)]).astype(np.float32)
        ours = agent.act(raw)
        theirs, _ = agent.model.predict(agent.normalizer.normalize_obs(raw), deterministic=True)
        assert ours.dtype == theirs.dtype and ours.shape == theirs.shape and ours.tobytes() == theirs.tobytes()
        assert agent.act(raw[0]).tobytes() == agent.model.predict(agent.normalizer.normalize_obs(raw[:1]),
                                                                  deterministic=True)[0][0].tobytes()
    assert not agent.model.training


@pytest.mark.slow
def test_the_agents_actions_are_sb3s_predict_to_the_bit(trained, tmp_path):
    recipe, root, _ = trained
    _predict_and_act_agree(rl.load(recipe, 8, root))
    sac = rl.tiny("sac_heater")
    rl.train(sac, tmp_path)
    _predict_and_act_agree(rl.load(sac, 8, tmp_path))


@pytest.mark.slow
def test_a_leaderboard_rl_run_records_every_mode_its_responses_and_its_curve(trained):
    from leaderboard import runner
    from leaderboard.kinds import RESPONSE_MODES

    recipe, root, _ = trained
    spec = runner.RunSpec("rl", "ppo_heater", "ppo_heater@8", 0, 8, options=(("tiny", True),))
    record = runner.execute_run(spec, rl_dir=str(root))
    assert record.ok, record.error
    assert set(record.metrics) == set(MODES) and set(record.trajectories) == set(RESPONSE_MODES)
    agent = rl.load(recipe, 8, root)
    assert record.metrics["drift"] == rl.evaluate_agent(agent, "drift")
    assert record.metrics["nominal"]["cost"] == rl.evaluate_agent(agent, "nominal")["cost"]
    assert record.info["curve"] == [[0, record.info["curve"][0][1]], [8, record.metrics["nominal"]["cost"]]]


@pytest.mark.slow
def test_train_rl_command(trained, capsys):
    from leaderboard.cli import main

    _, root, _ = trained
    assert main(["train-rl", "--tiny", "--agents", "ppo_heater", "--seeds", "1", "--out", str(root), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert list(report) == ["ppo_heater seed 0"] and set(report["ppo_heater seed 0"]["nominal_cost"]) == {"8"}
    assert main(["train-rl", "--agents", "ppo_heaters"]) == 2
    assert "--agents: unknown agents ['ppo_heaters']" in capsys.readouterr().err


def test_missing_rl_extra_names_the_extra():
    code = (
        "import sys; sys.modules['stable_baselines3'] = None\n"
        "from baselines import rl\n"
        "try:\n    rl.train(rl.tiny('ppo_heater'), '/nonexistent')\nexcept ImportError as e:\n    print(e)\n"
        "import baselines, thermal_env; print(baselines.get('simc').kp0 > 0)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "thermal-fopdt-bench[rl]" in out and "True" in out


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_rl_zoo_reads_the_hyperparameter_files(algo, tmp_path):
    pytest.importorskip("rl_zoo3")
    from rl_zoo3.exp_manager import ExperimentManager

    import baselines.zoo  # noqa: F401  (what --gym-packages baselines.zoo imports)

    manager = ExperimentManager(argparse_namespace(), algo, "ThermalFOPDTGainsWide-v0", str(tmp_path), n_timesteps=1,
                                config=str(rl.HYPERPARAMS_DIR / f"{algo}.yml"), verbose=0, n_eval_envs=1)
    hyperparams, _ = manager.read_hyperparameters()
    assert hyperparams["gamma"] == 0.995 and hyperparams["n_envs"] == 50
    assert hyperparams == rl.read_hyperparams(algo, "ThermalFOPDTGainsWide-v0")


def argparse_namespace():
    import argparse

    return argparse.Namespace()


def test_the_leaderboard_plans_five_seeds_of_every_agent_at_each_saved_budget():
    from leaderboard import plan

    specs = plan.rl_specs([0, 1, 2, 3, 4], robust_scores=True)
    # PPO at 600 and 3 000 episodes (the heater agent at 10 000 too), SAC at 600
    assert len(specs) == 3 * 5 * 2 + 5 + 3 * 5
    assert {s.label for s in specs if s.name == "ppo_heater"} == {"ppo_heater@600", "ppo_heater@3000", "ppo_heater@10000"}
    scored = {(s.name, s.budget) for s in specs if s.robust_scores}
    largest = {a: max(rl.snapshot_budgets(rl.recipe(a))) for a in rl.AGENTS}
    assert scored == set(largest.items()) and largest["ppo_heater"] == 10000 and largest["ppo_gains_wide"] == 3000
    assert all(s.kind == "rl" and s.track == "main" for s in specs)
