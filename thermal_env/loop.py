"""The one boundary between the compiled kernel and Python: :class:`ClosedLoop` and :func:`batch_metrics`.

Everything that runs the benchmark's closed loop (``evaluate``, ``simulate``, the floors, the
env, ``evaluate_policy``) goes through these two, or through their many-episode forms
:class:`ClosedLoops` (the native vector env) and :class:`ScenarioLoops` (``evaluate_policy_many``);
none of them touches the kernel's arrays.
"""

from __future__ import annotations

import numpy as np

from . import kernel, lanes
from .fuzzy import fuzzy_table
from .gains import DEFAULT_GAINS, as_gain_array
from .scenario import Scenario, as_scenario, plant_profile
from .spec import GAMMA

__all__ = ["ClosedLoop", "ClosedLoops", "SOURCES", "ScenarioLoops", "batch_metrics", "metric_names", "metrics_dict"]

METRIC_NAMES = kernel.METRIC_NAMES
#: Where the heater command comes from: the gain set's own fuzzy engine, corrections
#: (phi_p, phi_i, phi_d) given to :meth:`ClosedLoop.advance`, or the heater command itself.
SOURCES: dict[str, int] = {"fuzzy": kernel.SOURCE_FUZZY, "phi": kernel.SOURCE_PHI, "heater": kernel.SOURCE_HEATER}
_ACTION_SIZE = {kernel.SOURCE_FUZZY: 0, kernel.SOURCE_PHI: 3, kernel.SOURCE_HEATER: 1}
_ROW = kernel.ROW
#: The state rows the observation reads, as one slice, and each one's place in it.
_OBSERVED_ROWS = tuple(_ROW[name] for name in ("k", "e", "e_prev", "integral", "u"))
_OBSERVED = slice(min(_OBSERVED_ROWS), max(_OBSERVED_ROWS) + 1)
_OBSERVED_AT = tuple(row - _OBSERVED.start for row in _OBSERVED_ROWS)


def metric_names(mode: str | Scenario) -> tuple[str, ...]:
    """The metric keys that :func:`~thermal_env.evaluate` returns for ``mode`` (a name or a Scenario)."""
    if as_scenario(mode).has_disturbance:
        return METRIC_NAMES
    return tuple(name for name in METRIC_NAMES if name not in kernel.DISTURBANCE_METRICS)


def metrics_dict(row: np.ndarray, mode: str | Scenario) -> dict[str, float]:
    """A metric row (order ``METRIC_NAMES``) as the dict that ``evaluate`` returns for ``mode``."""
    return {name: float(row[METRIC_NAMES.index(name)]) for name in metric_names(mode)}


def batch_metrics(gains: np.ndarray, mode: str | Scenario = "nominal", workers: int = 1, *,
                  derivative_filter_s: float = 0.0, noise_c: np.ndarray | None = None) -> np.ndarray:
    """Whole fuzzy-PID episodes for the rows of ``gains`` (n, 8): the metrics, (n, len(METRIC_NAMES)).

    ``derivative_filter_s`` filters the error rate (:class:`ClosedLoop`); ``noise_c`` (N,) is the
    measurement noise of every episode (the same for each gain set), run one episode at a time.
    """
    scenario = as_scenario(mode)
    profile = plant_profile(scenario)
    setup = profile.setup_with(derivative_filter_s)
    out = np.empty((gains.shape[0], len(METRIC_NAMES)))
    if noise_c is None:
        lanes.run_batch(gains, fuzzy_table(), profile.coefficients, profile.delay_samples, profile.segment_split,
                        setup, out, workers)
        return out
    noise = _checked_noise(noise_c, scenario).reshape(1, -1)
    state = np.empty(kernel.state_size(profile.delay_samples))
    lanes.run_noisy(state, gains, fuzzy_table(), profile.coefficients, profile.delay_samples, profile.segment_split,
                    setup, noise, out)
    return out


