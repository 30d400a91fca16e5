"""PPO agents (stable-baselines3) on ``ThermalFOPDT-v0``: train, cache, evaluate.

Two agents: ``action_type="gains"`` (the agent replaces the fuzzy engine and moves the gains
around the base gain set ``DEFAULT_GAINS``) and ``action_type="heater"`` (the agent drives the
heater directly). Both are trained on the nominal mode and evaluated, deterministically, on
every mode; the metrics are those of ``thermal_env.evaluate`` on the 0.1 s samples (the env's
final ``info["metrics"]``, computed by the same kernel).

Choices (defaults of :class:`PPOConfig`):

* Per action type, :func:`default_config` sets the training budget and the initial action
  noise; everything else is shared.
* Hyperparameters are SB3's PPO defaults (those of Schulman et al. 2017 for MuJoCo, which RL
  Baselines3 Zoo also starts from): lr 3e-4, n_steps 2048, batch 64, 10 epochs, clip 0.2,
  GAE lambda 0.95, a 64-64 tanh MLP; gamma = 0.995 instead of 0.99 because an episode lasts
  1000 decisions and the ITAE weight grows with time.
* Control interval 1 s (10 samples per action) instead of 0.1 s: the plant's time constant is
  120 s, so a decision per second loses nothing a PID needs, and an episode of 1000 decisions
  instead of 10 000 gives PPO ten times more episodes for the same number of steps and makes
  credit assignment across the 30 s dead time tractable.
* Observations and rewards are normalised by SB3's ``VecNormalize`` (the raw integral
  reaches 1e4 and rewards span four decades); its statistics are saved with the model.
* ``torch.set_num_threads(1)``: on two cores torch's default threads make PPO 10-25x slower.

Models are saved under ``results/ppo/<action_type>-<config hash>/`` with the config that
produced them and reused when the config matches. The hash covers the config and a digest of
the code of ``thermal_env`` and of this module (``thermal_env.provenance.code_digest``): a change
of the config, of the environment or of this training code retrains; the other baselines do not. An agent is trained in a
``.partial`` directory that is renamed only when everything is saved, so an interrupted
training is never taken for a finished agent.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from thermal_env import DEFAULT_GAINS, MODES, REWARD_SCALE, VERSION, Scenario, evaluate_policy, simulate_policy
from thermal_env.env import ACTION_TYPES, ThermalFOPDTEnv
from thermal_env.provenance import code_digest

__all__ = ["PPOConfig", "TrainedAgent", "train", "load_or_train", "is_cached", "evaluate_agent", "default_config",
           "DEFAULT_DIR", "TINY_CONFIG"]

DEFAULT_DIR = Path("results") / "ppo"
_INSTALL_HINT = "PPO needs the 'rl' extra: pip install -c constraints.txt 'thermal-fopdt-bench[rl]'"


@dataclass(frozen=True)
class PPOConfig:
    """Everything that determines a trained agent; its hash names the cache directory."""

    action_type: str = "gains"
    total_timesteps: int = 150_000
    control_interval_s: float = 1.0
    train_mode: str = "nominal"
    seed: int = 0
    learning_rate: float = 3e-4
    n_steps: int = 2048
    batch_size: int = 64
    n_epochs: int = 10
    gamma: float = 0.995
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    net_arch: tuple[int, ...] = (64, 64)
    log_std_init: float = 0.0
    normalize: bool = True
    base_gains: tuple[float, ...] = field(default_factory=lambda: tuple(DEFAULT_GAINS.to_array().tolist()))

    def __post_init__(self) -> None:
        if self.action_type not in ACTION_TYPES:
            raise ValueError(f"action_type must be one of {ACTION_TYPES}, got {self.action_type!r}")
        if self.train_mode not in MODES:
            raise ValueError(f"train_mode must be one of {MODES}, got {self.train_mode!r}")
        if self.total_timesteps < 1:
            raise ValueError(f"total_timesteps must be >= 1, got {self.total_timesteps}")

    def as_dict(self) -> dict:
        data = dataclasses.asdict(self)
        data["env_version"] = VERSION
        data["code"] = code_digest("thermal_env", "baselines.ppo")
        return data

    def digest(self) -> str:
        return hashlib.sha256(json.dumps(self.as_dict(), sort_keys=True).encode()).hexdigest()[:12]


#: A budget for tests: a few seconds of training.
TINY_CONFIG = PPOConfig(total_timesteps=2048, n_steps=512, batch_size=64, n_epochs=2)


def default_config(action_type: str = "gains") -> PPOConfig:
    """The documented default agent of each action type (docs/baselines.md, "PPO runs tried").

    ``gains``: 100 000 steps, initial action std exp(-1.5) = 0.22 (with std 1 the noise on the
    gain corrections swamps the signal: the agent got worse as it trained). ``heater``:
    300 000 steps, initial std exp(-1) = 0.37; it needs more experience than the gains agent,
    which starts from a working PI controller.
    """
    if action_type == "heater":
        return PPOConfig(action_type="heater", total_timesteps=300_000, log_std_init=-1.0)
    return PPOConfig(action_type=action_type, total_timesteps=100_000, log_std_init=-1.5)


@dataclass
class TrainedAgent:
    """A trained (or reloaded) agent and what its training measured."""

    config: PPOConfig
    directory: Path
    model: object
    normalizer: object | None
    info: dict

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic action for one raw observation."""
        if self.normalizer is not None:
            obs = self.normalizer.normalize_obs(obs[None, :])[0]
        action, _ = self.model.predict(obs, deterministic=True)
        return action


