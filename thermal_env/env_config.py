"""``EnvConfig``: the agent's side of ``ThermalFOPDT-v0`` as one frozen, validated value.

The benchmark has two sides. The *plant* (:class:`~thermal_env.Scenario`: the process, the load
step, the drift, and the env's ``randomize`` ranges, which draw plants) is what the agent
controls; the *agent interface* (:class:`EnvConfig`) is how it controls it: what an action is,
how long it is held, what the agent sees. The env, the native vector env, the rollouts
(:func:`~thermal_env.evaluate_policy`, :func:`~thermal_env.simulate_policy`,
:func:`~thermal_env.evaluate_policy_many`) and the RL agents all take the interface as one
``config=EnvConfig(...)``, or as its fields given as keywords, which :func:`as_env_config`
turns into the same config::

    from thermal_env import EnvConfig, ThermalFOPDTEnv

    config = EnvConfig(action_type="heater", control_interval_s=1.0, observation="markov")
    env = ThermalFOPDTEnv("composite", config=config)    # == ThermalFOPDTEnv("composite", action_type="heater", ...)
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .gains import DEFAULT_GAINS, as_gain_array
from .spec import HORIZON_S, N_SAMPLES, SAMPLE_TIME_S

__all__ = ["EnvConfig", "as_env_config", "ACTION_TYPES", "OBSERVATIONS", "REWARDS"]

#: What an action is: fuzzy corrections of a PID's gains, or the heater command itself.
ACTION_TYPES: tuple[str, ...] = ("gains", "heater")
#: What the agent sees: the five entries, or those and the dead-time pipeline.
OBSERVATIONS: tuple[str, ...] = ("default", "markov")
#: What the agent is rewarded with: minus the benchmark's cost increment, or a shaped, stationary error.
REWARDS: tuple[str, ...] = ("cost", "abs_error")


def _is_real(value: Any) -> bool:
    """A real number (Python or NumPy), not a bool."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