def _checked_noise(noise_c, scenario: Scenario) -> np.ndarray:
    noise = np.asarray(noise_c, dtype=float)
    n = scenario.n_samples
    if noise.shape != (n,) or not np.all(np.isfinite(noise)):
        raise ValueError(f"noise_c must be {n} finite numbers (degC, one per sample), got shape {noise.shape}")
    return noise


class ClosedLoop:
    """One episode of the benchmark's closed loop, advanced sample by sample.

    Parameters
    ----------
    mode : str or Scenario
        The process (``"nominal"``, ``"disturbance"``, ``"composite"``, ``"drift"`` or any
        :class:`~thermal_env.Scenario`).
    gains : GainSet, mapping or array of 8 numbers, optional
        The fuzzy PID's gain set (``DEFAULT_GAINS``). With ``source="phi"`` only the base
        gains and the output scalings are used; with ``"heater"`` none.
    source : {"fuzzy", "phi", "heater"}
        What sets the heater command (see :data:`SOURCES`).
    record : bool
        Keep the trajectory (:meth:`trajectory`).
    derivative_filter_s : float
        Tf >= 0 of a first-order filter on the error rate that feeds the fuzzy engine and the D
        term, ``ec_f[k] = alpha ec_f[k-1] + (1 - alpha) ec[k]``, alpha = Tf / (Tf + Ts); 0 (the
        default, the benchmark's) leaves ec raw. As ``FuzzyPIDController(derivative_filter_s=...)``.

    Examples
    --------
    >>> loop = ClosedLoop("composite", source="heater")
    >>> loop.advance(10_000, 66.7)
    10000
    >>> round(loop.metrics()["settling_time_s"], 1) > 0
    True
    """

    def __init__(self, mode: str | Scenario = "nominal", gains=None, *, source: str = "fuzzy", record: bool = False,
                 derivative_filter_s: float = 0.0) -> None:
        if source not in SOURCES:
            raise ValueError(f"source must be one of {tuple(SOURCES)}, got {source!r}")
        self.gains = as_gain_array(DEFAULT_GAINS if gains is None else gains)
        self._source = SOURCES[source]
        self._table = fuzzy_table()
        self._external = np.zeros((1, 3))
        self._recording = bool(record)
        self._out = np.empty(len(METRIC_NAMES))
        self.derivative_filter_s = derivative_filter_s
        plant_profile(as_scenario(mode)).setup_with(derivative_filter_s)  # check it before anything runs
        self.reset(mode)

    def reset(self, mode: str | Scenario | None = None, noise_c: np.ndarray | None = None) -> None:
        """Start a new episode, on another scenario if ``mode`` is given.

        ``noise_c`` is the measurement noise added to y before the controller sees it, one
        value per sample (N,), in degC; the metrics are always those of the true y.
        """
        if mode is not None:
            self.scenario = as_scenario(mode)
            self._profile = plant_profile(self.scenario)
            self._setup = self._profile.setup_with(self.derivative_filter_s)
            self._state = np.empty(kernel.state_size(self._profile.delay_samples))
            n = self.scenario.n_samples
            if self._recording:
                self._record = np.empty((1, len(kernel.TRAJ_NAMES), n))
            else:
                self._record = np.empty((0, 0, 0))
        if noise_c is None:
            self._noise = np.empty((0, 0))
        else:
            self._noise = _checked_noise(noise_c, self.scenario).reshape(1, -1)
        p = self._profile
        kernel.init_state(self._state, 1, self.gains.reshape(1, 8), 0, 1, p.delay_samples, p.segment_split,
                          self._setup, self._noise)

    def advance(self, n_steps: int = 1, action=None) -> int:
        """Run ``n_steps`` samples (fewer at the horizon) and return how many ran.

        ``action`` is held over them: (phi_p, phi_i, phi_d) in [-1, 1] with ``source="phi"``,
        the heater command u in the scenario's ``heater_limits`` with ``source="heater"``,
        nothing with ``"fuzzy"``.
        """
        size = _ACTION_SIZE[self._source]
        if size:
            if action is None:
                raise ValueError("action is required: phi (3 numbers) for source 'phi', u for source 'heater'")
            self._external[0, :size] = action
            low, high = self.scenario.heater_limits
            if self._source == kernel.SOURCE_HEATER and not low <= self._external[0, 0] <= high:
                raise ValueError(f"the heater command must be in [{low:g}, {high:g}], got {action!r}")
        return kernel.advance(self._state, self._table, self._profile.coefficients, self._noise, self._external,
                              self._record, n_steps, self._source)

    def _get(self, name: str) -> float:
        return float(self._state[_ROW[name]])

    @property
    def k(self) -> int:
        """The next sample to run (N once the episode is over)."""
        return int(self._state[_ROW["k"]])

    @property
    def y(self) -> float:
        """The true temperature y_k (degC) at the next sample, before any measurement noise (SPEC:
        the rise above an ambient of 0)."""
        return self._get("y")

    @property
    def measurement_c(self) -> float:
        """The measured temperature at the next sample, y_k plus its noise: what the controller sees."""
        return self._get("r") - self._get("e")

    @property
    def setpoint_c(self) -> float:
        """The set-point r in force (degC): the scenario's, until set."""
        return self._get("r")

    @setpoint_c.setter
    def setpoint_c(self, value: float) -> None:
        # Setting r moves e and e_prev alike, so that ec, hence the D term, sees no kick: the
        # derivative acts on the measurement after a change. The metrics then score the new r;
        # their band and levels stay those of the scenario's step.
        r = float(value)
        if not np.isfinite(r):
            raise ValueError(f"setpoint_c must be a finite number (degC), got {value!r}")
        change = r - self._get("r")
        for name in ("e", "e_prev"):
            self._state[_ROW[name]] += change
        self._state[_ROW["r"]] = r

    @property
    def t_s(self) -> float:
        """The time of the next sample, k Ts (s)."""
        return self.k * self.scenario.sample_time_s

    @property
    def done(self) -> bool:
        return self.k >= self.scenario.n_samples

    @property
    def itae(self) -> float:
        """ITAE so far, over the samples run (the kernel's own running sum)."""
        return self._get("itae")

    @property
    def cost(self) -> float:
        """J so far: ITAE + GAMMA ISU over the samples run."""
        return self._get("itae") + GAMMA * self._get("isu")

    @property
    def iae(self) -> float:
        """IAE so far, the sum of |r - y_k| Ts over the samples run, on the true temperature."""
        return self._get("iae")

    def observation(self) -> tuple[float, float, float, float, float]:
        """``(e, ec, integral, u_prev, t / H)`` at the next sample, as the env observes them."""
        # one read of the rows the observation needs (the env calls this every step)
        rows = self._state[_OBSERVED].tolist()
        k, e, e_prev, integral, u = (rows[i] for i in _OBSERVED_AT)
        ts = self.scenario.sample_time_s
        return e, (e - e_prev) / ts, integral, u, int(k) * ts / self.scenario.horizon_s

    def metrics(self) -> dict[str, float]:
        """The metrics of SPEC section 5 over the whole episode (call when :attr:`done`)."""
        kernel.finalise(self._state, 1, 0, self._out)
        return metrics_dict(self._out, self.scenario)

    def pipeline(self, n_intervals: int, samples_per_interval: int) -> np.ndarray:
        """The heater commands of the last ``n_intervals`` control intervals, each interval's mean,
        oldest first, 0 before t = 0 (``record=True``): what is still on its way to the plant."""
        if self._record.size == 0:
            raise ValueError("this ClosedLoop was built with record=False")
        return _pipeline(self._record, self.k, n_intervals, samples_per_interval)[0]

    def trajectory(self) -> dict[str, np.ndarray]:
        """The recorded rows ``y, u, e, kp, ki, kd`` of the samples run so far (``record=True``)."""
        if self._record.size == 0:
            raise ValueError("this ClosedLoop was built with record=False")
        return {name: self._record[0, row, : self.k] for row, name in enumerate(kernel.TRAJ_NAMES)}


