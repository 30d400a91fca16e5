"""Cloned bounds: the RL agents' policy class imitating an expert with DAgger (extra ``rl``).

Does the agents' network, on the agents' observation, represent a near-optimal controller? A
clone answers it from above: the same ``ActorCriticPolicy`` (net_arch [64, 64], Tanh, the PPO
entry's ``policy_kwargs``), the same spaces (:data:`baselines.zoo.AGENT_ENVS`: the Markov
observation, 1 s decisions) and the same ``VecNormalize`` observation statistics, trained to
imitate an expert on the states the learner itself visits (DAgger: Ross, Gordon & Bagnell,
"A Reduction of Imitation Learning and Structured Prediction to No-Regret Online Learning",
AISTATS 2011). Plain behaviour cloning sees only the expert's states and drifts off them; it
would understate what the network can do.

The experts (:data:`CLONES`):

* ``clone_mpc_heater``: the linear MPC of :mod:`baselines.model_based` (``reference_policy("mpc")``,
  1 s interval), one per lane beside the learner. It labels the measurement it is given and
  is then told the input actually applied (:meth:`~baselines.model_based.HeaterPolicy.applied`),
  so that its estimator and its move penalty track the real plant.
* ``clone_fuzzy_gains_residual`` and ``clone_fuzzy_gains_wide``: the best-known tuned fuzzy PID of
  the nominal mode (:data:`EXPERT_GAINS`), its fuzzy corrections expressed in the agent's
  action space: ``phi_agent = (max(0, K0_t + Ku_t phi_fuzzy(Ke e, Kec ec)) - K0_b) / Ku_b`` per
  gain, clipped to [-1, 1] (:func:`fuzzy_expert_actions`). The clipping is a limit of the
  agent's interface, recorded as ``clip_fraction``; with 1 s decisions the expert holds its
  corrections for 10 samples, where ``evaluate`` recomputes them every sample, so its cost in
  the agent's env (``expert_cost``) is not ``evaluate``'s.

The protocol (:class:`CloneRecipe`): iteration 0 rolls out the expert; iteration i >= 1 a
mixture that takes the expert's action with probability ``beta_i = beta_decay ** i`` at each
step of each lane, else the learner's. Every lane adds seeded Gaussian noise to the applied
action, at a level that cycles over ``noise_levels`` across lanes (lane 0 none): the nominal
episode is deterministic, so without it every lane would visit the same states; the noise
visits the neighbourhood of the states the mixture reaches, where a learner's error takes it
(DART, Laskey et al. 2017). The expert labels every visited state; the aggregated data set
refits the observation statistics (a ``VecNormalize`` running mean and variance over every
state so far) and trains the network warm (the previous iteration's weights) for ``epochs``
epochs of Adam on the MSE between the clipped Gaussian mean (the deterministic action,
:meth:`baselines.rl.TrainedAgent.act`) and the label, the learning rate decaying geometrically
from ``learning_rate`` to ``final_learning_rate`` within each iteration. After each iteration
the deterministic clone's nominal cost is recorded (the curve).

A clone lives in ``results/rl/<name>/seed-<k>/``: ``config.json`` (its key: the recipe, the
expert, the code digests of this module, ``baselines.model_based`` and ``baselines.rl``, the
library versions and the training env's behaviour fingerprint), ``training.json`` (the curve
and the time), ``policy.pth`` (``policy.save``) and ``vecnormalize.pkl``: the files of an
agent's snapshot, so that :func:`load` returns a :class:`baselines.rl.TrainedAgent` that every
evaluation of the agents takes, and PPO can start from it.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from thermal_env import VERSION, EnvConfig, FuzzyPIDPolicy, GainSet, physical_floor
from thermal_env.fingerprint import behaviour_fingerprint
from thermal_env.provenance import library_versions, module_digests

__all__ = ["CLONES", "EXPERT_GAINS", "SEEDS", "DEFAULT_DIR", "CloneRecipe", "recipe", "tiny", "fuzzy_expert_actions",
           "FuzzyExpert", "MPCExpert", "make_expert", "train", "train_many", "load", "load_or_train", "is_cached",
           "why_not_cached", "clone_dir"]

DEFAULT_DIR = Path("results") / "rl"
#: clone name -> (expert, env id of baselines.zoo)
CLONES: dict[str, tuple[str, str]] = {
    "clone_mpc_heater": ("mpc", "ThermalFOPDTHeater-v0"),
    "clone_fuzzy_gains_residual": ("fuzzy", "ThermalFOPDTGainsResidual-v0"),
    "clone_fuzzy_gains_wide": ("fuzzy", "ThermalFOPDTGainsWide-v0"),
}
SEEDS = (0, 1, 2, 3, 4)
#: The fuzzy expert: the nominal row of ``results/best_known.csv`` (the lowest nominal cost of any
#: leaderboard run or best-known search: CMA-ES, long track, seed 4, 6 000 evaluations, cost
#: 159 197.69), pinned here so that a regenerated ``results/`` does not retrain the clones.
EXPERT_GAINS = GainSet(3.6174424699387657, 0.0353411636401272, 20.74805277887575, 0.10680002301334242,
                       3.672563256912667, 0.11997163227367214, 0.0001450301821141717, 33.28551170162571)
#: The code a clone's training executes besides the env (its key's digests).
CLONE_MODULES = ("baselines.clone", "baselines.model_based", "baselines.rl")
CLONE_LIBRARIES = ("stable-baselines3", "torch", "gymnasium", "numpy", "osqp", "scipy")


@dataclass(frozen=True)
class CloneRecipe:
    """Everything that determines a clone: its expert, env, seed and DAgger's settings."""

    name: str
    expert: str
    env_id: str
    seed: int
    lanes: int = 32
    iterations: int = 6
    beta_decay: float = 0.5
    noise_levels: tuple[float, ...] = (0.0, 0.01, 0.03, 0.1)
    epochs: int = 20
    batch_size: int = 1024
    learning_rate: float = 1e-3
    final_learning_rate: float = 1e-5
    policy_kwargs: dict = field(default_factory=dict)  # the PPO entry's: net_arch, log_std_init
    expert_gains: tuple[float, ...] = ()  # the fuzzy expert's tuned gain set (empty for the MPC)

    def __post_init__(self) -> None:
        if self.name not in CLONES:
            raise ValueError(f"name must be one of {sorted(CLONES)}, got {self.name!r}")
        checks = (("lanes", self.lanes >= 1, ">= 1"), ("iterations", self.iterations >= 1, ">= 1"),
                  ("beta_decay", 0.0 <= self.beta_decay <= 1.0, "in [0, 1]"), ("epochs", self.epochs >= 1, ">= 1"),
                  ("batch_size", self.batch_size >= 1, ">= 1"),
                  ("noise_levels", len(self.noise_levels) >= 1 and all(s >= 0.0 for s in self.noise_levels),
                   "one or more standard deviations >= 0"),
                  ("learning_rate", 0.0 < self.final_learning_rate <= self.learning_rate,
                   "> 0 and >= final_learning_rate > 0"))
        for name, ok, valid in checks:
            if not ok:
                raise ValueError(f"{name} must be {valid}, got {getattr(self, name)!r}")

    @property
    def env_config(self) -> EnvConfig:
        """The agent interface of :attr:`env_id` (:data:`baselines.zoo.AGENT_ENVS`)."""
        from baselines.zoo import AGENT_ENVS

        return AGENT_ENVS[self.env_id]

    def as_dict(self) -> dict:
        """The clone's key as data (its ``config.json``): the recipe and its ``provenance``."""
        data = dataclasses.asdict(self)
        data.update(noise_levels=list(self.noise_levels), expert_gains=list(self.expert_gains),
                    env_kwargs=self.env_config.as_kwargs(), env_version=VERSION)
        kwargs = json.dumps(data["env_kwargs"], sort_keys=True)
        data["provenance"] = {"code": module_digests(CLONE_MODULES), "libraries": library_versions(CLONE_LIBRARIES),
                              "env_fingerprint": _fingerprint(self.lanes, kwargs)}
        return json.loads(json.dumps(data))  # tuples as lists: what config.json reads back

    def digest(self) -> str:
        """A 12-hex-digit hash of :meth:`as_dict`: the clone's key."""
        return hashlib.sha256(json.dumps(self.as_dict(), sort_keys=True).encode()).hexdigest()[:12]