@dataclass(frozen=True)
class EnvConfig:
    """The agent interface of ``ThermalFOPDT-v0``: actions, their timing, the observation.

    Frozen and hashable (a cache key, a dict key, an argument shared by many envs); every field
    is checked when the config is made, so a bad value fails here, naming the parameter and
    its valid range, not at the first step. ``dataclasses.replace(config, ...)`` makes a
    checked variant. The plant is not part of it: that is the env's ``mode`` (a mode name or
    a :class:`~thermal_env.Scenario`) and ``randomize``.

    Parameters
    ----------
    action_type : {"gains", "heater"}
        ``"gains"``: the agent replaces the fuzzy engine of the self-tuning fuzzy PID and sends
        the corrections (phi_p, phi_i, phi_d) in [-1, 1]^3; ``"heater"``: the agent sends the
        heater command, [-1, 1] mapped linearly to u in [0, 200].
    gains : GainSet, mapping or array of 8 numbers, optional
        The base gains and output scalings the corrections act on (``action_type="gains"``);
        ``None`` means :data:`~thermal_env.DEFAULT_GAINS`. Ke and Kec are not used (the agent
        is the fuzzy engine). Stored as a tuple of 8 floats in the order
        :data:`~thermal_env.GAIN_NAMES`.
    control_interval_s : float, optional
        Seconds each action is held, > 0: a multiple of the scenario's sample time within its
        horizon (SPEC: of 0.1 s in [0.1, 1000]; the env checks it against its scenario); the
        last step of an episode is shorter if it does not divide the horizon. ``None`` (the
        default): one sample of the scenario, 0.1 s on SPEC's set-up, 1 s on a TCLab's.
    noise_std_c : float
        Standard deviation (degC, >= 0) of the Gaussian measurement noise added to what the
        agent sees; the metrics are on the true temperature.
    observation : {"default", "markov"}
        The five entries, or those and the heater commands still in the dead-time pipeline
        (see ``ThermalFOPDTEnv``).
    markov_window_s : float, optional
        With ``observation="markov"``, the seconds of past commands to append, > 0 and at most
        the scenario's horizon (the env checks that); ``None``: the plant's dead time. Fix it to
        keep an agent's input size on plants with other dead times. Ignored with
        ``observation="default"``.
    reward : {"cost", "abs_error"}
        The training reward; the score is always the benchmark's cost, ``info["metrics"]["cost"]``,
        whatever the reward. ``"cost"`` (the default): minus the step's increase of the cost J
        (ITAE + 1e-3 ISU) over ``REWARD_SCALE``, so that the return is -J / 1e4; its ITAE weight
        t grows tenfold over the episode, so a unit of error late costs ten times one early.
        ``"abs_error"``: minus the mean normalised absolute error over the step's samples,
        ``-sum |r - y_k| Ts / (|step| * interval)``, on the true (noise-free) temperature: the
        ITAE's integrand without its weight t, the same for an error at any time (stationary),
        about -1 per step while y is far from r and 0 on it, whatever the control interval. Over
        the interval rather than at its end, so that an overshoot between two decisions is
        seen at any interval. It leaves out the control effort (1e-3 ISU, at most a few percent
        of the cost of a good controller).

    Raises
    ------
    ValueError
        If a field is outside its valid range; the message names the field and the range.

    Examples
    --------
    >>> from thermal_env import EnvConfig
    >>> config = EnvConfig(action_type="heater", control_interval_s=1.0, observation="markov",
    ...                    markov_window_s=30.0)
    >>> config.samples_per_interval, config.steps_per_episode, config.pipeline_length(dead_time_s=30.0)
    (10, 1000, 30)
    >>> config.as_kwargs()
    {'action_type': 'heater', 'control_interval_s': 1.0, 'observation': 'markov', 'markov_window_s': 30.0}
    >>> EnvConfig.from_kwargs(config.as_kwargs()) == config
    True
    """

    action_type: str = "gains"
    gains: tuple[float, ...] | None = None
    control_interval_s: float | None = None
    noise_std_c: float = 0.0
    observation: str = "default"
    markov_window_s: float | None = None
    reward: str = "cost"

    def __post_init__(self) -> None:
        if not isinstance(self.action_type, str) or self.action_type not in ACTION_TYPES:
            raise ValueError(f"action_type must be one of {ACTION_TYPES}, got {self.action_type!r}")
        if self.gains is not None:
            object.__setattr__(self, "gains", tuple(as_gain_array(self.gains).tolist()))
        interval = self.control_interval_s
        if interval is not None:
            if not (_is_real(interval) and np.isfinite(interval) and interval > 0.0):
                raise ValueError(f"control_interval_s must be a number of seconds > 0 or None (one sample; on SPEC's "
                                 f"set-up a multiple of {SAMPLE_TIME_S} s between {SAMPLE_TIME_S} and {HORIZON_S:g}), "
                                 f"got {interval!r}")
            object.__setattr__(self, "control_interval_s", float(interval))
        noise = self.noise_std_c
        if not _is_real(noise) or not np.isfinite(noise) or noise < 0.0:
            raise ValueError(f"noise_std_c must be a finite number >= 0 (degC), got {noise!r}")
        object.__setattr__(self, "noise_std_c", float(noise))
        if not isinstance(self.observation, str) or self.observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {OBSERVATIONS}, got {self.observation!r}")
        window = self.markov_window_s
        if window is not None:
            if not _is_real(window) or not (0.0 < window < math.inf):
                raise ValueError(f"markov_window_s must be a number of seconds > 0 (at most the horizon, "
                                 f"{HORIZON_S:g} s on SPEC's set-up), or None (the plant's dead time), got {window!r}")
            object.__setattr__(self, "markov_window_s", float(window))
        if not isinstance(self.reward, str) or self.reward not in REWARDS:
            raise ValueError(f"reward must be one of {REWARDS}, got {self.reward!r}")

    # ------------------------------------------------------------------ derived quantities

    @property
    def samples_per_interval(self) -> int:
        """Samples per control interval (per action, per env step) on SPEC's set-up (0.1 s samples)."""
        return self.samples_per_interval_on(SAMPLE_TIME_S, HORIZON_S)

    @property
    def steps_per_episode(self) -> int:
        """Env steps (actions) in an episode on SPEC's set-up: the 10 000 samples over
        :attr:`samples_per_interval`, rounded up."""
        return -(-N_SAMPLES // self.samples_per_interval)

    def samples_per_interval_on(self, sample_time_s: float, horizon_s: float) -> int:
        """Samples per control interval on a scenario of sample time ``sample_time_s`` and horizon ``horizon_s``.

        Raises
        ------
        ValueError
            If ``control_interval_s`` is not a whole multiple of the sample time within the horizon.
        """
        interval = self.control_interval_s
        if interval is None:  # one sample of the scenario
            return 1
        samples = round(interval / sample_time_s)
        if samples < 1 or samples * sample_time_s > horizon_s * (1 + 1e-12) \
                or abs(samples * sample_time_s - interval) > 1e-9 * max(1.0, interval):
            raise ValueError(f"control_interval_s must be a multiple of {sample_time_s:g} s (the scenario's sample "
                             f"time) between {sample_time_s:g} and {horizon_s:g} s, got {interval!r}")
        return samples

    @property
    def action_size(self) -> int:
        """Entries of an action: 3 (phi_p, phi_i, phi_d) with ``"gains"``, 1 (the heater) with ``"heater"``."""
        return 3 if self.action_type == "gains" else 1

    @property
    def gains_array(self) -> np.ndarray:
        """The base gains as float64, shape (8,): :attr:`gains`, or ``DEFAULT_GAINS`` if that is None."""
        return as_gain_array(DEFAULT_GAINS if self.gains is None else self.gains)

    def pipeline_length(self, dead_time_s: float, sample_time_s: float = SAMPLE_TIME_S,
                        horizon_s: float = HORIZON_S) -> int:
        """Commands the Markov observation appends on a plant of dead time ``dead_time_s`` (0 with ``"default"``).

        One per control interval over :attr:`markov_window_s`, or over ``dead_time_s`` if that
        is None: n = ceil(window / control interval), at most the horizon (by default SPEC's
        set-up: 0.1 s samples over 1000 s).
        """
        if self.observation != "markov":
            return 0
        window_s = dead_time_s if self.markov_window_s is None else self.markov_window_s
        if self.markov_window_s is not None and window_s > horizon_s:
            raise ValueError(f"markov_window_s must be at most the horizon, {horizon_s:g} s, got {window_s!r}")
        n_samples = round(horizon_s / sample_time_s)
        samples = min(math.ceil(window_s / sample_time_s - 1e-9), n_samples)
        return math.ceil(samples / self.samples_per_interval_on(sample_time_s, horizon_s))

    # ------------------------------------------------------------------ conversions

    def as_kwargs(self, full: bool = False) -> dict[str, Any]:
        """The config as JSON-ready keyword arguments of the env (gains as a list of floats).

        Parameters
        ----------
        full : bool
            Every field if True. Otherwise ``action_type`` (it fixes the action space) and the
            fields that differ from their defaults: the short form that the RL agents' recipes
            record (``results/rl/*/seed-*/config.json``, ``"env_kwargs"``).

        Returns
        -------
        dict of str to str, float, list of float or None
            ``EnvConfig.from_kwargs(config.as_kwargs(full)) == config``, and
            ``gym.make("ThermalFOPDT-v0", **config.as_kwargs())`` makes the env of this config.
        """
        kwargs: dict[str, Any] = {}
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if full or field.name == "action_type" or value != field.default:
                kwargs[field.name] = list(value) if isinstance(value, tuple) else value
        return kwargs

    @classmethod
    def from_kwargs(cls, kwargs: Mapping[str, Any]) -> EnvConfig:
        """The config of the keyword arguments ``kwargs`` (the fields of :class:`EnvConfig`, any subset).

        Raises
        ------
        TypeError
            If ``kwargs`` has a key that is not a field, as a call with an unexpected keyword.
        ValueError
            If a value is outside its valid range (see :class:`EnvConfig`).
        """
        names = tuple(field.name for field in dataclasses.fields(cls))
        unknown = sorted(set(kwargs) - set(names))
        if unknown:
            raise TypeError(f"unexpected keyword argument(s) {unknown}: the agent interface (EnvConfig) takes {names}")
        return cls(**kwargs)


def as_env_config(config: EnvConfig | Mapping[str, Any] | None = None, /, **interface: Any) -> EnvConfig:
    """The one place that turns the agent-interface arguments into an :class:`EnvConfig`.

    Parameters
    ----------
    config : EnvConfig, mapping or None
        The config, or a mapping of its fields (e.g. ``EnvConfig.as_kwargs()`` read from JSON).
    **interface
        The fields of :class:`EnvConfig` as keywords (``action_type=..., gains=..., ...``), when
        ``config`` is None: the keyword form of the env, the vector env and the rollouts.

    Returns
    -------
    EnvConfig

    Raises
    ------
    ValueError
        If both ``config`` and keywords are given, or ``config`` is neither an EnvConfig nor a
        mapping; also :class:`EnvConfig`'s errors for bad values.
    TypeError
        For a keyword that is not a field of :class:`EnvConfig`.
    """
    if config is None:
        return EnvConfig.from_kwargs(interface)
    if interface:
        raise ValueError(f"give the agent interface either as config=EnvConfig(...) or as keywords, not both: "
                         f"got config and {sorted(interface)}")
    if isinstance(config, EnvConfig):
        return config
    if isinstance(config, Mapping):
        return EnvConfig.from_kwargs(config)
    raise ValueError(f"config must be an EnvConfig or a mapping of its fields, got {config!r}")
