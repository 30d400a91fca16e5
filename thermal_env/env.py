"""The Gymnasium environment ``ThermalFOPDT-v0``."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .env_config import ACTION_TYPES, OBSERVATIONS, EnvConfig, as_env_config
from .loop import ClosedLoop
from .scenario import Scenario, as_scenario
from .spec import HORIZON_S, SETPOINT_C, U_MAX, VERSION

__all__ = ["ThermalFOPDTEnv", "REWARD_SCALE", "ACTION_TYPES", "OBSERVATIONS", "OBSERVATION_NAMES"]

#: The episode return times REWARD_SCALE equals minus the episode's cost J.
REWARD_SCALE = 1e4
OBSERVATION_NAMES: tuple[str, ...] = ("e_c", "ec_c_per_s", "integral_c_s", "u_prev", "time_fraction")
_RANDOMIZE_KEYS = ("gain", "time_constant_s", "dead_time_s")
#: Bounds of the observation entries on SPEC's set-up: far outside anything the process can
#: reach (|y| <= K * u_max = 300 degC), so that clipping to them never acts in practice.
OBSERVATION_BOUND = np.array([1e4, 1e6, 1e8, U_MAX, 1.0], dtype=np.float32)


def observation_bounds(scenario: Scenario, pipeline_length: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The observation's (low, high), float32, for ``scenario``'s set-up.

    The error, its rate and the integral get SPEC's bounds (1e4 degC, 1e6 degC/s, 1e8 degC s)
    times the step relative to SPEC's 100 degC (when larger), and times the horizon relative to
    1000 s for the integral; the heater entries get the heater limits. On SPEC's set-up these
    are exactly :data:`OBSERVATION_BOUND` and its negative (with ``[U_MIN, 0]`` low).
    """
    scale = max(1.0, abs(scenario.step_c) / SETPOINT_C)
    span = max(1.0, scenario.horizon_s / HORIZON_S)
    u_min, u_max = scenario.heater_limits
    high = np.array([1e4 * scale, 1e6 * scale, 1e8 * scale * span, u_max, 1.0], dtype=np.float32)
    low = np.array([-1e4 * scale, -1e6 * scale, -1e8 * scale * span, u_min, 0.0], dtype=np.float32)
    pipeline_low = np.full(pipeline_length, u_min, dtype=np.float32)
    pipeline_high = np.full(pipeline_length, u_max, dtype=np.float32)
    return np.concatenate([low, pipeline_low]), np.concatenate([high, pipeline_high])