@functools.cache  # one per env configuration and process
def _fingerprint(lanes: int, env_kwargs_json: str) -> str:
    return behaviour_fingerprint(lanes, json.loads(env_kwargs_json))


def recipe(name: str, seed: int = 0, **overrides) -> CloneRecipe:
    """The committed recipe of clone ``name`` (a key of :data:`CLONES`); ``overrides`` replace fields."""
    from baselines.rl import read_hyperparams

    if name not in CLONES:
        raise ValueError(f"clone must be one of {sorted(CLONES)}, got {name!r}")
    expert, env_id = CLONES[name]
    policy_kwargs = dict(read_hyperparams("ppo", env_id).get("policy_kwargs", {}))
    gains = tuple(float(g) for g in EXPERT_GAINS.to_array()) if expert == "fuzzy" else ()
    settings = {**_SETTINGS[expert], **overrides}
    return CloneRecipe(name, expert, env_id, int(seed), policy_kwargs=policy_kwargs, expert_gains=gains, **settings)


#: Per expert, the fit of each iteration. The MPC's steady state needs the heater command to about
#: 0.1 unit (an offset of 0.01 degC held for 900 s is 3 % of the ITAE floor): with 20 epochs of
#: 1 024 its seed-0 clone ended at 1.2x the floor after three iterations, with 30 of 512 at 1.03x.
#: The fuzzy expert's corrections fit at the cheaper setting (wide gains, seed 0: 1.11x after two
#: iterations, at its expert's cost).
_SETTINGS: dict[str, dict] = {"mpc": {"epochs": 30, "batch_size": 512}, "fuzzy": {"epochs": 20, "batch_size": 1024}}


