"""RL agents (stable-baselines3 PPO and SAC) on ``ThermalFOPDT-v0``: train, cache, evaluate (extra ``rl``).

An agent is an algorithm and an env of :mod:`baselines.zoo` (``heater``, ``gains_residual``,
``gains_wide``), with the hyperparameters of ``hyperparams/<algo>.yml`` (RL Zoo's format, keyed
by the env id). Each is trained on the nominal mode with five seeds, on the native vector env
(:class:`baselines.sb3_vec_env.SB3VecEnv`, ``n_envs`` episodes per kernel call), for a budget in
**episodes**; a snapshot is saved at each budget of :data:`BUDGETS_EPISODES` it reaches, and the
deterministic policy's nominal cost is recorded at every point of :data:`CURVE_EPISODES` (the
learning curve against training episodes, on the optimisers' axis of evaluations).

Agents live in ``results/rl/<agent>/seed-<k>/``: ``config.json`` (the agent's key: the recipe
and its provenance, see :func:`training_provenance`), ``training.json`` (time, steps/s, the
curve) and one ``episodes-<B>/`` per budget with the policy (``policy.pth``, SB3's
``policy.save``; load it with ``ActorCriticPolicy.load`` or ``SACPolicy.load``) and the
observation statistics (``vecnormalize.pkl``). An agent whose recipe, training code, training
libraries or env behaviour changed is trained again (:func:`why_not_cached` says which); a
training writes into a ``.partial`` directory renamed at the end, so an interrupted one is never
taken for a finished agent. ``torch.set_num_threads(1)``: on two cores torch's default threads
are 10-25x slower.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from thermal_env import VERSION, EnvConfig, Scenario, evaluate_policy_many, simulate_policy
from thermal_env.fingerprint import behaviour_fingerprint
from thermal_env.provenance import library_versions, module_digests

__all__ = ["AgentRecipe", "TrainedAgent", "AGENTS", "BUDGETS_EPISODES", "CURVE_EPISODES", "SEEDS", "DEFAULT_DIR",
           "HYPERPARAMS_DIR", "recipe", "snapshot_budgets", "train", "load", "load_or_train", "is_cached", "evaluate_agent",
           "evaluate_agent_many", "agent_trajectory", "tiny", "train_many", "agent_dir"]

DEFAULT_DIR = Path("results") / "rl"
HYPERPARAMS_DIR = Path(__file__).resolve().parent.parent / "hyperparams"
_INSTALL_HINT = "RL agents need the 'rl' extra: pip install -c constraints.txt 'thermal-fopdt-bench[rl]'"

#: agent name -> (algorithm, env id of baselines.zoo)
AGENTS: dict[str, tuple[str, str]] = {
    "ppo_heater": ("ppo", "ThermalFOPDTHeater-v0"),
    "ppo_gains_residual": ("ppo", "ThermalFOPDTGainsResidual-v0"),
    "ppo_gains_wide": ("ppo", "ThermalFOPDTGainsWide-v0"),
    "sac_heater": ("sac", "ThermalFOPDTHeater-v0"),
    "sac_gains_residual": ("sac", "ThermalFOPDTGainsResidual-v0"),
    "sac_gains_wide": ("sac", "ThermalFOPDTGainsWide-v0"),
}
#: the training seeds of the committed agents; the hyperparameter search used others (100, 101).
SEEDS = (0, 1, 2, 3, 4)
#: the leaderboard's budgets: the optimisers' 600 evaluations, and five times more.
BUDGETS_EPISODES = (600, 3000)
#: training episodes at which the deterministic policy's nominal cost is recorded.
CURVE_EPISODES = (0, 50, 100, 200, 300, 400, 600, 1000, 1500, 2000, 3000)
_KEYS_NOT_FOR_SB3 = ("n_envs", "n_timesteps", "policy", "normalize", "env_wrapper", "env_kwargs")
#: The code a training executes besides the env: this module and the SB3 adapter of the vector
#: env. The env itself is covered by its behaviour fingerprint, not by its source.
TRAINING_MODULES = ("baselines.rl", "baselines.sb3_vec_env")
#: The libraries whose versions shape a trained agent.
TRAINING_LIBRARIES = ("stable-baselines3", "torch", "gymnasium", "numpy")


@dataclass(frozen=True)
class AgentRecipe:
    """Everything that determines a trained agent."""

    name: str
    algo: str
    env_id: str
    seed: int
    n_envs: int
    budget_episodes: int
    hyperparams: dict = field(default_factory=dict)  # the SB3 constructor's keyword arguments
    normalize: dict = field(default_factory=dict)  # VecNormalize's keyword arguments

    @property
    def env_config(self) -> EnvConfig:
        """The agent interface of :attr:`env_id` (:data:`baselines.zoo.AGENT_ENVS`)."""
        from baselines.zoo import AGENT_ENVS

        return AGENT_ENVS[self.env_id]

    def env_kwargs(self) -> dict:
        """:attr:`env_config` as the JSON keywords that ``config.json`` records (``EnvConfig.as_kwargs()``)."""
        return self.env_config.as_kwargs()

    def as_dict(self) -> dict:
        """The agent's key as data (its ``config.json``): the recipe and its ``provenance``."""
        env_kwargs = self.env_kwargs()
        return {"name": self.name, "algo": self.algo, "env_id": self.env_id, "env_kwargs": env_kwargs,
                "seed": self.seed, "n_envs": self.n_envs, "budget_episodes": self.budget_episodes,
                "hyperparams": self.hyperparams, "normalize": self.normalize, "env_version": VERSION,
                "provenance": training_provenance(self.n_envs, env_kwargs)}

    def digest(self) -> str:
        """A 12-hex-digit hash of :meth:`as_dict`: the agent's key."""
        return hashlib.sha256(json.dumps(self.as_dict(), sort_keys=True).encode()).hexdigest()[:12]


