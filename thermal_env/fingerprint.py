"""A behaviour fingerprint of an env configuration: what an agent trained on it has seen.

A cache of trained agents must be thrown away when the env behaves differently, and only then:
a refactoring of this package that keeps every number must not retrain anything, and a change
of the reward must. A digest of the source cannot tell the two apart; the behaviour can.
:func:`behaviour_fingerprint` plays a fixed, seeded action sequence through the single env
(``gym.make``) and the native vector env (``gym.make_vec``) of one configuration, past the end
of an episode (so truncation, the final metrics and the autoreset are covered), and hashes
every observation, reward, flag and final metric bit for bit.

It uses only the public Gymnasium entry points and keyword arguments, so the same function
can fingerprint the env of an older checkout (``benchmarks/agent_fingerprints.py``).
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

__all__ = ["behaviour_fingerprint", "FINGERPRINT_SEED"]

#: The seed of the action sequence and of every ``reset``.
FINGERPRINT_SEED = 20260101
#: Steps played past the first episode's end (into the autoreset episode).
_EXTRA_STEPS = 3


def behaviour_fingerprint(num_envs: int, env_kwargs: dict, env_id: str = "ThermalFOPDT-v0") -> str:
    """A 16-hex-digit hash of the env's observations, rewards, flags and final metrics under a
    fixed action sequence, in the single env and in a vector env of ``num_envs`` lanes.

    Parameters
    ----------
    num_envs : int
        The vector env's lanes (an agent's ``n_envs``).
    env_kwargs : dict
        The keyword arguments of ``gym.make(env_id, ...)`` (JSON-ready values: lists for arrays).
    env_id : str
        A registered env id.
    """
    import gymnasium as gym

    import thermal_env  # noqa: F401  (registers the env ids)

    kwargs = {k: (np.asarray(v, dtype=float) if isinstance(v, list) else v) for k, v in env_kwargs.items()}
    digest = hashlib.sha256(json.dumps({"num_envs": num_envs, "env_kwargs": env_kwargs}, sort_keys=True).encode())
    env = gym.make(env_id, **kwargs)
    try:
        _play_single(env, digest)
    finally:
        env.close()
    envs = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)
    try:
        _play_vector(envs, digest)
    finally:
        envs.close()
    return digest.hexdigest()[:16]


def _actions(space, rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    low, high = np.broadcast_to(space.low, shape), np.broadcast_to(space.high, shape)
    return rng.uniform(low, high).astype(space.dtype)


def _update(digest, *arrays) -> None:
    for array in arrays:
        array = np.ascontiguousarray(array)
        digest.update(f"{array.dtype.str}{array.shape}".encode())
        digest.update(array.tobytes())


def _metrics(digest, metrics: dict) -> None:
    for name in sorted(metrics):
        _update(digest, np.asarray(metrics[name], dtype=np.float64))


def _play_single(env, digest) -> None:
    rng = np.random.default_rng(FINGERPRINT_SEED)
    obs, _ = env.reset(seed=FINGERPRINT_SEED)
    _update(digest, obs)
    extra = None
    while extra is None or extra > 0:
        obs, reward, terminated, truncated, info = env.step(_actions(env.action_space, rng, env.action_space.shape))
        _update(digest, obs, np.float64(reward), np.bool_(terminated), np.bool_(truncated))
        if extra is not None:
            extra -= 1
        elif terminated or truncated:
            _metrics(digest, info["metrics"])
            obs, _ = env.reset()
            _update(digest, obs)
            extra = _EXTRA_STEPS


def _play_vector(envs, digest) -> None:
    rng = np.random.default_rng(FINGERPRINT_SEED)
    obs, _ = envs.reset(seed=FINGERPRINT_SEED)
    _update(digest, obs)
    space = envs.single_action_space
    extra = None
    while extra is None or extra > 0:
        obs, rewards, terminated, truncated, infos = envs.step(_actions(space, rng, (envs.num_envs, *space.shape)))
        _update(digest, obs, rewards, terminated, truncated)
        if extra is not None:
            extra -= 1
        elif np.any(terminated | truncated):
            _metrics(digest, {k: v for k, v in infos["metrics"].items() if not k.startswith("_")})
            extra = _EXTRA_STEPS