def tiny(name: str, seed: int = 0) -> CloneRecipe:
    """A recipe of a few seconds (tests and ``--quick``): 4 lanes, 2 iterations, 2 epochs."""
    return recipe(name, seed, lanes=4, iterations=2, epochs=2, batch_size=256)


def fuzzy_expert_actions(obs: np.ndarray, tuned: np.ndarray, base: np.ndarray, engine: FuzzyPIDPolicy | None = None
                         ) -> tuple[np.ndarray, np.ndarray]:
    """The tuned fuzzy PID's gains as the actions of an agent on the base gains ``base``.

    Parameters
    ----------
    obs : ndarray, shape (n, size)
        Observations of the gains env (entries 0 and 1: e and ec).
    tuned, base : ndarray, shape (8,)
        The expert's gain set and the agent's base gains (``EnvConfig.gains``).
    engine : FuzzyPIDPolicy, optional
        The tuned set's fuzzy engine (made from ``tuned`` if not given).

    Returns
    -------
    actions : ndarray, shape (n, 3)
        ``(max(0, K0_t + Ku_t phi) - K0_b) / Ku_b`` per gain, clipped to [-1, 1]: the env then
        applies ``max(0, K0_b + Ku_b a)``, the expert's gain wherever the box reaches it.
    clipped : ndarray of bool, shape (n, 3)
        Where the expert's gain lies outside what the agent's box reaches.
    """
    engine = engine or FuzzyPIDPolicy(tuned)
    tuned, base = np.asarray(tuned, dtype=float), np.asarray(base, dtype=float)
    if np.any(base[5:8] <= 0.0):
        raise ValueError(f"base must have output scalings Kup, Kui, Kud > 0, got {base[5:8]}")
    phi = np.array([engine(o) for o in np.atleast_2d(obs)], dtype=np.float64)
    gains = np.maximum(0.0, tuned[:3] + tuned[5:8] * phi)
    raw = (gains - base[:3]) / base[5:8]
    return np.clip(raw, -1.0, 1.0), (raw < -1.0) | (raw > 1.0)


