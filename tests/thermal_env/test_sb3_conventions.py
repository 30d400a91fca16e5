"""SB3's conventions without SB3: models with ``predict``, a saved ``VecNormalize``, the episode's
step limit, and the vector env's per-env errors (tests/baselines/test_evaluate_own_agent.py runs
the same with stable-baselines3 itself)."""

import pickle
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

from thermal_env import EnvConfig, ThermalFOPDTEnv, evaluate_policy, evaluate_policy_many, simulate_policy

# 100 decisions per episode: fast, and enough for the policy to matter.
CONFIG = EnvConfig(action_type="heater", control_interval_s=10.0, observation="markov", markov_window_s=30.0)
SIZE = 8  # 5 entries and 3 commands of 10 s in the 30 s window


def linear(obs: np.ndarray) -> np.ndarray:
    """A fixed policy on (normalised) observations, for one observation or a batch."""
    w = np.linspace(-1.0, 1.0, SIZE) * 1e-2
    return np.tanh(np.asarray(obs, dtype=np.float64) @ w)[..., None] + 0.3


class FakeModel:
    """SB3's ``predict`` contract: ``(action, state)``, random unless ``deterministic=True``."""

    def __init__(self) -> None:
        self.rng = np.random.default_rng(0)

    def predict(self, obs, state=None, episode_start=None, deterministic=False):
        if not deterministic:
            return self.rng.uniform(-1.0, 1.0, np.shape(linear(obs))), state
        return linear(obs), state


class FakeVecNormalize:
    """``VecNormalize``'s observation side: ``obs_rms`` and ``normalize_obs`` (picklable)."""

    def __init__(self, size: int = SIZE) -> None:
        self.obs_rms = SimpleNamespace(mean=np.linspace(0.0, 50.0, size), var=np.linspace(1.0, 900.0, size))
        self.clip_obs, self.epsilon = 10.0, 1e-8

    def normalize_obs(self, obs):
        return np.clip((obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon),
                       -self.clip_obs, self.clip_obs).astype(np.float32)


def test_a_model_its_predict_and_a_callable_give_the_same_bits():
    model = FakeModel()
    reference = evaluate_policy(linear, "nominal", config=CONFIG)
    assert evaluate_policy(model, "nominal", config=CONFIG) == reference
    assert evaluate_policy(model.predict, "nominal", config=CONFIG) == reference
    assert evaluate_policy(lambda obs: model.predict(obs, deterministic=True), "nominal", config=CONFIG) == reference
    many = evaluate_policy_many(model, ["nominal", "composite"], config=CONFIG)
    assert many[0] == reference
    assert many[1] == evaluate_policy(linear, "composite", config=CONFIG)
    assert simulate_policy(model.predict, "nominal", config=CONFIG).metrics == reference


def test_vec_normalize_as_object_or_path_normalises_each_observation(tmp_path):
    normalizer = FakeVecNormalize()
    path = tmp_path / "vecnormalize.pkl"
    path.write_bytes(pickle.dumps(normalizer))
    reference = evaluate_policy(lambda obs: linear(normalizer.normalize_obs(obs)), "nominal", config=CONFIG)
    assert reference != evaluate_policy(linear, "nominal", config=CONFIG)
    assert evaluate_policy(FakeModel(), "nominal", config=CONFIG, vec_normalize=normalizer) == reference
    assert evaluate_policy(FakeModel().predict, "nominal", config=CONFIG, vec_normalize=path) == reference
    assert evaluate_policy(linear, "nominal", config=CONFIG, vec_normalize=str(path)) == reference
    assert evaluate_policy_many(linear, ["nominal"], config=CONFIG, vec_normalize=path)[0] == reference
    assert simulate_policy(linear, "nominal", config=CONFIG, vec_normalize=normalizer).metrics == reference


def test_bad_policies_and_statistics_name_the_parameter(tmp_path):
    with pytest.raises(ValueError, match="policy must be callable .* or an SB3 model"):
        evaluate_policy(42, "nominal", config=CONFIG)
    with pytest.raises(ValueError, match="policy must be callable"):
        evaluate_policy_many("not a policy", ["nominal"], config=CONFIG)
    with pytest.raises(ValueError, match="vec_normalize: no file"):
        evaluate_policy(linear, "nominal", config=CONFIG, vec_normalize=tmp_path / "missing.pkl")
    (tmp_path / "junk.pkl").write_bytes(b"not a pickle")
    with pytest.raises(ValueError, match="vec_normalize: .* is not a pickled VecNormalize"):
        evaluate_policy(linear, "nominal", config=CONFIG, vec_normalize=tmp_path / "junk.pkl")
    with pytest.raises(ValueError, match="vec_normalize must be None, the path .* got dict"):
        evaluate_policy(linear, "nominal", config=CONFIG, vec_normalize={"mean": 0.0})
    with pytest.raises(ValueError, match=r"statistics of shape \(35,\), but the env's observation has shape \(8,\)"):
        evaluate_policy(linear, "nominal", config=CONFIG, vec_normalize=FakeVecNormalize(35))
    with pytest.raises(ValueError, match=r"shape \(35,\)"):
        evaluate_policy_many(linear, ["nominal"], config=CONFIG, vec_normalize=FakeVecNormalize(35))


def _steps_to_end(env) -> tuple[int, dict]:
    env.reset(seed=0)
    steps = 0
    while True:
        _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        steps += 1
        if terminated or truncated:
            return steps, info


@pytest.mark.parametrize(("interval_s", "steps"), [(0.1, 10_000), (1.0, 1_000), (7.0, 143)])
def test_the_step_limit_follows_the_control_interval(interval_s, steps):
    env = gym.make("ThermalFOPDT-v0", action_type="heater", control_interval_s=interval_s)
    assert env.spec.max_episode_steps == env.unwrapped.max_episode_steps == steps
    ran, info = _steps_to_end(env)
    assert ran == steps and "metrics" in info  # the env's own end, at the horizon
    assert ThermalFOPDTEnv(action_type="heater", control_interval_s=interval_s).max_episode_steps == steps


def test_an_explicit_max_episode_steps_still_truncates_early():
    env = gym.make("ThermalFOPDT-v0", action_type="heater", control_interval_s=1.0, max_episode_steps=25)
    assert env.spec.max_episode_steps == 25
    ran, info = _steps_to_end(env)
    assert ran == 25 and "metrics" not in info
    vector = gym.make_vec("ThermalFOPDT-v0", num_envs=2, vectorization_mode="vector_entry_point",
                          action_type="heater", control_interval_s=1.0, max_episode_steps=25)
    vector.reset(seed=0)
    truncated = [vector.step(np.zeros((2, 1)))[3].all() for _ in range(25)]
    assert truncated == [False] * 24 + [True]


def test_the_vector_env_names_the_env_and_its_non_finite_action():
    vector = gym.make_vec("ThermalFOPDT-v0", num_envs=4, vectorization_mode="vector_entry_point", action_type="gains")
    vector.reset(seed=0)
    actions = np.zeros((4, 3))
    actions[2, 1] = np.nan
    actions[3, 0] = np.inf
    with pytest.raises(ValueError, match=r"env 2 got \[0\.0, nan, 0\.0\] \(and envs \[3\]\)"):
        vector.step(actions)
    with pytest.raises(ValueError, match=r"mode 1 got \[-inf\]"):
        evaluate_policy_many(lambda obs: np.array([[0.0], [-np.inf]]), ["nominal", "composite"], config=CONFIG)