def _pipeline(record: np.ndarray, k: int, n_intervals: int, samples_per_interval: int) -> np.ndarray:
    """(lanes, n_intervals): the mean recorded command u of each of the last intervals before sample k."""
    n_samples = n_intervals * samples_per_interval
    commands = np.zeros((record.shape[0], n_samples))
    start = max(0, k - n_samples)
    commands[:, n_samples - (k - start):] = record[:, 1, start:k]
    # sum / count is what np.mean computes, bit for bit, without its 10 us of Python per call
    return commands.reshape(record.shape[0], n_intervals, samples_per_interval).sum(axis=2) / samples_per_interval


def _external_buffers(loops, gains, source: str, record: bool) -> None:
    """The gain set, action source and buffers of ``loops.n`` episodes stepped with actions from
    outside (:class:`ClosedLoops`, :class:`ScenarioLoops`)."""
    if source not in ("phi", "heater"):
        raise ValueError(f"source must be 'phi' or 'heater', got {source!r}")
    n = loops.n
    loops.gains = as_gain_array(DEFAULT_GAINS if gains is None else gains)
    loops._source = SOURCES[source]
    loops._table = fuzzy_table()
    loops._external = np.zeros((n, 3))
    n_samples = loops.scenarios[0].n_samples
    loops._record = np.empty((n, len(kernel.TRAJ_NAMES), n_samples)) if record else np.empty((0, 0, 0))
    loops._noise = np.empty((0, 0))
    loops._obs = np.empty((n, 5), dtype=np.float32)
    loops._cost = np.empty(n)
    loops._out_row = np.empty(len(METRIC_NAMES))