class FuzzyExpert:
    """The tuned fuzzy PID labelling a batch of gains-env observations (stateless); counts its clips."""

    def __init__(self, tuned, base) -> None:
        self.tuned, self.base = np.asarray(tuned, dtype=float), np.asarray(base, dtype=float)
        self._engine = FuzzyPIDPolicy(self.tuned)
        self.labels, self.clipped = 0, np.zeros(3, dtype=np.int64)

    def reset(self) -> None:
        """Nothing to reset: the fuzzy engine has no state."""

    def label(self, obs: np.ndarray) -> np.ndarray:
        """The expert's actions (n, 3) for the observations (n, size)."""
        actions, clipped = fuzzy_expert_actions(obs, self.tuned, self.base, self._engine)
        self.labels += len(actions)
        self.clipped += clipped.sum(axis=0)
        return actions

    def applied(self, actions: np.ndarray, labels: np.ndarray) -> None:
        """Nothing to tell: the fuzzy engine reads only e and ec."""


class MPCExpert:
    """One :class:`~baselines.model_based.LinearMPC` per lane, labelling the lanes' observations.

    After :meth:`label`, :meth:`applied` tells each lane's MPC the action the env applied where
    it differs from the MPC's own, so that its model state, disturbance estimate, dead-time
    pipeline and previous move follow the plant that another controller drives.
    """

    def __init__(self, lanes: int, interval_s: float = 1.0) -> None:
        from baselines.model_based import NOMINAL_PLANT, HeaterPolicy, LinearMPC, MPCSettings

        # the MPC moves once per decision of the agent's env (its 1 s default, or the heater agents' 5 s)
        settings = MPCSettings(interval_s=interval_s)
        self.policies = [HeaterPolicy(LinearMPC(NOMINAL_PLANT, settings)) for _ in range(lanes)]
        self.labels, self.clipped = 0, np.zeros(1, dtype=np.int64)

    def reset(self) -> None:
        """Every lane's MPC at rest (a new episode)."""
        for p in self.policies:
            p.reset()

    def label(self, obs: np.ndarray) -> np.ndarray:
        """Each lane's MPC move (n, 1) in the action space for its observation (n, size)."""
        self.labels += len(obs)
        return np.array([p(o) for p, o in zip(self.policies, obs, strict=True)], dtype=np.float64)

    def applied(self, actions: np.ndarray, labels: np.ndarray) -> None:
        """Tell the lanes whose applied action differs from their MPC's label what was applied."""
        for k in np.nonzero(np.any(actions != labels, axis=1))[0]:
            self.policies[k].applied(actions[k])


def make_expert(r: CloneRecipe) -> FuzzyExpert | MPCExpert:
    """The expert of ``r`` for ``r.lanes`` lanes."""
    if r.expert == "mpc":
        return MPCExpert(r.lanes, r.env_config.control_interval_s)
    return FuzzyExpert(r.expert_gains, r.env_config.gains)


def clone_dir(r: CloneRecipe, root: Path = DEFAULT_DIR) -> Path:
    """The directory of the clone ``r``: ``root/<name>/seed-<k>``."""
    return Path(root) / r.name / f"seed-{r.seed}"


_FILES = ("config.json", "training.json", "policy.pth", "vecnormalize.pkl")


