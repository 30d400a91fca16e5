"""docs/baselines.md's "Evaluating your own agent": the recipe runs as written, and an SB3 model, its
``predict`` and a plain callable give ``evaluate_policy`` the same bits, with and without the saved
VecNormalize."""

import re
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="evaluating an SB3 agent needs the [rl] extra")

ROOT = Path(__file__).resolve().parents[2]
SECTION = "## Evaluating your own agent"


def _recipe() -> str:
    text = (ROOT / "docs" / "baselines.md").read_text()
    section = text[text.index(SECTION):]
    section = section[:section.find("\n## ", len(SECTION))]
    (block,) = re.findall(r"```python\n(.*?)```", section, re.S)
    return block


def _agree(model, venv, config, mode, vec_normalize) -> dict:
    from thermal_env import evaluate_policy

    by_model = evaluate_policy(model, mode, config=config, vec_normalize=vec_normalize)
    assert evaluate_policy(model.predict, mode, config=config, vec_normalize=vec_normalize) == by_model
    if vec_normalize is None:
        def by_hand(obs):
            return model.predict(obs, deterministic=True)[0]
    else:
        def by_hand(obs):
            return model.predict(venv.normalize_obs(obs), deterministic=True)[0]
    assert evaluate_policy(by_hand, mode, config=config) == by_model
    return by_model


@pytest.mark.slow
def test_the_documented_recipe_runs_and_its_three_policies_agree_to_the_bit(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # the recipe saves into the working directory
    namespace: dict = {}
    exec(compile(_recipe(), "docs/baselines.md", "exec"), namespace)
    assert re.match(r"cost \S+, ITAE \S+", capsys.readouterr().out)
    model, venv, config, metrics = (namespace[k] for k in ("model", "venv", "config", "metrics"))
    assert (tmp_path / "vecnormalize.pkl").is_file() and (tmp_path / "ppo_heater.zip").is_file()
    normalized = _agree(model, venv, config, "nominal", "vecnormalize.pkl")
    assert normalized == metrics
    assert _agree(model, venv, config, "nominal", venv) == normalized  # the object, not the file
    raw = _agree(model, venv, config, "nominal", None)
    assert raw != normalized  # the statistics change what the policy sees


def test_a_tiny_sb3_agent_scores_alike_as_model_predict_and_callable(tmp_path):
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from baselines.sb3_vec_env import SB3VecEnv
    from thermal_env import EnvConfig, evaluate_policy_many

    torch.set_num_threads(1)
    # 10 s decisions: 100 steps per episode, so that training and six evaluations take a few seconds
    config = EnvConfig(action_type="heater", control_interval_s=10.0, observation="markov", markov_window_s=30.0)
    venv = VecNormalize(SB3VecEnv(gym.make_vec("ThermalFOPDT-v0", num_envs=2, vectorization_mode="vector_entry_point",
                                               config=config), seed=0))
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu").learn(128)
    venv.save(tmp_path / "vecnormalize.pkl")
    normalized = _agree(model, venv, config, "composite", tmp_path / "vecnormalize.pkl")
    assert _agree(model, venv, config, "composite", None) != normalized
    many = evaluate_policy_many(model, ["nominal", "composite"], config=config, vec_normalize=venv)
    assert np.isclose(many[1]["cost"], normalized["cost"], rtol=1e-9)  # a batch of 2 rounds in its own order
    with pytest.raises(ValueError, match=r"vec_normalize holds observation statistics of shape \(8,\)"):
        _agree(model, venv, EnvConfig(action_type="heater", control_interval_s=10.0), "nominal", venv)