class ThermalFOPDTEnv(gym.Env):
    r"""Temperature control of a first-order-plus-dead-time thermal process.

    ## Description

    A heater drives the temperature rise *y* (degC above ambient) of a process
    :math:`G(s) = K e^{-\tau s} / (T s + 1)` (K = 1.5 degC per heater unit, T = 120 s,
    tau = 30 s) towards the set-point r = 100 degC, from y = 0 at t = 0, over a horizon
    of 1000 s sampled every Ts = 0.1 s. This is the benchmark of Jin, "Optimized Fuzzy
    PID Temperature Control ... Improved Particle Swarm Optimization" (CAIC 2026), as
    defined exactly in ``docs/benchmark.md``. The ``mode`` picks the plant: ``nominal``,
    ``disturbance`` (20 % load loss at 400 s), ``composite`` (K -10 %, T +25 %) or
    ``drift`` (K and T age linearly over the episode). The agent is never told the mode.

    Any :class:`~thermal_env.Scenario` also sets the loop around the plant: the set-point
    ``setpoint_c``, the ambient ``ambient_c`` where y starts, the heater's range
    ``heater_limits``, the sample time ``sample_time_s`` and the horizon ``horizon_s`` (a TCLab:
    50 degC from 21 degC, 0-100 %, 1 s, 900 s). The numbers below are SPEC's set-up; on
    another, the heater entries and the action map to its heater limits, the time is on its
    samples, and the bounds of e, ec and I grow with its step and horizon
    (:func:`observation_bounds`). SPEC's set-up keeps its spaces to the bit.

    With ``action_type="gains"`` the agent replaces the fuzzy engine of a self-tuning
    fuzzy PID: each step it sends the corrections :math:`(\varphi_p, \varphi_i, \varphi_d)`
    and the controller applies :math:`K_p = \max(0, K_{p0} + K_{up}\varphi_p)` (and
    likewise Ki, Kd) with conditional-integration anti-windup. With
    ``action_type="heater"`` the agent drives the heater directly.

    ## Action Space

    ``gains``: ``Box(-1, 1, (3,), float32)``, the corrections (phi_p, phi_i, phi_d).
    ``heater``: ``Box(-1, 1, (1,), float32)``, mapped linearly to u in [0, 200].
    Out-of-range actions are clipped to the box; NaN actions raise ``ValueError``. An
    action is held for one control interval (``control_interval_s``); in ``gains``
    mode the PID law itself still runs at every 0.1 s sample with the held corrections.

    ## Observation Space

    ``Box(float32, (5,))``, measured at the start of the step's first sample k:

    | index | name | unit | bounds |
    |---|---|---|---|
    | 0 | e = r - y_measured | degC | [-1e4, 1e4] |
    | 1 | ec = (e_k - e_{k-1}) / Ts (0 at k = 0) | degC / s | [-1e6, 1e6] |
    | 2 | integral of e held by the controller, I_{k-1} | degC s | [-1e8, 1e8] |
    | 3 | previous heater command u_{k-1} | heater units | [0, 200] |
    | 4 | t_k / horizon | 1 | [0, 1] |

    The bounds lie far beyond what the process can reach; observations are clipped to
    them. In ``heater`` mode entry 2 is the plain running integral of e.
    ``FuzzyPIDPolicy`` computes the fuzzy engine's action from entries 0 and 1 alone.

    With ``observation="markov"``, ``Box(float32, (5 + n,))``: the five entries above, then the
    heater commands still in the dead-time pipeline, the state a 30 s dead time hides from the
    default observation:

    | index | name | unit | bounds |
    |---|---|---|---|
    | 5 ... 4 + n | u averaged over each of the last n control intervals, oldest first (0 before 0 s) | heater units | [0, 200] |

    n = ceil(tau / control interval) for the scenario's dead time tau (the upper end of
    ``randomize["dead_time_s"]`` if that is drawn, or ``markov_window_s`` if given): 30 values
    at 1 s on the benchmark's plants.
    In ``heater`` mode each value is the command the agent sent for that interval, so
    (y, the pipeline) is the plant's whole state; in ``gains`` mode it is the interval's mean of
    the PID's per-sample commands, and the controller's own state is entries 2 (I) and 1 (ec,
    from which e_prev follows).

    ## Rewards

    ``reward="cost"`` (the default): minus the increase of the cost
    :math:`J = \sum t_k |e_k| T_s + 10^{-3} \sum u_k^2 T_s` over the step's samples, divided by
    ``REWARD_SCALE`` = 1e4, so that ``REWARD_SCALE * episode_return == -evaluate(...)["cost"]``
    for the same controller. Its weight t grows tenfold over the episode: the same error costs
    ten times more at 1000 s than at 100 s.

    ``reward="abs_error"``: a shaped, stationary training reward, minus the mean normalised
    absolute error over the step's samples, :math:`-\sum_k |r - y_k| T_s / (|r - y_0| \Delta t)`
    (:math:`\Delta t` the step's duration, y the true temperature): -1 per step far from r, 0
    on it, the same weight at every time and for any control interval. No control-effort term.

    Whatever the reward, the score is the benchmark's cost: ``info["metrics"]`` at the end of
    the episode (``info["metrics"]["cost"]``) does not depend on it.

    ## Starting State

    y = ambient (0 on SPEC's set-up), an empty dead-time line (v[j] = 0 for j < 0), I = 0,
    u_prev = 0. The plant is
    deterministic; with ``noise_std_c > 0`` the measurement noise, and with
    ``randomize`` the plant parameters, are drawn from ``self.np_random`` at reset.

    ## Episode End

    The episode is truncated (``truncated=True``) when the horizon of 1000 s
    (10 000 samples) is reached; it never terminates. The final step's ``info``
    holds ``info["metrics"]``: the metrics of ``thermal_env.evaluate`` computed on
    the true (noise-free) 0.1 s samples (a scenario's own horizon and samples on another
    set-up). The env ends its episodes itself, so ``ThermalFOPDT-v0`` is registered without a
    ``TimeLimit``; ``env.spec.max_episode_steps`` is the env's own step count,
    :attr:`max_episode_steps`: ceil(samples / samples per control interval), 10 000 at 0.1 s,
    1 000 at 1 s, 143 at 7 s on SPEC's set-up. ``gym.make(..., max_episode_steps=N)`` still
    wraps gymnasium's ``TimeLimit``, which truncates after N steps if that comes first (without
    ``info["metrics"]``, which only the episode's end gives).

    ## Arguments

    ```python
    import gymnasium as gym
    from thermal_env import EnvConfig
    config = EnvConfig(action_type="heater", control_interval_s=1.0, observation="markov")
    env = gym.make("ThermalFOPDT-v0", mode="composite", config=config)
    # the same env: the fields of EnvConfig as keywords
    env = gym.make("ThermalFOPDT-v0", mode="composite", action_type="heater", control_interval_s=1.0,
                   observation="markov")
    ```

    The plant's side:

    * ``mode`` ("nominal"): "nominal", "disturbance", "composite", "drift", or any
      ``thermal_env.Scenario`` (your own plant, including dead times that are not a
      multiple of 0.1 s, load step and drift).
    * ``randomize`` (None): ranges ``{"gain": (lo, hi), "time_constant_s": (lo, hi),
      "dead_time_s": (lo, hi)}`` (any subset) drawn uniformly at each reset; only in the
      scenarios without drift. Dead times need not be whole samples: they are
      discretised exactly (``thermal_env.scenario``).
    * ``render_mode`` (None): "rgb_array" returns the response so far (y, r, u) as an
      RGB uint8 image.

    The agent interface, ``config`` (``EnvConfig()``): a :class:`thermal_env.EnvConfig`, frozen
    and validated when it is made, or a mapping of its fields; or its fields as keywords (not
    both). The fields, with their defaults:

    * ``action_type`` ("gains"): "gains" or "heater".
    * ``gains`` (None, i.e. ``DEFAULT_GAINS``): the base gains and output scalings used with
      ``action_type="gains"`` (Ke and Kec are not used: the agent is the fuzzy engine).
    * ``control_interval_s`` (None: one sample, 0.1 s on SPEC's set-up): seconds per step, a
      multiple of the scenario's sample time (on a scenario sampled at 1 s, one sample is 1 s); the last
      step is shorter if it does not divide the horizon.
    * ``noise_std_c`` (0.0): standard deviation of the measurement noise, degC.
    * ``observation`` ("default"): "default" (the five entries) or "markov" (with the dead-time
      pipeline, see Observation Space).
    * ``reward`` ("cost"): the training reward, "cost" or "abs_error" (see Rewards).
    * ``markov_window_s`` (None): with ``observation="markov"``, the seconds of past commands to
      append (n = ceil(window / control interval)); by default the scenario's dead time. Fix it
      to run an agent trained on one dead time on plants with another: its observation keeps
      the size it was trained with (the most recent commands).

    The env keeps the config as ``env.unwrapped.config``.

    ## Version History

    * v0: the initial version, SPEC of thermal-fopdt-bench 0.1. Since the scenarios, ``mode`` also
      takes a ``Scenario`` and randomised dead times are no longer rounded to whole
      samples; the four modes' numbers are unchanged.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        mode: str | Scenario = "nominal",
        *,
        config: EnvConfig | Mapping[str, Any] | None = None,
        randomize: dict[str, tuple[float, float]] | None = None,
        render_mode: str | None = None,
        **interface: Any,
    ) -> None:
        self.scenario = as_scenario(mode)
        self.mode = mode if isinstance(mode, str) else self.scenario.name
        #: The agent interface: ``config``, or the one the keywords ``interface`` give.
        self.config = config = as_env_config(config, **interface)
        self.action_type = config.action_type
        self.gains = config.gains_array
        setup = self.scenario
        self.steps_per_action = config.samples_per_interval_on(setup.sample_time_s, setup.horizon_s)
        self.control_interval_s = self.steps_per_action * setup.sample_time_s
        self.noise_std_c = config.noise_std_c
        self.randomize = _check_randomize(randomize, self.scenario)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode

        self.observation_type = config.observation
        #: Commands in the dead-time pipeline that the Markov observation appends (one per control interval),
        #: over the longest dead time the env can draw unless ``markov_window_s`` fixes the window.
        self.pipeline_length = config.pipeline_length(
            self.randomize.get("dead_time_s", (0.0, self.scenario.plant.dead_time_s))[1], setup.sample_time_s,
            setup.horizon_s)

        n_act = config.action_size
        self._n_actions = n_act
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        low, high = observation_bounds(self.scenario, self.pipeline_length)
        self._low_floats, self._high_floats = tuple(low[:5].tolist()), tuple(high[:5].tolist())
        self.observation_space = spaces.Box(low=low, high=high, dtype=np.float32)
        self._u_min, self._u_max = self.scenario.heater_limits
        source = "phi" if self.action_type == "gains" else "heater"
        self._loop = ClosedLoop(self.scenario, self.gains, source=source,
                                record=render_mode is not None or config.observation == "markov")
        self.reward_type = config.reward
        self._reward_is_cost = config.reward == "cost"
        self._step_size_c = abs(self.scenario.step_c)  # never 0: a Scenario refuses setpoint_c == ambient_c
        self._needs_reset = True
        self._spec: gym.envs.registration.EnvSpec | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        scenario = self._draw_scenario() if self.randomize else None
        n = self.scenario.n_samples
        noise = self.np_random.normal(0.0, self.noise_std_c, n) if self.noise_std_c > 0.0 else None
        self._loop.reset(scenario, noise)
        self._needs_reset = False
        return self._observation(), {}

    def step(self, action):
        if self._needs_reset:
            raise RuntimeError("call reset() before step(), and after an episode has ended")
        # Python floats, not numpy calls, on this hot path: np.isfinite and np.clip on three
        # numbers cost 3.5 us of a 10 us step. The same IEEE operations give the same bits.
        act = np.asarray(action, dtype=np.float64).ravel().tolist()
        if len(act) != self._n_actions:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {np.shape(action)}")
        if not all(map(math.isfinite, act)):
            raise ValueError(f"action must be finite numbers in [-1, 1], got {action!r}")
        act = [-1.0 if a < -1.0 else 1.0 if a > 1.0 else a for a in act]
        if self.action_type == "heater":
            act = self._u_min + (act[0] + 1.0) * 0.5 * (self._u_max - self._u_min)
        loop = self._loop
        if self._reward_is_cost:
            cost_before = loop.cost
            loop.advance(self.steps_per_action, act)
            reward = -(loop.cost - cost_before) / REWARD_SCALE
        else:
            iae_before = loop.iae
            ran = loop.advance(self.steps_per_action, act)
            reward = abs_error_reward(loop.iae, iae_before, self._step_size_c, ran * self.scenario.sample_time_s)
        truncated = loop.done
        info: dict[str, Any] = {}
        if truncated:
            info["metrics"] = loop.metrics()
            self._needs_reset = True
        return self._observation(), float(reward), False, truncated, info

    @property
    def max_episode_steps(self) -> int:
        """Steps (actions) of an episode: the scenario's samples over the control interval, rounded up."""
        return -(-self.scenario.n_samples // self.steps_per_action)

    @property
    def spec(self) -> gym.envs.registration.EnvSpec | None:
        """The ``EnvSpec`` ``gym.make`` gave, with ``max_episode_steps`` this env's own if it gave none."""
        return self._spec

    @spec.setter
    def spec(self, spec: gym.envs.registration.EnvSpec | None) -> None:
        # gym.make sets the spec after __init__; without a TimeLimit its count would be None.
        if spec is not None and spec.max_episode_steps is None:
            spec = dataclasses.replace(spec, max_episode_steps=self.max_episode_steps)
        self._spec = spec

    @property
    def episode_scenario(self) -> Scenario:
        """The scenario of the current episode: ``scenario``, or the plant drawn at reset with ``randomize``."""
        return self._loop.scenario

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from ._render import response_image

        trajectory = self._loop.trajectory()
        return response_image(trajectory["y"], trajectory["u"], title=f"{VERSION} ({self.mode})",
                               scenario=self._loop.scenario)

    def _observation(self) -> np.ndarray:
        # Clipped in float64, then rounded to float32: the same bits as rounding first and
        # clipping in float32, because every bound is a float32 number (and rounding is monotonic).
        base = np.array([lo if x < lo else hi if x > hi else x
                         for x, lo, hi in zip(self._loop.observation(), self._low_floats, self._high_floats,
                                              strict=True)],
                        dtype=np.float32)
        if not self.pipeline_length:
            return base
        pipeline = self._loop.pipeline(self.pipeline_length, self.steps_per_action)
        return np.concatenate([base, pipeline.astype(np.float32)])

    def _draw_scenario(self) -> Scenario:
        # a fixed order of draws, so that a seed gives the same plant whatever the dict's order
        drawn = {key: self.np_random.uniform(*self.randomize[key]) for key in _RANDOMIZE_KEYS if key in self.randomize}
        return dataclasses.replace(self.scenario, plant=dataclasses.replace(self.scenario.plant, **drawn))


def abs_error_reward(iae_after, iae_before, step_size_c: float, duration_s):
    """The ``"abs_error"`` reward of a step: minus the mean of |r - y| / |step| over its ``duration_s``.

    ``iae_after`` and ``iae_before`` are the IAE (degC s) after and before the step, floats or
    arrays (the vector env's lanes): one formula for both envs, so that they give the same bits.
    """
    return -(iae_after - iae_before) / (step_size_c * duration_s)


def _check_randomize(randomize, scenario: Scenario) -> dict[str, tuple[float, float]]:
    if not randomize:
        return {}
    if scenario.drift is not None:
        raise ValueError("randomize is not available with a drifting scenario (the 'drift' mode), which ages its own plant")
    checked = {}
    for key, bounds in randomize.items():
        if key not in _RANDOMIZE_KEYS:
            raise ValueError(f"randomize keys must be among {_RANDOMIZE_KEYS}, got {key!r}")
        lo, hi = (float(v) for v in bounds)
        lowest_ok = lo >= 0.0 if key == "dead_time_s" else lo > 0.0
        if not (np.isfinite(lo) and np.isfinite(hi) and lowest_ok and lo <= hi):
            rule = "0 <= lo <= hi" if key == "dead_time_s" else "0 < lo <= hi"
            raise ValueError(f"randomize[{key!r}] must be a finite range (lo, hi) with {rule}, got {bounds!r}")
        checked[key] = (lo, hi)
    return checked
