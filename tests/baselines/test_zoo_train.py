"""``python -m baselines.zoo_train``: RL Zoo's train on the native vector env, with the YAML's VecNormalize."""

import pickle
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="baselines.zoo_train needs the [rl] extra")
pytest.importorskip("rl_zoo3", reason="baselines.zoo_train needs the [rl] extra")

from baselines import zoo_train  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def test_the_thermal_ids_are_recognised_and_others_are_not():
    assert zoo_train.is_thermal_env("ThermalFOPDT-v0")
    assert zoo_train.is_thermal_env("ThermalFOPDTHeater-v0") and zoo_train.is_thermal_env("ThermalFOPDTGainsWide-v0")
    assert not zoo_train.is_thermal_env("CartPole-v1")
    with pytest.raises(ValueError, match="manager must be a subclass of rl_zoo3's ExperimentManager"):
        zoo_train.main([], manager=dict)


@pytest.mark.slow
def test_zoo_train_trains_on_the_native_env_and_saves_what_evaluate_policy_reads(tmp_path):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from baselines.sb3_vec_env import SB3VecEnv
    from baselines.zoo import AGENT_ENVS
    from thermal_env import evaluate_policy

    built = []

    class Recording(zoo_train.NativeExperimentManager):
        def create_envs(self, n_envs, eval_env=False, no_log=False):
            env = super().create_envs(n_envs, eval_env, no_log)
            built.append(env)
            return env

    zoo_train.main(["--algo", "ppo", "--env", "ThermalFOPDTHeater-v0", "--gym-packages", "baselines.zoo",
                    "--conf-file", str(ROOT / "hyperparams" / "ppo.yml"), "-n", "400", "--eval-freq", "-1",
                    "--log-folder", str(tmp_path), "--seed", "0", "--verbose", "0",
                    "-params", "n_envs:4", "n_steps:50", "batch_size:100", "n_epochs:1"], manager=Recording)
    (env,) = built
    assert isinstance(env, VecNormalize) and env.norm_obs and env.norm_reward  # the YAML's normalize
    assert isinstance(env.unwrapped, SB3VecEnv) and env.num_envs == 4
    assert env.obs_rms.count > 400  # the statistics were trained
    run = tmp_path / "ppo" / "ThermalFOPDTHeater-v0_1"
    stats = run / "ThermalFOPDTHeater-v0" / "vecnormalize.pkl"
    with stats.open("rb") as fh:
        np.testing.assert_array_equal(pickle.load(fh).obs_rms.mean, env.obs_rms.mean)
    model = PPO.load(run / "ThermalFOPDTHeater-v0.zip", device="cpu")
    config = AGENT_ENVS["ThermalFOPDTHeater-v0"]
    metrics = evaluate_policy(model, "nominal", config=config, vec_normalize=stats)
    assert metrics == evaluate_policy(lambda obs: model.predict(env.normalize_obs(obs), deterministic=True)[0],
                                      "nominal", config=config)