def why_not_cached(r: CloneRecipe, root: Path = DEFAULT_DIR) -> str:
    """Why ``root`` holds no finished clone for ``r`` ("" if it does), in a few words."""
    directory = clone_dir(r, root)
    try:
        saved = json.loads((directory / "config.json").read_text())
    except (OSError, ValueError):
        return f"not saved in {directory}"
    wanted = r.as_dict()
    if saved == wanted:
        missing = [f for f in _FILES if not (directory / f).is_file()]
        return f"files missing: {', '.join(missing)}" if missing else ""
    reasons = [f"{k} changed" for k in wanted if k != "provenance" and saved.get(k) != wanted[k]]
    old, new = saved.get("provenance", {}), wanted["provenance"]
    reasons += [f"code changed: {m}" for m, d in new["code"].items() if old.get("code", {}).get(m) != d]
    reasons += [f"{d} {old.get('libraries', {}).get(d, '?')} -> {v}" for d, v in new["libraries"].items()
                if old.get("libraries", {}).get(d) != v]
    if old.get("env_fingerprint") != new["env_fingerprint"]:
        reasons.append("the training env behaves differently (behaviour fingerprint)")
    return "; ".join(reasons) or "config.json differs"


def is_cached(r: CloneRecipe, root: Path = DEFAULT_DIR) -> bool:
    """Whether ``root`` holds a finished clone of exactly this key."""
    return why_not_cached(r, root) == ""


def _require_sb3():
    from baselines.rl import _require_sb3 as require

    require()  # the install hint, and torch.set_num_threads(1)


def _new_policy(r: CloneRecipe, observation_space, action_space):
    """The agents' ``ActorCriticPolicy`` for the spaces, initialised from ``r.seed`` (torch's global
    generator is forked, so the caller's state is left as it was)."""
    import torch as th
    from stable_baselines3.common.policies import ActorCriticPolicy

    kwargs = dict(r.policy_kwargs)
    with th.random.fork_rng(devices=[]):
        th.manual_seed(r.seed)
        return ActorCriticPolicy(observation_space, action_space, lambda _: r.learning_rate, **kwargs)


def _normalizer(config: EnvConfig, observations: np.ndarray):
    """A ``VecNormalize`` (observations only, not training) whose statistics are those of ``observations``."""
    from stable_baselines3.common.running_mean_std import RunningMeanStd
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from thermal_env.env import ThermalFOPDTEnv

    normalizer = VecNormalize(DummyVecEnv([lambda: ThermalFOPDTEnv(config=config)]), training=False, norm_obs=True,
                              norm_reward=False)
    normalizer.obs_rms = RunningMeanStd(shape=observations.shape[1:])
    normalizer.obs_rms.update(observations.astype(np.float64))
    return normalizer


def _agent(r: CloneRecipe, policy, normalizer, info: dict | None = None):
    from baselines.rl import TrainedAgent

    return TrainedAgent(r, r.lanes * r.iterations, policy, normalizer, info or {})  # type: ignore[arg-type]


def _rollout(r: CloneRecipe, venv, expert, agent, beta: float, rng: np.random.Generator) -> dict:
    """One episode in every lane under the mixture; the visited observations, the expert's labels
    and the lanes' costs."""
    noise = np.array([r.noise_levels[k % len(r.noise_levels)] for k in range(r.lanes)])
    obs, _ = venv.reset(seed=r.seed)
    expert.reset()
    states, labels = [], []
    while True:
        label = expert.label(obs)
        action = label
        if beta < 1.0:
            own = rng.random(r.lanes) < beta
            action = np.where(own[:, None], label, agent.act(obs).astype(np.float64))
        action = np.clip(action + noise[:, None] * rng.standard_normal(label.shape), -1.0, 1.0)
        expert.applied(action, label)
        states.append(obs)
        labels.append(label)
        obs, _, _, truncated, info = venv.step(action)
        if truncated.all():
            return {"obs": np.concatenate(states), "labels": np.concatenate(labels),
                    "costs": np.asarray(info["metrics"]["cost"], dtype=float)}


