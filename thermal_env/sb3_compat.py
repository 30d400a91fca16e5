"""stable-baselines3's conventions in :func:`~thermal_env.evaluate_policy`, by duck typing.

An SB3 model (``PPO``, ``SAC``, any ``BaseAlgorithm``, or a bare ``policy``) is an object with
``predict(observation, deterministic=...) -> (action, state)``; its observation statistics are a
saved ``VecNormalize`` (``VecNormalize.save`` pickles it). Neither needs stable-baselines3
here: a model is called through ``predict``, and unpickling a ``VecNormalize`` imports SB3 by
itself. This module never imports stable-baselines3, so ``thermal_env`` keeps working without the
``rl`` extra.
"""

from __future__ import annotations

import inspect
import os
import pickle
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["as_action_function", "as_observation_normalizer"]


def as_action_function(policy: Any) -> Callable[[np.ndarray], Any]:
    """``observation -> action`` for a callable, an SB3 model or an SB3 model's bound ``predict``.

    Parameters
    ----------
    policy : callable or object with ``predict``
        * an object with a callable ``predict`` (an SB3 model or policy): called as
          ``predict(obs, deterministic=True)``, its action taken from the ``(action, state)`` it
          returns; this comes before ``__call__`` (an SB3 policy is also a callable torch module);
        * a bound method named ``predict`` (``model.predict``): likewise called with
          ``deterministic=True``, since SB3's default samples from the policy;
        * any other callable ``obs -> action``; if it returns SB3's ``(action, state)`` pair (a
          tuple of an array and None or a tuple), the action is taken from it.

    Returns
    -------
    callable
        ``obs -> action``, deterministic for SB3's models.

    Raises
    ------
    ValueError
        If ``policy`` is none of these.
    """
    if inspect.ismethod(policy) and policy.__name__ == "predict":
        return _deterministic(policy)
    predict = getattr(policy, "predict", None)
    if callable(predict) and not inspect.isroutine(policy):
        return _deterministic(predict)
    if not callable(policy):
        raise ValueError("policy must be callable (observation -> action), or an SB3 model (an object with "
                         f"predict(obs, deterministic=True) -> (action, state)) or its predict, got {policy!r}")

    def act(obs: np.ndarray) -> Any:
        return _action_of(policy(obs))

    return act


def _deterministic(predict: Callable[..., Any]) -> Callable[[np.ndarray], Any]:
    def act(obs: np.ndarray) -> Any:
        return _action_of(predict(obs, deterministic=True))

    return act


def _action_of(result: Any) -> Any:
    """The action of SB3's ``(action, state)``, or ``result`` itself if it is not such a pair."""
    if isinstance(result, tuple) and len(result) == 2 and isinstance(result[0], np.ndarray) \
            and (result[1] is None or isinstance(result[1], tuple)):
        return result[0]
    return result


def as_observation_normalizer(vec_normalize: Any, observation_shape: tuple[int, ...]
                              ) -> Callable[[np.ndarray], np.ndarray] | None:
    """The frozen observation normalisation of a saved ``VecNormalize``, or None for None.

    Parameters
    ----------
    vec_normalize : None, str, os.PathLike or VecNormalize
        The ``.pkl`` that ``VecNormalize.save`` writes, or the object (anything with
        ``normalize_obs`` and ``obs_rms``). Its ``normalize_obs`` is applied to each
        observation: the running mean and variance as they were saved, never updated (it does
        not update them; ``training`` is not consulted), clipped to ``clip_obs``; its reward
        normalisation plays no part.
    observation_shape : tuple of int
        The env's single observation shape, which the statistics must have.

    Returns
    -------
    callable or None
        ``obs -> normalised obs`` (one observation or a batch of them), or None.

    Raises
    ------
    ValueError
        If the file does not exist or does not hold a ``VecNormalize``, if ``vec_normalize`` is of
        another type, or if its statistics are not of ``observation_shape``.
    """
    if vec_normalize is None:
        return None
    if isinstance(vec_normalize, (str, os.PathLike)):
        vec_normalize = _load(Path(vec_normalize))
    normalize_obs = getattr(vec_normalize, "normalize_obs", None)
    obs_rms = getattr(vec_normalize, "obs_rms", None)
    if not callable(normalize_obs) or obs_rms is None:
        raise ValueError("vec_normalize must be None, the path of a VecNormalize saved with VecNormalize.save, or a "
                         f"VecNormalize (with normalize_obs and obs_rms), got {type(vec_normalize).__name__}")
    shape = np.shape(getattr(obs_rms, "mean", None))
    if isinstance(obs_rms, dict) or tuple(shape) != tuple(observation_shape):
        got = "a dict of statistics" if isinstance(obs_rms, dict) else f"shape {tuple(shape)}"
        raise ValueError(f"vec_normalize holds observation statistics of {got}, but the env's observation has shape "
                         f"{tuple(observation_shape)}: was it saved for another env configuration?")
    return normalize_obs


def _load(path: Path) -> Any:
    if not path.is_file():
        raise ValueError(f"vec_normalize: no file {str(path)!r} (the .pkl VecNormalize.save writes)")
    try:
        with path.open("rb") as fh:
            # SB3's own format: VecNormalize.load would also need a venv, which the statistics do not use.
            return pickle.load(fh)  # noqa: S301 (a file the user names, as VecNormalize.load reads it)
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, IndexError, TypeError, ValueError) as exc:
        raise ValueError(f"vec_normalize: {str(path)!r} is not a pickled VecNormalize ({type(exc).__name__}: {exc})"
                         ) from exc