def _require_sb3():
    try:
        import stable_baselines3  # noqa: F401
        import torch
    except ImportError as err:
        raise ImportError(_INSTALL_HINT) from err
    torch.set_num_threads(1)


def make_env(config: PPOConfig, mode: str | None = None) -> ThermalFOPDTEnv:
    return ThermalFOPDTEnv(
        mode=mode or config.train_mode,
        action_type=config.action_type,
        gains=np.array(config.base_gains),
        control_interval_s=config.control_interval_s,
    )


def _freeze(normalizer):
    """Stop updating the observation statistics and return raw rewards: evaluation mode."""
    normalizer.training = False
    normalizer.norm_reward = False
    return normalizer


def _directory(config: PPOConfig, root: Path) -> Path:
    return Path(root) / f"{config.action_type}-{config.digest()}"


def train(config: PPOConfig, root: Path = DEFAULT_DIR, progress: bool = True) -> TrainedAgent:
    """Train PPO with ``config`` and save model, normaliser, config and learning curve."""
    _require_sb3()
    directory = _directory(config, root)
    partial = directory.with_name(f"{directory.name}.partial-{os.getpid()}")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    try:
        agent = _train_into(config, partial, progress)
    except BaseException:  # Ctrl-C included: nothing half-trained is left to be found
        shutil.rmtree(partial, ignore_errors=True)
        raise
    shutil.rmtree(directory, ignore_errors=True)
    os.replace(partial, directory)
    agent.directory = directory
    return agent


def _train_into(config: PPOConfig, directory: Path, progress: bool) -> TrainedAgent:
    from stable_baselines3 import PPO
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    monitor_path = directory / "monitor"
    venv = DummyVecEnv([lambda: Monitor(make_env(config), str(monitor_path))])
    venv.seed(config.seed)
    if config.normalize:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True, gamma=config.gamma)
    model = PPO(
        "MlpPolicy", venv, learning_rate=config.learning_rate, n_steps=config.n_steps, batch_size=config.batch_size,
        n_epochs=config.n_epochs, gamma=config.gamma, gae_lambda=config.gae_lambda, clip_range=config.clip_range,
        ent_coef=config.ent_coef, policy_kwargs={"net_arch": list(config.net_arch), "log_std_init": config.log_std_init},
        seed=config.seed, verbose=0,
        device="cpu",
    )
    start = time.perf_counter()
    model.learn(total_timesteps=config.total_timesteps, callback=_progress_callback(config, progress))
    seconds = time.perf_counter() - start
    model.save(directory / "model.zip")
    normalizer = venv if config.normalize else None
    if normalizer is not None:
        normalizer.save(str(directory / "vecnormalize.pkl"))
        _freeze(normalizer)
    curve = _learning_curve(monitor_path.with_suffix(".monitor.csv"), config)
    info = {
        "train_seconds": seconds,
        "env_steps_per_s": config.total_timesteps / seconds,
        "episodes": len(curve),
        "learning_curve": curve,
    }
    (directory / "config.json").write_text(json.dumps(config.as_dict(), indent=2, sort_keys=True) + "\n")
    (directory / "training.json").write_text(json.dumps(info, indent=2) + "\n")
    _plot_learning_curve(curve, directory / "learning_curve.png", config)
    return TrainedAgent(config, directory, model, normalizer, info)