def _fit(r: CloneRecipe, policy, x: np.ndarray, y: np.ndarray, rng: np.random.Generator) -> float:
    """``r.epochs`` epochs of Adam on the clipped-mean MSE; the last epoch's mean loss."""
    import torch as th

    params = [*policy.mlp_extractor.policy_net.parameters(), *policy.action_net.parameters()]
    optimizer = th.optim.Adam(params, lr=r.learning_rate)
    decay = (r.final_learning_rate / r.learning_rate) ** (1.0 / max(1, r.epochs - 1))
    xt, yt = th.as_tensor(x, dtype=th.float32), th.as_tensor(y, dtype=th.float32)
    low, high = float(policy.action_space.low[0]), float(policy.action_space.high[0])
    loss_sum = 0.0
    for epoch in range(r.epochs):
        for group in optimizer.param_groups:
            group["lr"] = r.learning_rate * decay ** epoch
        order = th.as_tensor(rng.permutation(len(x)))
        loss_sum = 0.0
        for start in range(0, len(x), r.batch_size):
            batch = order[start:start + r.batch_size]
            mean = policy.action_net(policy.mlp_extractor.forward_actor(policy.extract_features(
                xt[batch], policy.pi_features_extractor)))
            target = yt[batch]
            # the error of the clipped mean, with the gradient kept inside the box: a mean beyond a
            # bound the label sits on is no error, one beyond a bound the label is inside of is
            err = th.where(((target >= high) & (mean > high)) | ((target <= low) & (mean < low)),
                           th.zeros_like(mean), mean - target)
            loss = (err ** 2).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            loss_sum += float(loss.detach()) * len(batch)
    return loss_sum / len(x)


def dagger(r: CloneRecipe, progress: bool = False) -> tuple[object, object, dict]:
    """Train the clone ``r``; its policy, its ``VecNormalize`` and what the training measured."""
    import gymnasium as gym

    import baselines.zoo  # noqa: F401  (the agents' configurations)
    from baselines.rl import evaluate_agent

    _require_sb3()
    start, cpu_start = time.perf_counter(), time.process_time()
    rng = np.random.default_rng([r.seed, 20110411])  # DAgger's mixture and the lanes' noise
    venv = gym.make_vec("ThermalFOPDT-v0", num_envs=r.lanes, vectorization_mode="vector_entry_point",
                        config=r.env_config)
    expert = make_expert(r)
    policy = _new_policy(r, venv.single_observation_space, venv.single_action_space)
    floor = physical_floor("nominal")["itae"]
    states, labels, curve, agent = [], [], [], None
    for i in range(r.iterations):
        beta = r.beta_decay ** i
        data = _rollout(r, venv, expert, agent, beta, rng)
        states.append(data["obs"])
        labels.append(data["labels"])
        x, y = np.concatenate(states), np.concatenate(labels)
        normalizer = _normalizer(r.env_config, x)
        loss = _fit(r, policy, normalizer.normalize_obs(x).astype(np.float32), y.astype(np.float32), rng)
        agent = _agent(r, policy, normalizer)
        metrics = evaluate_agent(agent, "nominal")
        point = {"iteration": i, "beta": beta, "samples": len(x), "loss": loss, "cost": metrics["cost"],
                 "itae_over_floor": metrics["itae"] / floor, "rollout_median_cost": float(np.median(data["costs"])),
                 "seconds": time.perf_counter() - start}
        if i == 0:
            point["expert_cost"] = float(data["costs"][0])  # lane 0: the expert alone, no noise
        curve.append(point)
        if progress:
            print(f"  {r.name} seed {r.seed} iteration {i}: beta {beta:.3g}, {len(x):,} samples, loss {loss:.3g}, "
                  f"nominal cost {metrics['cost']:,.0f} ({point['itae_over_floor']:.3f}x the ITAE floor)", flush=True)
    venv.close()
    # the CPU time too: on a shared machine the wall time says more about the neighbours than the training
    info = {"train_seconds": time.perf_counter() - start, "cpu_seconds": time.process_time() - cpu_start,
            "samples": int(sum(len(s) for s in states)),
            "expert_cost": curve[0]["expert_cost"], "clip_fraction": (expert.clipped / max(1, expert.labels)).tolist(),
            "curve": curve}
    return policy, normalizer, info