class ClosedLoops:
    """N episodes of one scenario side by side, stepped by one kernel call (the native vector env).

    The lanes of the kernel's state, as ``evaluate_batch`` runs them, with actions from outside
    (``source="phi"`` or ``"heater"``). Every lane has the same gain set and plant; each its own
    measurement noise.
    """

    def __init__(self, n: int, mode: str | Scenario = "nominal", gains=None, *, source: str = "phi",
                 record: bool = False) -> None:
        self.n = int(n)
        self.scenario = as_scenario(mode)
        self.scenarios = (self.scenario,)
        self._profile = plant_profile(self.scenario)
        _external_buffers(self, gains, source, record)
        self._state = np.empty(kernel.state_size(self._profile.delay_samples, self.n))
        self.reset()

    def reset(self, noise_c: np.ndarray | None = None) -> None:
        """Start every episode again; ``noise_c`` is (n, N) measurement noise in degC, or None."""
        self._noise = np.empty((0, 0)) if noise_c is None else np.ascontiguousarray(noise_c, dtype=float)
        p = self._profile
        gains = np.broadcast_to(self.gains, (self.n, 8)).copy()
        kernel.init_state(self._state, self.n, gains, 0, self.n, p.delay_samples, p.segment_split, p.setup,
                          self._noise)

    def advance(self, n_steps: int, actions: np.ndarray) -> None:
        """Run ``n_steps`` samples of every lane, each holding its row of ``actions`` ((n, 3) phi, or (n, 1) u)."""
        self._external[:, : actions.shape[1]] = actions
        kernel.advance_lanes(self.n, self._state, self._table, self._profile.coefficients, self._noise,
                             self._external, self._record, n_steps, self._source)

    @property
    def k(self) -> int:
        return int(self._state[_ROW["k"] * self.n])

    @property
    def iae(self) -> np.ndarray:
        """(n,): each lane's IAE so far (:attr:`ClosedLoop.iae`), a fresh array."""
        row = _ROW["iae"]
        return self._state[row * self.n:(row + 1) * self.n].copy()

    @property
    def done(self) -> bool:
        return self.k >= self.scenario.n_samples

    def observations(self, low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each lane's ``(e, ec, integral, u_prev, t / H)`` clipped to [low, high] (float32, a fresh
        array), and each lane's cost so far (a view, overwritten by the next call)."""
        kernel.observe_lanes(self._state, self.n, low, high, self._obs, self._cost)
        return self._obs.copy(), self._cost

    def pipeline(self, n_intervals: int, samples_per_interval: int) -> np.ndarray:
        """(n, n_intervals): :meth:`ClosedLoop.pipeline` of every lane (``record=True``)."""
        return _pipeline(self._record, self.k, n_intervals, samples_per_interval)

    def metrics(self) -> list[dict[str, float]]:
        """The metrics of every lane's finished episode."""
        result = []
        for lane in range(self.n):
            kernel.finalise(self._state, self.n, lane, self._out_row)
            result.append(metrics_dict(self._out_row, self.scenario))
        return result


