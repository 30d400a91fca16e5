"""The training reward (``EnvConfig.reward``): the env and the vector env agree, and the score does not move."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import thermal_env  # noqa: F401  (registers the env)
from thermal_env import EnvConfig
from thermal_env.env import REWARD_SCALE, ThermalFOPDTEnv
from thermal_env.scenario import as_scenario

_BASE = {"action_type": "heater", "control_interval_s": 3.0, "observation": "markov", "markov_window_s": 30.0,
         "noise_std_c": 0.2}


def _episode(config: EnvConfig, mode: str, actions: np.ndarray, num_envs: int = 3):
    """One episode of the single env (lane 1's actions) and of the vector env: rewards and final metrics."""
    single = ThermalFOPDTEnv(mode, config=config)
    vector = gym.make_vec("ThermalFOPDT-v0", num_envs=num_envs, vectorization_mode="vector_entry_point", mode=mode,
                          config=config)
    single.reset(seed=7)
    vector.reset(seed=6)  # lane 1 gets seed 7
    rewards, lane_rewards = [], []
    for a in actions:
        _, r, _, truncated, info = single.step(a[1])
        _, rv, _, _, info_v = vector.step(a)
        rewards.append(r)
        lane_rewards.append(rv[1])
        if truncated:
            break
    return np.array(rewards), np.array(lane_rewards), info["metrics"], {k: v[1] for k, v in info_v["metrics"].items()
                                                                           if not k.startswith("_")}


@pytest.mark.parametrize("mode", ["nominal", "disturbance"])
@pytest.mark.parametrize("reward", ["cost", "abs_error"])
def test_the_env_and_the_vector_env_give_the_same_rewards(reward, mode):
    # 3 s does not divide 1000 s: the last, shorter step is covered too; noise: the reward is on the true y
    config = EnvConfig(**_BASE, reward=reward)
    actions = np.random.default_rng(0).uniform(-1.2, 1.2, (334, 3, 1)).astype(np.float32)
    rewards, lane_rewards, metrics, lane_metrics = _episode(config, mode, actions)
    assert len(rewards) == 334
    assert rewards.tobytes() == lane_rewards.tobytes()
    assert metrics == lane_metrics


def test_the_metrics_do_not_depend_on_the_reward():
    actions = np.random.default_rng(1).uniform(-1, 1, (334, 3, 1)).astype(np.float32)
    cost = _episode(EnvConfig(**_BASE), "disturbance", actions)
    shaped = _episode(EnvConfig(**_BASE, reward="abs_error"), "disturbance", actions)
    assert cost[2] == shaped[2] and cost[3] == shaped[3]
    assert REWARD_SCALE * cost[0].sum() == pytest.approx(-cost[2]["cost"], rel=1e-12)
    assert not np.allclose(cost[0], shaped[0])


def test_the_abs_error_reward_is_the_mean_normalised_error_over_the_step():
    # Full heat from y = 0: y does not move for the first 30 s (the dead time), so the error is the
    # whole step of 100 degC there; over the episode the rewards add up to the IAE.
    env = ThermalFOPDTEnv(config=EnvConfig(action_type="heater", control_interval_s=5.0, reward="abs_error"))
    env.reset()
    rewards, truncated = [], False
    while not truncated:
        _, reward, _, truncated, info = env.step(np.ones(1, dtype=np.float32))
        rewards.append(reward)
    assert len(rewards) == 200
    assert rewards[:6] == [-1.0] * 6
    assert all(-1.0 <= r <= 0.0 for r in rewards[6:20])
    assert -sum(rewards) * 5.0 * 100.0 == pytest.approx(info["metrics"]["iae"], rel=1e-12)


def test_the_abs_error_reward_is_normalised_by_the_scenario_step():
    # A step of 50 degC (a TCLab-like scenario): still -1 per step while y has not moved.
    scenario = dataclasses.replace(as_scenario("nominal"), setpoint_c=50.0)
    env = ThermalFOPDTEnv(scenario, config=EnvConfig(action_type="heater", control_interval_s=1.0, reward="abs_error"))
    env.reset()
    assert env.step(np.zeros(1, dtype=np.float32))[1] == pytest.approx(-1.0, abs=1e-12)


def test_a_bad_reward_is_refused_and_the_default_is_not_in_the_kwargs():
    with pytest.raises(ValueError, match=r"reward must be one of \('cost', 'abs_error'\)"):
        EnvConfig(reward="itae")
    assert "reward" not in EnvConfig(action_type="heater").as_kwargs()
    assert EnvConfig(reward="abs_error").as_kwargs()["reward"] == "abs_error"
    assert EnvConfig.from_kwargs(EnvConfig(reward="abs_error").as_kwargs()) == EnvConfig(reward="abs_error")
