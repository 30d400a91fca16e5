"""EnvConfig: the agent interface as one frozen, validated value, taken alike by the env, the vector
env, the rollouts and the RL recipes; the keyword form gives the same episodes to the bit."""

import dataclasses
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from thermal_env import (
    DEFAULT_GAINS,
    NOMINAL_PLANT,
    EnvConfig,
    FuzzyPIDPolicy,
    Scenario,
    ThermalFOPDTEnv,
    evaluate_policy,
    simulate_policy,
)
from thermal_env.env_config import as_env_config
from thermal_env.rollout import evaluate_policy_many
from thermal_env.vector import ThermalFOPDTVectorEnv

ROOT = Path(__file__).resolve().parents[2]
HEATER = {"action_type": "heater", "control_interval_s": 1.0, "noise_std_c": 0.2, "observation": "markov",
          "markov_window_s": 30.0}


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"action_type": "valve"}, r"action_type must be one of \('gains', 'heater'\)"),
        ({"gains": [1, 2]}, r"gains must have shape \(8,\)"),
        ({"gains": [1.0] * 7 + [-1.0]}, r"kud must be a finite number in \[0, "),
        ({"control_interval_s": 0.0}, r"control_interval_s must be a number of seconds > 0"),
        ({"control_interval_s": float("nan")}, "control_interval_s must be"),
        ({"control_interval_s": "1.0"}, "control_interval_s must be"),
        ({"noise_std_c": -1.0}, r"noise_std_c must be a finite number >= 0 \(degC\)"),
        ({"noise_std_c": float("inf")}, "noise_std_c must be"),
        ({"observation": "full"}, r"observation must be one of \('default', 'markov'\)"),
        ({"markov_window_s": 0.0}, r"markov_window_s must be a number of seconds > 0"),
        ({"markov_window_s": True}, "markov_window_s must be"),
    ],
)
def test_bad_values_name_the_parameter_and_its_range(kwargs, message):
    with pytest.raises(ValueError, match=message):
        EnvConfig(**kwargs)
    with pytest.raises(ValueError, match=message):  # the keyword form of the env checks through the same code
        ThermalFOPDTEnv(**kwargs)


@pytest.mark.parametrize(
    "kwargs, mode, message",
    [
        ({"control_interval_s": 0.15}, "nominal",
         r"control_interval_s must be a multiple of 0.1 s \(the scenario's sample time\) between 0.1 and 1000 s"),
        ({"control_interval_s": 1000.1}, "nominal", "control_interval_s must be a multiple"),
        ({"control_interval_s": 0.1}, Scenario(NOMINAL_PLANT, sample_time_s=1.0, horizon_s=900.0),
         r"control_interval_s must be a multiple of 1 s \(the scenario's sample time\) between 1 and 900 s"),
        ({"observation": "markov", "markov_window_s": 1000.5}, "nominal", r"markov_window_s must be at most the horizon"),
    ],
)
def test_values_that_depend_on_the_scenario_are_checked_by_the_env(kwargs, mode, message):
    config = EnvConfig(**kwargs)  # valid as an interface
    with pytest.raises(ValueError, match=message):
        ThermalFOPDTEnv(mode, config=config)


def test_unknown_keywords_and_both_forms_are_errors():
    with pytest.raises(TypeError, match=r"unexpected keyword argument\(s\) \['action'\]"):
        EnvConfig.from_kwargs({"action": "heater"})
    with pytest.raises(TypeError, match="unexpected keyword"):
        ThermalFOPDTEnv(control_interval=1.0)
    with pytest.raises(ValueError, match=r"not both: got config and \['noise_std_c'\]"):
        ThermalFOPDTEnv(config=EnvConfig(), noise_std_c=0.1)
    with pytest.raises(ValueError, match="not both"):
        evaluate_policy(lambda obs: [0.0], config=EnvConfig(action_type="heater"), action_type="heater")
    with pytest.raises(ValueError, match="not both"):
        evaluate_policy_many(lambda obs: obs[:, :1] * 0, ["nominal"], config=EnvConfig(), gains=DEFAULT_GAINS)
    with pytest.raises(ValueError, match="config must be an EnvConfig or a mapping"):
        as_env_config("heater")


def test_the_config_is_frozen_hashable_and_normalised():
    config = EnvConfig(gains=DEFAULT_GAINS, control_interval_s=np.float64(2.0))
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.noise_std_c = 1.0
    assert config.gains == tuple(DEFAULT_GAINS.to_array().tolist()) and isinstance(config.gains, tuple)
    assert type(config.control_interval_s) is float and type(config.noise_std_c) is float
    same = EnvConfig(gains=DEFAULT_GAINS.to_array(), control_interval_s=2)
    assert same == config and hash(same) == hash(config) and len({config, same, EnvConfig()}) == 2
    assert dataclasses.replace(config, noise_std_c=0.1).noise_std_c == 0.1
    with pytest.raises(ValueError, match="noise_std_c"):  # replace checks again
        dataclasses.replace(config, noise_std_c=-0.1)


