"""PPO: train a few thousand steps, save, reload, evaluate identically; config changes retrain."""

import dataclasses
import subprocess
import sys

import pytest

pytest.importorskip("stable_baselines3")

from baselines.ppo import TINY_CONFIG, PPOConfig, evaluate_agent, load_or_train  # noqa: E402
from thermal_env import evaluate  # noqa: E402


@pytest.mark.parametrize("action_type", ["gains", "heater"])
def test_train_save_reload_evaluate(tmp_path, action_type):
    config = dataclasses.replace(TINY_CONFIG, action_type=action_type)
    trained = load_or_train(config, tmp_path, progress=False)
    assert (trained.directory / "model.zip").is_file()
    assert (trained.directory / "learning_curve.png").is_file()
    assert trained.info["env_steps_per_s"] > 0
    first = {mode: evaluate_agent(trained, mode) for mode in ("nominal", "disturbance")}
    reloaded = load_or_train(config, tmp_path, progress=False)
    assert reloaded.model is not trained.model
    for mode, metrics in first.items():
        assert evaluate_agent(reloaded, mode) == metrics
        assert metrics.keys() == evaluate(config.base_gains, mode).keys()


def test_changed_config_retrains(tmp_path):
    first = load_or_train(TINY_CONFIG, tmp_path, progress=False)
    changed = dataclasses.replace(TINY_CONFIG, learning_rate=1e-3)
    second = load_or_train(changed, tmp_path, progress=False)
    assert second.directory != first.directory
    assert second.info["train_seconds"] != first.info["train_seconds"]


def test_bad_config():
    with pytest.raises(ValueError, match="action_type must be one of"):
        PPOConfig(action_type="valve")


def test_missing_rl_extra_names_the_extra():
    code = (
        "import sys; sys.modules['stable_baselines3'] = None\n"
        "from baselines.ppo import TINY_CONFIG, load_or_train\n"
        "try:\n    load_or_train(TINY_CONFIG)\nexcept ImportError as e:\n    print(e)\n"
        "import baselines, thermal_env; print(baselines.get('simc').kp0 > 0)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "thermal-fopdt-bench[rl]" in out and "True" in out


def test_train_ppo_command(tmp_path, capsys):
    import json

    from leaderboard.cli import main

    assert main(["train-ppo", "--tiny", "--action-type", "heater", "--out", str(tmp_path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report) == {"heater"}
    assert report["heater"]["env_steps_per_s"] > 0
    assert set(report["heater"]["metrics"]) == {"nominal", "disturbance", "composite", "drift"}
    assert main(["train-ppo", "--timesteps", "0", "--out", str(tmp_path)]) == 2


def test_an_interrupted_training_is_never_cached(tmp_path, monkeypatch):
    from baselines import ppo

    def ctrl_c(*args, **kwargs):  # the last step of a training: everything else is written
        raise KeyboardInterrupt

    monkeypatch.setattr(ppo, "_plot_learning_curve", ctrl_c)
    config = dataclasses.replace(TINY_CONFIG, total_timesteps=512, n_steps=256)
    with pytest.raises(KeyboardInterrupt):
        load_or_train(config, tmp_path, progress=False)
    assert not ppo.is_cached(config, tmp_path)
    assert list(tmp_path.iterdir()) == []  # neither the agent's directory nor a partial one is left
    monkeypatch.undo()
    agent = load_or_train(config, tmp_path, progress=False)
    assert ppo.is_cached(config, tmp_path) and agent.directory.is_dir()
    assert [p.name for p in tmp_path.iterdir()] == [agent.directory.name]


def test_the_agent_key_holds_the_code_digest():
    from thermal_env.provenance import code_digest

    assert TINY_CONFIG.as_dict()["code"] == code_digest("thermal_env", "baselines.ppo")


def test_a_leaderboard_ppo_run_records_every_mode_and_the_agents_responses(tmp_path):
    from leaderboard import runner
    from thermal_env import MODES

    record = runner.execute_run(runner.RunSpec("ppo", "heater", "ppo_heater", 0, 2048), ppo_dir=str(tmp_path))
    assert record["status"] == "ok", record["error"]
    assert set(record["metrics"]) == set(MODES) and set(record["trajectories"]) == set(runner.RESPONSE_MODES)
    agent = load_or_train(runner.ppo_config(runner.RunSpec("ppo", "heater", "ppo_heater", 0, 2048)), tmp_path)
    assert record["metrics"]["drift"] == evaluate_agent(agent, "drift")
    assert record["metrics"]["nominal"] == evaluate_agent(agent, "nominal")  # from the recorded response
    assert len(record["trajectories"]["nominal"]["u"]) == 10_000