def training_provenance(n_envs: int, env_kwargs: dict) -> dict:
    """What a training depends on besides its recipe: the digests of :data:`TRAINING_MODULES`, the
    versions of :data:`TRAINING_LIBRARIES`, and the behaviour fingerprint of the training env
    (``thermal_env.fingerprint``), so that a refactoring of ``thermal_env`` that keeps the env's
    numbers retrains nothing and one that changes them retrains the agents it affects."""
    kwargs = json.dumps(env_kwargs, sort_keys=True)
    return {"code": module_digests(TRAINING_MODULES), "libraries": library_versions(TRAINING_LIBRARIES),
            "env_fingerprint": _fingerprint(n_envs, kwargs)}


@functools.cache  # one per env configuration and process: five seeds share it
def _fingerprint(n_envs: int, env_kwargs_json: str) -> str:
    return behaviour_fingerprint(n_envs, json.loads(env_kwargs_json))


def why_not_cached(r: AgentRecipe, root: Path = DEFAULT_DIR) -> str:
    """Why ``root`` holds no finished agent for ``r`` ("" if it does), in a few words."""
    directory = agent_dir(r, root)
    try:
        saved = json.loads((directory / "config.json").read_text())
    except (OSError, ValueError):
        return f"not saved in {directory}"
    wanted = json.loads(json.dumps(r.as_dict()))
    if saved == wanted:
        missing = [p.name for p in _agent_files(r, directory) if not p.is_file()]
        return f"files missing: {', '.join(missing)}" if missing else ""
    reasons = [f"{k} changed" for k in wanted if k != "provenance" and saved.get(k) != wanted[k]]
    if "provenance" not in saved:
        return "; ".join([*reasons, "its config.json predates the agent keys (no provenance)"])
    old, new = saved["provenance"], wanted["provenance"]
    reasons += [f"code changed: {m}" for m, d in new["code"].items() if old.get("code", {}).get(m) != d]
    reasons += [f"{d} {old.get('libraries', {}).get(d, '?')} -> {v}" for d, v in new["libraries"].items()
                if old.get("libraries", {}).get(d) != v]
    if old.get("env_fingerprint") != new["env_fingerprint"]:
        reasons.append("the training env behaves differently (behaviour fingerprint)")
    return "; ".join(reasons) or "config.json differs"