def test_derived_quantities():
    assert (EnvConfig().samples_per_interval, EnvConfig().steps_per_episode, EnvConfig().action_size) == (1, 10_000, 3)
    config = EnvConfig(action_type="heater", control_interval_s=3.0, observation="markov")
    assert (config.samples_per_interval, config.steps_per_episode, config.action_size) == (30, 334, 1)
    assert config.pipeline_length(dead_time_s=30.0) == 10 and config.pipeline_length(dead_time_s=30.05) == 11
    assert dataclasses.replace(config, markov_window_s=6.0).pipeline_length(dead_time_s=30.0) == 2
    assert EnvConfig(markov_window_s=6.0).pipeline_length(dead_time_s=30.0) == 0  # the default observation
    np.testing.assert_array_equal(EnvConfig().gains_array, DEFAULT_GAINS.to_array())
    env = ThermalFOPDTEnv(config=config)
    assert env.config is config and env.steps_per_action == 30 and env.pipeline_length == 10
    assert env.observation_space.shape == (15,) and env.action_space.shape == (1,)


@pytest.mark.parametrize("config", [EnvConfig(), EnvConfig(**HEATER),
                                    EnvConfig(gains=DEFAULT_GAINS, control_interval_s=0.3, observation="markov")])
def test_as_kwargs_round_trips_through_json(config):
    for full in (False, True):
        kwargs = config.as_kwargs(full=full)
        assert json.loads(json.dumps(kwargs)) == kwargs  # JSON-ready
        assert EnvConfig.from_kwargs(json.loads(json.dumps(kwargs))) == config
        assert as_env_config(kwargs) == config
    assert set(config.as_kwargs(full=True)) == {f.name for f in dataclasses.fields(EnvConfig)}
    assert EnvConfig().as_kwargs() == {"action_type": "gains"}


def _episode(env, seed=3):
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    while True:
        obs, reward, _, truncated, info = env.step(rng.uniform(-1.2, 1.2, env.action_space.shape).astype(np.float32))
        observations.append(obs)
        rewards.append(reward)
        if np.all(truncated):
            return np.array(observations), np.array(rewards), info["metrics"]


def _assert_same_episode(a, b):
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert repr(a[2]) == repr(b[2])


def test_the_keyword_and_config_forms_give_the_same_episodes():
    config = EnvConfig(**HEATER)
    single = [_episode(gym.make("ThermalFOPDT-v0", mode="disturbance", **HEATER)),
              _episode(gym.make("ThermalFOPDT-v0", mode="disturbance", config=config)),
              _episode(ThermalFOPDTEnv("disturbance", config=HEATER))]  # a mapping works too
    _assert_same_episode(single[0], single[1])
    _assert_same_episode(single[0], single[2])
    vector = [_episode(gym.make_vec("ThermalFOPDT-v0", num_envs=3, vectorization_mode="vector_entry_point",
                                    mode="drift", **HEATER)),
              _episode(ThermalFOPDTVectorEnv(3, mode="drift", config=config))]
    _assert_same_episode(vector[0], vector[1])
    assert vector[0][1].shape == (1000, 3)


def test_the_rollouts_take_the_config():
    policy = FuzzyPIDPolicy(DEFAULT_GAINS)
    keywords = {"gains": DEFAULT_GAINS, "control_interval_s": 0.5, "noise_std_c": 0.1}
    config = EnvConfig(**keywords)
    assert repr(evaluate_policy(policy, "composite", **keywords)) == repr(evaluate_policy(policy, "composite",
                                                                                         config=config))
    a, b = simulate_policy(policy, "nominal", **keywords), simulate_policy(policy, "nominal", config=config)
    np.testing.assert_array_equal(a.y, b.y)
    assert repr(a.metrics) == repr(b.metrics)

    def batched(obs):
        return np.stack([policy(o) for o in obs])

    modes = ["nominal", "drift"]
    assert repr(evaluate_policy_many(batched, modes, **keywords)) == repr(evaluate_policy_many(batched, modes,
                                                                                              config=config))


def test_the_rl_recipes_env_kwargs_are_the_committed_agents():
    zoo = pytest.importorskip("baselines.zoo")
    rl = pytest.importorskip("baselines.rl")
    configs = sorted(p for agent in rl.AGENTS for p in (ROOT / "results" / "rl" / agent).glob("seed-*/config.json"))
    assert len(configs) == len(rl.AGENTS) * len(rl.SEEDS)  # the DAgger clones beside them have recipes of their own
    for path in configs:
        saved = json.loads(path.read_text())
        r = rl.recipe(saved["name"], seed=saved["seed"])
        assert isinstance(r.env_config, EnvConfig) and r.env_config is zoo.AGENT_ENVS[r.env_id]
        assert r.env_kwargs() == r.as_dict()["env_kwargs"] == saved["env_kwargs"]
        assert json.dumps(r.env_kwargs(), sort_keys=True) == json.dumps(saved["env_kwargs"], sort_keys=True)
        steps = {1.0: 1000, 5.0: 200}[r.env_config.control_interval_s]
        assert rl._episode_steps(r.env_id) == r.env_config.steps_per_episode == steps
    for env_id, config in zoo.AGENT_ENVS.items():
        assert gym.spec(env_id).kwargs == config.as_kwargs()
        assert gym.make(env_id).unwrapped.config == config