def is_cached(config: PPOConfig, root: Path = DEFAULT_DIR) -> bool:
    """Whether ``root`` holds a finished agent of exactly ``config`` (and this code)."""
    directory = _directory(config, root)
    saved = directory / "config.json"
    try:
        return json.loads(saved.read_text()) == json.loads(json.dumps(config.as_dict())) and all(
            (directory / name).is_file() for name in ("model.zip", "training.json"))
    except (OSError, ValueError):
        return False


def load_or_train(config: PPOConfig, root: Path = DEFAULT_DIR, progress: bool = True) -> TrainedAgent:
    """Reuse the agent saved for exactly this config, or train it."""
    _require_sb3()
    directory = _directory(config, root)
    if is_cached(config, root):
        from stable_baselines3 import PPO
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

        model = PPO.load(directory / "model.zip", device="cpu")
        normalizer = None
        if config.normalize:
            normalizer = _freeze(VecNormalize.load(str(directory / "vecnormalize.pkl"), DummyVecEnv([lambda: make_env(config)])))
        info = json.loads((directory / "training.json").read_text())
        return TrainedAgent(config, directory, model, normalizer, info)
    return train(config, root, progress)


def evaluate_agent(agent: TrainedAgent, mode: str | Scenario = "nominal") -> dict[str, float]:
    """Run the agent deterministically for one episode in ``mode``; the metrics of ``evaluate``."""
    config = agent.config
    return evaluate_policy(agent.act, mode, action_type=config.action_type, gains=np.array(config.base_gains),
                           control_interval_s=config.control_interval_s, seed=config.seed)


def agent_trajectory(agent: TrainedAgent, mode: str | Scenario = "nominal"):
    """The agent's deterministic episode in ``mode`` as a :class:`thermal_env.Trajectory`."""
    config = agent.config
    return simulate_policy(agent.act, mode, action_type=config.action_type, gains=np.array(config.base_gains),
                           control_interval_s=config.control_interval_s, seed=config.seed)


def _progress_callback(config: PPOConfig, enabled: bool):
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm.auto import tqdm

    class TqdmCallback(BaseCallback):
        def _on_training_start(self) -> None:
            self.bar = tqdm(total=config.total_timesteps, desc=f"PPO {config.action_type}", unit="step",
                            disable=not enabled, leave=False)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return TqdmCallback()


def _learning_curve(monitor_csv: Path, config: PPOConfig) -> list[list[float]]:
    """(environment steps so far, episode cost) per finished training episode."""
    if not monitor_csv.is_file() or len(monitor_csv.read_text().splitlines()) <= 2:
        return []  # no episode finished (the first two lines are headers)
    rows = np.atleast_2d(np.genfromtxt(monitor_csv, delimiter=",", skip_header=2))
    if rows.size == 0:
        return []
    steps = np.cumsum(rows[:, 1])
    cost = -rows[:, 0] * REWARD_SCALE
    return [[float(s), float(c)] for s, c in zip(steps, cost, strict=True)]


def _plot_learning_curve(curve: list[list[float]], path: Path, config: PPOConfig) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 3.5))
    ax = fig.subplots()
    if curve:
        data = np.array(curve)
        ax.plot(data[:, 0], data[:, 1], ".", alpha=0.5, label="episode")
        if len(data) >= 5:
            window = max(1, len(data) // 10)
            smooth = np.convolve(data[:, 1], np.ones(window) / window, mode="valid")
            ax.plot(data[window - 1 :, 0], smooth, color="C3", label=f"mean of {window}")
        ax.set_yscale("log")
        ax.legend()
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode cost J (ITAE + 1e-3 ISU)")
    ax.set_title(f"PPO learning curve, action_type={config.action_type}, {config.train_mode}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