def read_hyperparams(algo: str, env_id: str, directory: Path = HYPERPARAMS_DIR) -> dict:
    """The RL Zoo entry of ``env_id`` in ``<directory>/<algo>.yml``."""
    import yaml

    path = Path(directory) / f"{algo}.yml"
    entries = yaml.safe_load(path.read_text())
    if env_id not in entries:
        raise ValueError(f"{path} has no entry for {env_id!r}; it has {sorted(entries)}")
    return dict(entries[env_id])


def recipe(name: str, seed: int = 0, budget_episodes: int | None = None, overrides: dict | None = None,
           directory: Path = HYPERPARAMS_DIR) -> AgentRecipe:
    """The recipe of agent ``name`` (a key of :data:`AGENTS`) from its YAML entry.

    ``budget_episodes`` defaults to the entry's ``n_timesteps`` over the 1 000 steps of an
    episode; ``overrides`` replace entries of the YAML (the hyperparameter search's variants).
    """
    if name not in AGENTS:
        raise ValueError(f"agent must be one of {sorted(AGENTS)}, got {name!r}")
    algo, env_id = AGENTS[name]
    entry = {**read_hyperparams(algo, env_id, directory), **(overrides or {})}
    n_envs = int(entry.get("n_envs", 1))
    steps = _episode_steps(env_id)
    budget = int(budget_episodes if budget_episodes is not None else round(float(entry["n_timesteps"]) / steps))
    if budget < 1 or budget % n_envs:
        raise ValueError(f"budget_episodes must be a positive multiple of n_envs = {n_envs}, got {budget}")
    normalize = entry.get("normalize", False)
    normalize = {} if normalize is False else ({"norm_obs": True, "norm_reward": True} if normalize is True else
                                               dict(normalize))
    hyper = {k: v for k, v in entry.items() if k not in _KEYS_NOT_FOR_SB3}
    return AgentRecipe(name, algo, env_id, int(seed), n_envs, budget, hyper, normalize)


def tiny(name: str, seed: int = 0) -> AgentRecipe:
    """A recipe of a few seconds (tests and ``--quick``): 4 envs, 8 episodes, small updates."""
    small = {"n_envs": 4}
    small.update({"n_steps": 250, "batch_size": 500, "n_epochs": 1} if AGENTS[name][0] == "ppo" else
                 {"learning_starts": 500, "batch_size": 64, "buffer_size": 20_000, "train_freq": 10, "gradient_steps": 1})
    return recipe(name, seed, budget_episodes=8, overrides=small)


def _episode_steps(env_id: str) -> int:
    from baselines.zoo import AGENT_ENVS

    return AGENT_ENVS[env_id].steps_per_episode


