"""ThermalFOPDT-v0: checkers, exact agreement with evaluate, spaces, seeding, bad input."""

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import thermal_env
from thermal_env import DEFAULT_GAINS, MODES, REWARD_SCALE, FuzzyPIDPolicy, GainSet, ThermalFOPDTEnv, evaluate

GAIN_SETS = [
    DEFAULT_GAINS,
    GainSet(2.0, 0.02, 20.0, 0.1, 5.0, 1.0, 0.01, 10.0),
    GainSet(0.5, 0.003, 4.0, 0.2, 9.0, 4.0, 0.09, 45.0),
]


def rollout(env, policy):
    obs, _ = env.reset(seed=0)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        if terminated or truncated:
            return total, info


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("gains", GAIN_SETS)
def test_fuzzy_policy_rollout_equals_evaluate(mode, gains):
    env = gym.make("ThermalFOPDT-v0", mode=mode, gains=gains)
    total, info = rollout(env, FuzzyPIDPolicy(gains))
    expected = evaluate(gains, mode)
    assert info["metrics"].keys() == expected.keys()
    for name, value in expected.items():
        assert info["metrics"][name] == pytest.approx(value, rel=1e-9)
    assert -total * REWARD_SCALE == pytest.approx(expected["cost"], rel=1e-9)


def test_gymnasium_checker_passes_without_warnings():
    from gymnasium.utils.env_checker import check_env

    for action_type in ("gains", "heater"):
        for observation in ("default", "markov"):
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                check_env(ThermalFOPDTEnv(action_type=action_type, noise_std_c=0.1, observation=observation,
                                          control_interval_s=1.0), skip_render_check=True)


def test_sb3_checker_passes_without_warnings():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env

    for action_type in ("gains", "heater"):
        for observation in ("default", "markov"):
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                check_env(ThermalFOPDTEnv(action_type=action_type, observation=observation, control_interval_s=1.0),
                          warn=True)


def test_make_without_import_in_fresh_interpreter():
    code = (
        "import gymnasium as gym; env = gym.make('thermal_env:ThermalFOPDT-v0', mode='composite'); "
        "print(env.spec.max_episode_steps)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "10000"


def test_heater_action_maps_to_u():
    env = ThermalFOPDTEnv(action_type="heater")
    env.reset(seed=0)
    obs, *_ = env.step(np.array([0.0], dtype=np.float32))
    assert obs[3] == pytest.approx(100.0)
    obs, *_ = env.step(np.array([5.0], dtype=np.float32))  # clipped to 1 -> u = 200
    assert obs[3] == pytest.approx(200.0)


def test_constant_heater_return_equals_cost_of_open_loop():
    env = ThermalFOPDTEnv(action_type="heater", control_interval_s=10.0)
    total, info = rollout(env, lambda obs: np.array([-1.0], dtype=np.float32))
    assert info["metrics"]["isu"] == 0.0
    assert -total * REWARD_SCALE == pytest.approx(info["metrics"]["cost"], rel=1e-12)


def test_control_interval_sets_episode_length():
    env = ThermalFOPDTEnv(control_interval_s=0.5)
    env.reset(seed=0)
    steps = 0
    truncated = False
    while not truncated:
        _, _, _, truncated, _ = env.step(np.zeros(3, dtype=np.float32))
        steps += 1
    assert steps == 2000


def test_noise_is_seeded_from_np_random():
    def first_obs(seed):
        env = ThermalFOPDTEnv(noise_std_c=0.5)
        env.reset(seed=seed)
        return [env.step(np.zeros(3, dtype=np.float32))[0] for _ in range(5)]

    np.testing.assert_array_equal(first_obs(3), first_obs(3))
    assert not np.array_equal(first_obs(3), first_obs(4))


def test_randomized_plant_is_drawn_per_reset():
    env = ThermalFOPDTEnv(action_type="heater", randomize={"gain": (1.0, 2.0), "dead_time_s": (10.0, 20.0)})
    env.reset(seed=1)
    first = env.episode_scenario.plant
    assert 1.0 <= first.gain <= 2.0 and 10.0 <= first.dead_time_s <= 20.0
    assert first.time_constant_s == 120.0 and first.fractional_delay_s > 0.0  # drawn dead times are not rounded
    env.reset()
    assert env.episode_scenario.plant != first
    env.reset(seed=1)
    assert env.episode_scenario.plant == first


def test_render_rgb_array():
    env = ThermalFOPDTEnv(render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(50):
        env.step(np.zeros(3, dtype=np.float32))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"mode": "hot"}, "mode must be one of"),
        ({"action_type": "valve"}, "action_type must be one of"),
        ({"control_interval_s": 0.15}, "control_interval_s must be a multiple of 0.1"),
        ({"control_interval_s": 0.0}, "control_interval_s"),
        ({"noise_std_c": -1.0}, "noise_std_c"),
        ({"randomize": {"mass": (1, 2)}}, "randomize keys"),
        ({"randomize": {"gain": (2, 1)}}, r"randomize\['gain'\]"),
        ({"mode": "drift", "randomize": {"gain": (1, 2)}}, "drift"),
        ({"gains": [1, 2]}, "gains must have shape"),
        ({"render_mode": "human"}, "render_mode"),
        ({"observation": "full"}, "observation must be one of"),
    ],
)
def test_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ThermalFOPDTEnv(**kwargs)