def train(r: CloneRecipe, root: Path = DEFAULT_DIR, progress: bool = False) -> dict:
    """Train ``r`` and save it in :func:`clone_dir` (through a ``.partial`` directory); its ``training.json``."""
    directory = clone_dir(r, root)
    partial = directory.with_name(f"{directory.name}.partial-{os.getpid()}")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    try:
        policy, normalizer, info = dagger(r, progress)
        policy.save(partial / "policy.pth")
        normalizer.save(str(partial / "vecnormalize.pkl"))
        (partial / "config.json").write_text(json.dumps(r.as_dict(), indent=2, sort_keys=True) + "\n")
        (partial / "training.json").write_text(json.dumps(info, indent=2) + "\n")
    except BaseException:  # Ctrl-C included: nothing half-trained is left to be found
        shutil.rmtree(partial, ignore_errors=True)
        raise
    shutil.rmtree(directory, ignore_errors=True)
    os.replace(partial, directory)
    return info


def train_many(recipes: list[CloneRecipe], root: Path = DEFAULT_DIR, jobs: int = 1, progress: bool = False) -> list[dict]:
    """Train ``recipes``, ``jobs`` at a time in fresh processes (one core each); their ``training.json``.

    Each clone is saved when it finishes, so an interrupted call keeps the finished ones.
    """
    if jobs <= 1 or len(recipes) <= 1:
        return [train(r, root, progress) for r in recipes]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    # spawn, not fork: torch and the compiled kernel's threads do not survive a fork
    with ProcessPoolExecutor(min(jobs, len(recipes)), mp_context=multiprocessing.get_context("spawn")) as pool:
        return list(pool.map(train, recipes, [root] * len(recipes), [progress] * len(recipes)))


def load(name: str | CloneRecipe, seed: int = 0, root: Path = DEFAULT_DIR):
    """The saved clone ``name`` of ``seed`` as a :class:`baselines.rl.TrainedAgent`.

    ``.model`` is its ``ActorCriticPolicy``, ``.normalizer`` its ``VecNormalize`` (not training, no
    reward normalisation), ``.act(obs)`` its deterministic action, ``.info`` its ``training.json``;
    ``baselines.rl.evaluate_agent`` scores it. ``name`` may be a recipe (then ``seed`` is its own).
    The saved clone is loaded whatever its key; :func:`is_cached` says whether it is current.
    """
    import pickle

    _require_sb3()
    from stable_baselines3.common.policies import ActorCriticPolicy

    r = name if isinstance(name, CloneRecipe) else recipe(name, seed)
    directory = clone_dir(r, root)
    if not (directory / "policy.pth").is_file():
        raise ValueError(f"no clone saved in {directory} (thermal-bench train-clone trains it)")
    policy = ActorCriticPolicy.load(directory / "policy.pth", device="cpu")
    with open(directory / "vecnormalize.pkl", "rb") as fh:
        normalizer = pickle.load(fh)  # noqa: S301 (our own file; VecNormalize.load needs a venv)
    normalizer.training, normalizer.norm_reward = False, False
    return _agent(r, policy, normalizer, json.loads((directory / "training.json").read_text()))


def load_or_train(r: CloneRecipe, root: Path = DEFAULT_DIR, progress: bool = False):
    """The clone saved for exactly ``r``, trained first if need be."""
    if not is_cached(r, root):
        train(r, root, progress)
    return load(r, root=root)