@dataclass
class TrainedAgent:
    """A trained (or reloaded) agent at one budget, and what its training measured."""

    recipe: AgentRecipe
    budget_episodes: int
    model: object
    normalizer: object | None
    info: dict

    _actions: object = field(default=None, init=False, repr=False, compare=False)

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic actions for a batch (n, size) of raw observations (or one observation).

        SB3's ``predict(batch, deterministic=True)``, to the bit; for PPO's Gaussian and SAC's
        squashed Gaussian policies through the networks directly (:func:`_deterministic_actions`).
        """
        batch = np.atleast_2d(obs)
        if self.normalizer is not None:
            batch = self.normalizer.normalize_obs(batch)
        if self._actions is None:
            self._actions = _deterministic_actions(self.model) or (
                lambda b: self.model.predict(b, deterministic=True)[0])
        action = self._actions(batch)
        return action if np.ndim(obs) > 1 else action[0]


def _deterministic_actions(policy):
    """``policy.predict(batch, deterministic=True)[0]`` without its per-call overhead, or None.

    ``predict`` spends two thirds of its time around the networks: it switches every module to
    eval mode (a walk over the module tree), copies and checks the observation and builds a
    torch distribution to take its mode. Its deterministic action is the mean of the Gaussian
    head: ``action_net`` of the actor's latent for PPO (clipped to the action box), tanh of
    ``mu`` for SAC (unscaled to the box). This calls the same modules on the same float32 batch
    under ``no_grad``, and applies the same numpy clip or unscaling, so the actions are the same
    bits (``benchmarks/check_bits.py`` compares every episode of the committed agents); 2-3x
    faster per call. Any other policy (state-dependent exploration, other distributions or
    action spaces) returns None: ``predict`` then.
    """
    import torch as th
    from gymnasium import spaces
    from stable_baselines3.common.distributions import DiagGaussianDistribution, SquashedDiagGaussianDistribution
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy

    if not isinstance(policy.action_space, spaces.Box) or isinstance(policy.observation_space, spaces.Dict):
        return None
    if (type(policy) is ActorCriticPolicy and type(policy.action_dist) is DiagGaussianDistribution
            and not policy.use_sde and not policy.squash_output):
        def head(obs):  # get_distribution's mean: the Gaussian's mode
            features = policy.extract_features(obs, policy.pi_features_extractor)
            return policy.action_net(policy.mlp_extractor.forward_actor(features))
    elif (type(policy) is SACPolicy and type(policy.actor.action_dist) is SquashedDiagGaussianDistribution
          and not policy.actor.use_sde and policy.squash_output):
        actor = policy.actor

        def head(obs):  # Actor.forward's mean and its squashed mode (the log std is not needed)
            return th.tanh(actor.mu(actor.latent_pi(actor.extract_features(obs, actor.features_extractor))))
    else:
        return None
    obs_shape, action_shape = policy.observation_space.shape, policy.action_space.shape
    low, high = policy.action_space.low, policy.action_space.high
    device = policy.device  # a walk over the parameters each time it is read

    def actions(batch: np.ndarray) -> np.ndarray:
        if policy.training:  # predict's set_training_mode(False), once
            policy.set_training_mode(False)
        obs = th.as_tensor(np.array(batch).reshape((-1, *obs_shape)), device=device)  # obs_to_tensor's copy
        with th.no_grad():
            out = head(obs)
        out = out.cpu().numpy().reshape((-1, *action_shape))
        return policy.unscale_action(out) if policy.squash_output else np.clip(out, low, high)

    return actions


def _require_sb3():
    try:
        import stable_baselines3  # noqa: F401
        import torch
    except ImportError as err:
        raise ImportError(_INSTALL_HINT) from err
    torch.set_num_threads(1)


def agent_dir(r: AgentRecipe, root: Path = DEFAULT_DIR) -> Path:
    return Path(root) / r.name / f"seed-{r.seed}"


def snapshot_budgets(r: AgentRecipe) -> list[int]:
    """The budgets (episodes) at which ``r`` is saved: those of :data:`BUDGETS_EPISODES` it reaches, and its own."""
    return sorted({b for b in BUDGETS_EPISODES if b <= r.budget_episodes} | {r.budget_episodes})


def _agent_files(r: AgentRecipe, directory: Path) -> list[Path]:
    return [directory / "training.json", *(directory / f"episodes-{b}" / "policy.pth" for b in snapshot_budgets(r))]


def is_cached(r: AgentRecipe, root: Path = DEFAULT_DIR) -> bool:
    """Whether ``root`` holds a finished agent of exactly this key (recipe, training code and
    libraries, env behaviour): :func:`why_not_cached` says why not."""
    return why_not_cached(r, root) == ""


def train(r: AgentRecipe, root: Path = DEFAULT_DIR, progress: bool = False) -> dict:
    """Train ``r`` and save its snapshots, config and learning curve; its ``training.json``."""
    _require_sb3()
    directory = agent_dir(r, root)
    partial = directory.with_name(f"{directory.name}.partial-{os.getpid()}")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    try:
        info = _train_into(r, partial, progress)
    except BaseException:  # Ctrl-C included: nothing half-trained is left to be found
        shutil.rmtree(partial, ignore_errors=True)
        raise
    shutil.rmtree(directory, ignore_errors=True)
    os.replace(partial, directory)
    return info


def train_many(recipes: list[AgentRecipe], root: Path = DEFAULT_DIR, jobs: int = 1) -> list[dict]:
    """Train ``recipes``, ``jobs`` at a time in fresh processes (one core each); their ``training.json``.

    Each agent is saved when it finishes, so an interrupted call keeps the finished ones.
    """
    if jobs <= 1 or len(recipes) <= 1:
        return [train(r, root, progress=False) for r in recipes]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    # spawn, not fork: torch and the compiled kernel's threads do not survive a fork
    with ProcessPoolExecutor(min(jobs, len(recipes)), mp_context=multiprocessing.get_context("spawn")) as pool:
        return list(pool.map(train, recipes, [root] * len(recipes)))


def _make_venv(r: AgentRecipe):
    import gymnasium as gym
    from stable_baselines3.common.vec_env import VecNormalize

    import baselines.zoo  # noqa: F401  (registers the agents' env ids)
    from baselines.sb3_vec_env import SB3VecEnv

    venv = SB3VecEnv(gym.make_vec("ThermalFOPDT-v0", num_envs=r.n_envs, vectorization_mode="vector_entry_point",
                                  config=r.env_config), seed=r.seed)
    if r.normalize:
        venv = VecNormalize(venv, gamma=r.hyperparams.get("gamma", 0.99), **r.normalize)
    return venv


def _model(r: AgentRecipe, venv):
    from stable_baselines3 import PPO, SAC

    cls = {"ppo": PPO, "sac": SAC}[r.algo]
    kwargs = dict(r.hyperparams)
    if "policy_kwargs" in kwargs:
        kwargs["policy_kwargs"] = dict(kwargs["policy_kwargs"])
    return cls("MlpPolicy", venv, seed=r.seed, device="cpu", verbose=0, **kwargs)


def _train_into(r: AgentRecipe, directory: Path, progress: bool) -> dict:
    venv = _make_venv(r)
    model = _model(r, venv)
    callback = _Snapshots(r, directory, progress)
    start = time.perf_counter()
    model.learn(total_timesteps=r.budget_episodes * _episode_steps(r.env_id) + r.n_envs, callback=callback.sb3())
    seconds = time.perf_counter() - start
    steps = r.budget_episodes * _episode_steps(r.env_id)
    info = {"train_seconds": seconds, "env_steps": steps, "env_steps_per_s": steps / seconds,
            "episodes": callback.episodes, "curve": callback.curve, "train_costs": callback.train_costs}
    (directory / "config.json").write_text(json.dumps(r.as_dict(), indent=2, sort_keys=True) + "\n")
    (directory / "training.json").write_text(json.dumps(info, indent=2) + "\n")
    return info


class _Snapshots:
    """Counts finished episodes; records the deterministic nominal cost at :data:`CURVE_EPISODES`,
    saves a snapshot at each budget and stops the training at the last one."""

    def __init__(self, r: AgentRecipe, directory: Path, progress: bool) -> None:
        self.r, self.directory, self.progress = r, directory, progress
        self.episodes = 0
        self.curve: list[list[float]] = []
        self.train_costs: list[list[float]] = []
        self.budgets = snapshot_budgets(r)

    def record(self, model, venv) -> None:
        agent = TrainedAgent(self.r, self.episodes, model, _normalizer(venv), {})
        if self.episodes in CURVE_EPISODES or self.episodes in self.budgets:
            self.curve.append([self.episodes, evaluate_agent(agent, "nominal")["cost"]])
        if self.episodes in self.budgets:
            snapshot = self.directory / f"episodes-{self.episodes}"
            snapshot.mkdir(exist_ok=True)
            model.policy.save(snapshot / "policy.pth")  # the policy alone: what evaluation needs, a few dozen kB
            if agent.normalizer is not None:
                agent.normalizer.save(str(snapshot / "vecnormalize.pkl"))

    def sb3(self):
        from stable_baselines3.common.callbacks import BaseCallback

        outer = self

        class Callback(BaseCallback):
            def _on_training_start(self) -> None:
                outer.record(self.model, self.training_env)

            def _on_step(self) -> bool:
                dones = self.locals["dones"]
                if not dones.any():
                    return True
                costs = [info["metrics"]["cost"] for info, done in zip(self.locals["infos"], dones, strict=True) if done]
                outer.episodes += len(costs)
                outer.train_costs.append([outer.episodes, float(np.median(costs))])
                outer.record(self.model, self.training_env)
                if outer.progress:
                    print(f"  {outer.r.name} seed {outer.r.seed}: {outer.episodes}/{outer.r.budget_episodes} episodes",
                          flush=True)
                return outer.episodes < outer.r.budget_episodes

        return Callback()


def _normalizer(venv):
    """The env's ``VecNormalize``, or None: its ``normalize_obs`` does not update the statistics."""
    from stable_baselines3.common.vec_env import VecNormalize

    return venv if isinstance(venv, VecNormalize) else None