class ScenarioLoops:
    """N episodes, each on a scenario of its own, stepped by one kernel call.

    The lanes of :class:`ClosedLoops` share one plant (one dead-time line, one set of plant
    coefficients), so plants with other dead times cannot share them. Here each episode keeps
    the one-lane state of :class:`ClosedLoop`, a row of one array, and
    :func:`~thermal_env.kernel.advance_episodes` runs them all in one call: each episode gives
    the bits it gives alone (``tests/test_vector_env.py``). Actions from outside
    (``source="phi"`` or ``"heater"``), one gain set, each episode its own measurement noise.
    ``thermal_env.evaluate_policy_many`` steps its episodes with it.
    """

    def __init__(self, modes, gains=None, *, source: str = "phi", record: bool = False) -> None:
        self.scenarios = tuple(as_scenario(mode) for mode in modes)
        if not self.scenarios:
            raise ValueError("modes must hold at least one mode or Scenario")
        self.n = len(self.scenarios)
        if len({s.n_samples for s in self.scenarios}) > 1:
            raise ValueError("modes must all have the same number of samples (horizon_s / sample_time_s): they "
                             "are stepped together")
        self._profiles = [plant_profile(s) for s in self.scenarios]
        self._plants = np.stack([p.coefficients for p in self._profiles])
        _external_buffers(self, gains, source, record)
        self._state = np.empty((self.n, max(kernel.state_size(p.delay_samples) for p in self._profiles)))
        self.reset()

    def reset(self, noise_c: np.ndarray | None = None) -> None:
        """Start every episode again; ``noise_c`` is (n, N) measurement noise in degC, or None."""
        self._noise = np.empty((0, 0)) if noise_c is None else np.ascontiguousarray(noise_c, dtype=float)
        gains = self.gains.reshape(1, 8)
        no_noise = self._noise  # (0, 0): every episode noise-free
        for i, p in enumerate(self._profiles):
            noise = self._noise[i : i + 1] if self._noise.size else no_noise
            kernel.init_state(self._state[i], 1, gains, 0, 1, p.delay_samples, p.segment_split, p.setup, noise)

    def advance(self, n_steps: int, actions: np.ndarray) -> None:
        """Run ``n_steps`` samples of every episode, each holding its row of ``actions`` ((n, 3) phi, or (n, 1) u)."""
        self._external[:, : actions.shape[1]] = actions
        kernel.advance_episodes(self._state, self._table, self._plants, self._noise, self._external, self._record,
                                n_steps, self._source)

    @property
    def k(self) -> int:
        return int(self._state[0, _ROW["k"]])

    @property
    def done(self) -> bool:
        return self.k >= self.scenarios[0].n_samples

    def observations(self, low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`ClosedLoops.observations` of every episode."""
        kernel.observe_episodes(self._state, low, high, self._obs, self._cost)
        return self._obs.copy(), self._cost

    def pipeline(self, n_intervals: int, samples_per_interval: int) -> np.ndarray:
        """(n, n_intervals): :meth:`ClosedLoop.pipeline` of every episode (``record=True``)."""
        return _pipeline(self._record, self.k, n_intervals, samples_per_interval)

    def metrics(self) -> list[dict[str, float]]:
        """The metrics of every episode, finished, on its scenario."""
        result = []
        for i, scenario in enumerate(self.scenarios):
            kernel.finalise(self._state[i], 1, 0, self._out_row)
            result.append(metrics_dict(self._out_row, scenario))
        return result