def test_bad_actions():
    env = ThermalFOPDTEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([np.nan, 0, 0], dtype=np.float32))
    with pytest.raises(ValueError, match="action must have shape"):
        env.step(np.zeros(2, dtype=np.float32))


def test_step_before_reset_is_an_error():
    with pytest.raises(RuntimeError, match="reset"):
        ThermalFOPDTEnv().step(np.zeros(3, dtype=np.float32))


def test_policy_output_is_in_action_space():
    env = ThermalFOPDTEnv()
    obs, _ = env.reset(seed=0)
    action = FuzzyPIDPolicy()(obs)
    assert env.action_space.contains(action)
    assert thermal_env.VERSION == "ThermalFOPDT-v0"


@pytest.mark.parametrize("action_type", ["gains", "heater"])
def test_the_fast_step_gives_the_reference_arithmetic_bit_for_bit(action_type):
    # step() validates, clips and builds the observation with Python floats; the reference is
    # numpy's clip of the action and of the float32 observation against the Box's bounds.
    from thermal_env.loop import ClosedLoop
    from thermal_env.spec import U_MAX, U_MIN

    env = ThermalFOPDTEnv(mode="disturbance", action_type=action_type, noise_std_c=0.2)
    obs, _ = env.reset(seed=5)
    rng = np.random.default_rng(5)
    n = 3 if action_type == "gains" else 1
    reference = ClosedLoop("disturbance", env.gains, source="phi" if action_type == "gains" else "heater")
    noise_rng, _ = gym.utils.seeding.np_random(5)  # the env's own draw at reset(seed=5)
    reference.reset(None, noise_rng.normal(0.0, 0.2, 10_000))
    truncated = False
    while not truncated:
        action = (rng.normal(0.0, 2.0, n) * 10.0 ** rng.integers(-3, 4)).astype(np.float32)
        clipped = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        if action_type == "heater":
            clipped = U_MIN + (clipped[0] + 1.0) * 0.5 * (U_MAX - U_MIN)
        before = reference.cost
        reference.advance(1, clipped)
        expected = np.clip(np.array(reference.observation(), dtype=np.float32), env.observation_space.low,
                           env.observation_space.high)
        obs, reward, _, truncated, _ = env.step(action)
        assert obs.tobytes() == expected.tobytes()
        assert reward == -(reference.cost - before) / REWARD_SCALE


def test_markov_observation_holds_the_commands_in_the_dead_time_pipeline():
    env = ThermalFOPDTEnv(action_type="heater", control_interval_s=1.0, observation="markov",
                          randomize={"dead_time_s": (20.0, 34.5)})
    assert env.observation_space.shape == (5 + 35,)  # ceil(34.5 s / 1 s) intervals
    obs, _ = env.reset(seed=3)
    assert (obs[5:] == 0).all()  # nothing sent yet
    actions = np.random.default_rng(0).uniform(-1, 1, 50).astype(np.float32)
    plain = ThermalFOPDTEnv(action_type="heater", control_interval_s=1.0, randomize={"dead_time_s": (20.0, 34.5)})
    plain_obs, _ = plain.reset(seed=3)
    for a in actions:
        obs, reward, *_ = env.step(np.array([a]))
        plain_obs, plain_reward, *_ = plain.step(np.array([a]))
        assert obs[:5].tobytes() == plain_obs.tobytes() and reward == plain_reward  # the default part: unchanged
    sent = (actions.astype(np.float64) + 1.0) * 100.0
    np.testing.assert_allclose(obs[5:], sent[-35:], rtol=1e-6)
    assert env.observation_space.contains(obs)


def test_markov_observation_in_gains_mode_averages_the_pids_commands():
    env = ThermalFOPDTEnv(mode="composite", control_interval_s=2.0, observation="markov", render_mode="rgb_array")
    assert env.observation_space.shape == (5 + 15,)
    env.reset(seed=0)
    for _ in range(40):
        obs, *_ = env.step(np.zeros(3, dtype=np.float32))
    u = env._loop.trajectory()["u"]
    np.testing.assert_allclose(obs[5:], u[-300:].reshape(15, 20).mean(axis=1), rtol=1e-6)