def load(r: AgentRecipe, budget_episodes: int, root: Path = DEFAULT_DIR) -> TrainedAgent:
    """The saved snapshot of ``r`` at ``budget_episodes`` (see :func:`is_cached`)."""
    _require_sb3()
    import pickle

    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy

    directory = agent_dir(r, root)
    snapshot = directory / f"episodes-{budget_episodes}"
    if not (snapshot / "policy.pth").is_file():
        raise ValueError(f"no snapshot at {budget_episodes} episodes in {directory}; it has "
                         f"{sorted(p.name for p in directory.glob('episodes-*'))}")
    model = {"ppo": ActorCriticPolicy, "sac": SACPolicy}[r.algo].load(snapshot / "policy.pth", device="cpu")
    normalizer = None
    if (snapshot / "vecnormalize.pkl").is_file():
        with open(snapshot / "vecnormalize.pkl", "rb") as fh:
            normalizer = pickle.load(fh)  # noqa: S301 (our own file; VecNormalize.load needs a venv we do not use)
        normalizer.training, normalizer.norm_reward = False, False
    info = json.loads((directory / "training.json").read_text())
    return TrainedAgent(r, budget_episodes, model, normalizer, info)


def load_or_train(r: AgentRecipe, budget_episodes: int, root: Path = DEFAULT_DIR, progress: bool = False) -> TrainedAgent:
    """The snapshot at ``budget_episodes`` of the agent saved for exactly ``r``, trained first if need be."""
    if not is_cached(r, root):
        train(r, root, progress)
    return load(r, budget_episodes, root)


def evaluate_agent_many(agent: TrainedAgent, modes) -> list[dict[str, float]]:
    """The deterministic agent's metrics on each mode or Scenario, all episodes in lockstep.

    The policy sees the episodes' observations as one batch; torch's matrix products round a batch
    in another order than a single row, so a cost may differ from :func:`evaluate_agent`'s in the
    last bits (1e-10 relative, measured), never more than the float32 network itself resolves.
    """
    return evaluate_policy_many(agent.act, modes, config=agent.recipe.env_config)


def evaluate_agent(agent: TrainedAgent, mode: str | Scenario = "nominal") -> dict[str, float]:
    """The deterministic agent's metrics for one episode in ``mode``."""
    return evaluate_agent_many(agent, [mode])[0]


def agent_trajectory(agent: TrainedAgent, mode: str | Scenario = "nominal"):
    """The agent's deterministic episode in ``mode`` as a :class:`thermal_env.Trajectory`."""
    return simulate_policy(agent.act, mode, config=agent.recipe.env_config)
