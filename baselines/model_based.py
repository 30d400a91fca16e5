r"""Model-based reference controllers: a Smith predictor and a linear MPC.

Both know only the nominal model (K = 1.5, T = 120 s, tau = 30 s) and are scored like any other
controller, through :func:`thermal_env.evaluate_policy` with ``action_type="heater"``: they
show what a controller that knows the model achieves, and how it degrades when the plant is not
the model.

* :class:`SmithPredictor` (O. J. M. Smith, 1957): a PI on the delay-free model,
  :math:`y_{fb} = y + \hat y_0 - \hat y_\tau` (the measurement, plus the delay-free model's
  output, minus the delayed model's), SIMC-tuned for the delay-free first-order plant
  (Skogestad 2003: :math:`K_c = T / (K \tau_c)`, :math:`T_i = \min(T, 4 \tau_c)`, with
  :math:`\tau_c` = 10 s, the best of a grid by the mean cost over the robust track's training
  scenarios, ``benchmarks/tune_references.py``), conditional-integration anti-windup as the
  benchmark's PID, every 0.1 s sample. On the nominal plant, while the heater is not saturated,
  its response is the delay-free PI loop's delayed by tau (a test checks it).
* :class:`LinearMPC`: at each 1 s control interval, the input sequence minimising
  :math:`\sum_{i=1}^{N_p} (\hat y_{j+d+i} - r)^2 + \lambda \sum_{m<N_c} (u_{j+m} - u_{j+m-1})^2`
  subject to :math:`0 \le u \le 200`, on the exact 1 s discretisation of the nominal model with
  its d = 30 s dead time (the predictions beyond the dead time start from the model state that
  the inputs already sent will produce), inputs held after :math:`N_c` moves, and a constant
  input disturbance estimated by a two-state observer (model output and input offset, both
  poles at ``observer_pole``) for offset-free control under load steps and model mismatch. The
  QP is solved by OSQP (Stellato et al., 2020), set up once and warm-started; only its linear
  term changes from step to step.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from thermal_env import NOMINAL_PLANT, PlantParams, Scenario, as_scenario
from thermal_env.spec import SAMPLE_TIME_S, SETPOINT_C, U_MAX, U_MIN

__all__ = ["SmithPredictor", "LinearMPC", "HeaterPolicy", "MPCSettings", "REFERENCES", "reference_policy"]


class SmithPredictor:
    """A PI with a Smith predictor on a FOPDT model; call it once per sample: ``u = predictor(y)``.

    Parameters
    ----------
    model : PlantParams
        The model the predictor holds (default: the nominal plant).
    tau_c_s : float
        SIMC's closed-loop time constant for the delay-free model, > 0 (default 10 s).
    sample_time_s : float
        dt, > 0; the model's dead time is rounded to whole samples.
    output_limits : (float, float)
    setpoint : float
    """

    def __init__(self, model: PlantParams = NOMINAL_PLANT, tau_c_s: float = 10.0,
                 sample_time_s: float = SAMPLE_TIME_S, output_limits: tuple[float, float] = (U_MIN, U_MAX),
                 setpoint: float = SETPOINT_C) -> None:
        tau_c = float(tau_c_s)
        if not (math.isfinite(tau_c) and tau_c > 0.0):
            raise ValueError(f"tau_c_s must be a finite number > 0, got {tau_c_s!r}")
        if not (math.isfinite(sample_time_s) and sample_time_s > 0.0):
            raise ValueError(f"sample_time_s must be a finite number > 0, got {sample_time_s!r}")
        self.model, self.tau_c_s, self.sample_time_s = model, tau_c, float(sample_time_s)
        self.kc = model.time_constant_s / (model.gain * tau_c)
        self.ti_s = min(model.time_constant_s, 4.0 * tau_c)
        self.ki = self.kc / self.ti_s
        self.output_limits, self.setpoint = tuple(float(v) for v in output_limits), float(setpoint)
        self._a = math.exp(-self.sample_time_s / model.time_constant_s)
        self._b = model.gain * (1.0 - self._a)
        self._delay = round(model.dead_time_s / self.sample_time_s)
        self.reset()

    def reset(self) -> None:
        """Empty model and integral: the state of a plant at rest."""
        self.integral = 0.0
        self._y0 = 0.0  # the delay-free model's output
        self._history = deque([0.0] * (self._delay + 1), maxlen=self._delay + 1)  # y0 over the last d samples

    def __call__(self, measurement: float) -> float:
        delayed = self._history[0]  # the delay-free model's output d samples ago
        e = self.setpoint - (float(measurement) + self._y0 - delayed)
        u_min, u_max = self.output_limits
        integral_try = self.integral + e * self.sample_time_s
        raw = self.kc * e + self.ki * integral_try
        if (raw > u_max and e > 0.0) or (raw < u_min and e < 0.0):
            raw = self.kc * e + self.ki * self.integral  # anti-windup: hold I while saturated and pushing on
        else:
            self.integral = integral_try
        u = min(max(raw, u_min), u_max)
        self._y0 = self._a * self._y0 + self._b * u  # the model sees the input actually applied
        self._history.append(self._y0)
        return u


@dataclass(frozen=True)
class MPCSettings:
    """The MPC's horizon and weights: the move weight and observer pole are the best of a grid by the
    mean cost over the robust track's training scenarios (``benchmarks/tune_references.py``)."""

    interval_s: float = 1.0
    prediction_steps: int = 150  # beyond the dead time: 150 s, longer than the 120 s time constant
    control_moves: int = 30
    move_weight: float = 0.1  # lambda, per (heater unit)^2 of move, against (degC)^2 of error
    observer_pole: float = 0.97  # both poles of the disturbance observer, per control interval, in [0, 1)


class LinearMPC:
    """A linear MPC with input limits on a FOPDT model; call it once per control interval.

    Parameters
    ----------
    model : PlantParams
        The prediction model (default: the nominal plant); its dead time is rounded to whole
        control intervals.
    settings : MPCSettings
    output_limits : (float, float)
    setpoint : float
    ambient_c : float
        The temperature with the heater off, that the model's output is measured from (SPEC: 0).
    """

    def __init__(self, model: PlantParams = NOMINAL_PLANT, settings: MPCSettings = MPCSettings(),
                 output_limits: tuple[float, float] = (U_MIN, U_MAX), setpoint: float = SETPOINT_C,
                 ambient_c: float = 0.0) -> None:
        import osqp
        from scipy import sparse

        s = settings
        if s.prediction_steps < 1 or not 1 <= s.control_moves <= s.prediction_steps:
            raise ValueError("settings need prediction_steps >= 1 and 1 <= control_moves <= prediction_steps, got "
                             f"{s.prediction_steps} and {s.control_moves}")
        if not (math.isfinite(s.move_weight) and s.move_weight >= 0.0):
            raise ValueError(f"move_weight must be a finite number >= 0, got {s.move_weight!r}")
        if not 0.0 <= s.observer_pole < 1.0:
            raise ValueError(f"observer_pole must be in [0, 1), got {s.observer_pole!r}")
        self.model, self.settings = model, s
        self.output_limits, self.setpoint = tuple(float(v) for v in output_limits), float(setpoint)
        self.ambient_c = float(ambient_c)
        self._a = math.exp(-s.interval_s / model.time_constant_s)
        self._b = model.gain * (1.0 - self._a)
        self._delay = round(model.dead_time_s / s.interval_s)
        n, m = s.prediction_steps, s.control_moves
        # z_i = a^i z_0 + sum_k G[i, k] U_k: the outputs after the dead time, inputs held after m moves
        powers = self._a ** np.arange(n + 1)
        impulse = np.array([[self._b * powers[i - k] if k <= i else 0.0 for k in range(n)] for i in range(n)])
        blocking = np.zeros((n, m))
        blocking[np.arange(n), np.minimum(np.arange(n), m - 1)] = 1.0
        self._G = impulse @ blocking
        self._free = powers[1:]
        self._load_gain = model.gain * (1.0 - powers[1:])  # the response of z_i to a constant input offset
        # observer of x = (y, d), y+ = a y + b (u_delayed + d), d+ = d, both poles at p:
        # det(zI - A + L C) = (z - p)^2
        p = s.observer_pole
        self._l_y = self._a + 1.0 - 2.0 * p
        self._l_d = (p * p - self._a + self._l_y) / self._b
        self._D = np.eye(m) - np.eye(m, k=-1)
        hessian = 2.0 * (self._G.T @ self._G + s.move_weight * self._D.T @ self._D)
        self._solver = osqp.OSQP()
        low, high = self.output_limits
        self._solver.setup(sparse.csc_matrix(np.triu(hessian)), np.zeros(m), sparse.identity(m, format="csc"),
                           np.full(m, low), np.full(m, high), verbose=False, eps_abs=1e-9, eps_rel=1e-9,
                           polishing=False, warm_starting=True, max_iter=20_000)
        self.reset()

    def reset(self) -> None:
        """A plant at rest: zero model state and disturbance estimate, no inputs sent."""
        self._y_model = 0.0
        self._d = 0.0
        self._sent = deque([0.0] * self._delay, maxlen=max(self._delay, 1)) if self._delay else deque(maxlen=1)
        self._u_prev = 0.0

    def _predicted_after_delay(self) -> float:
        y = self._y_model
        for u in self._sent:
            y = self._a * y + self._b * (u + self._d)
        return y

    def __call__(self, measurement: float) -> float:
        self._observe(measurement)
        return self._move()

    def _observe(self, measurement: float) -> None:
        """Correct the model output and the disturbance estimate by the innovation."""
        innovation = float(measurement) - self.ambient_c - self._y_model
        self._y_model += self._l_y * innovation
        self._d += self._l_d * innovation

    def _move(self) -> float:
        """Solve the QP from the current estimate; send its first move and advance the model."""
        z0 = self._predicted_after_delay() if self._delay else self._y_model
        error = self._free * z0 + self._load_gain * self._d - (self.setpoint - self.ambient_c)
        e1 = np.zeros(self.settings.control_moves)
        e1[0] = self._u_prev
        linear = 2.0 * (self._G.T @ error - self.settings.move_weight * self._D.T @ e1)
        self._solver.update(q=linear)
        result = self._solver.solve(raise_error=False)
        low, high = self.output_limits
        u = float(np.clip(result.x[0], low, high)) if result.x is not None and np.isfinite(result.x[0]) else self._u_prev
        # the model advances with the input now reaching the plant (sent d intervals ago)
        arriving = self._sent[0] if self._delay else u
        self._y_model = self._a * self._y_model + self._b * (arriving + self._d)
        if self._delay:
            self._sent.append(u)
        self._u_prev = u
        return u

    def applied(self, u: float) -> None:
        """Tell the MPC that ``u``, not its own last move, reached the heater this interval.

        Call it after ``__call__`` when another controller's input was applied (an imitation
        learner's, a noisy one): the estimator then tracks the real plant, and the next move
        penalises its change from ``u``. Told its own move, the state is unchanged to the bit.
        """
        u = float(u)
        if not self._delay:  # the model already advanced with the move it sent: correct by the difference
            self._y_model += self._b * (u - self._u_prev)
        else:
            self._sent[-1] = u
        self._u_prev = u


class HeaterPolicy:
    """A controller ``u = controller(y)`` as a policy of the env's ``heater`` action type.

    ``setpoint`` and ``heater_limits`` are the scenario's: the policy reads y = r - e from the
    observation and maps u in the heater limits to the action in [-1, 1].
    """

    def __init__(self, controller, setpoint: float = SETPOINT_C,
                 heater_limits: tuple[float, float] = (U_MIN, U_MAX)) -> None:
        self.controller, self.setpoint = controller, float(setpoint)
        self.heater_limits = tuple(float(v) for v in heater_limits)

    def reset(self) -> None:
        self.controller.reset()

    def __call__(self, observation) -> np.ndarray:
        y = self.setpoint - float(observation[0])
        u = self.controller(y)
        low, high = self.heater_limits
        return np.array([(u - low) / (high - low) * 2.0 - 1.0], dtype=np.float32)

    def applied(self, action) -> None:
        """Tell the controller the action in [-1, 1] that the env actually applied (clipped and
        mapped to the heater limits as the env does); it needs an ``applied(u)`` method
        (:meth:`LinearMPC.applied`)."""
        low, high = self.heater_limits
        a = min(max(float(np.asarray(action).reshape(-1)[0]), -1.0), 1.0)
        self.controller.applied(low + (a + 1.0) * 0.5 * (high - low))


#: The model-based references: name -> control interval in seconds, on SPEC's set-up.
REFERENCES = {"smith_predictor": SAMPLE_TIME_S, "mpc": MPCSettings().interval_s}


def reference_policy(name: str, scenario: str | Scenario | None = None,
                     model: PlantParams | None = None) -> tuple[HeaterPolicy, float]:
    """A fresh policy of the reference ``name`` and its control interval (s), for ``evaluate_policy``.

    Parameters
    ----------
    name : {"smith_predictor", "mpc"}
    scenario : str or Scenario, optional
        The set-up the policy runs on (set-point, ambient, heater limits, sample time); default
        SPEC's. The Smith predictor acts at every sample, the MPC every 1 s or every sample if
        that is longer.
    model : PlantParams, optional
        The model the controller holds: by default the nominal plant on SPEC's set-up, else the
        scenario's own plant (e.g. one identified from a step test).
    """
    if name not in REFERENCES:
        raise ValueError(f"reference must be one of {tuple(REFERENCES)}, got {name!r}")
    if scenario is None:
        if name == "smith_predictor":
            return HeaterPolicy(SmithPredictor(model or NOMINAL_PLANT)), REFERENCES[name]
        return HeaterPolicy(LinearMPC(model or NOMINAL_PLANT)), REFERENCES[name]
    setup = as_scenario(scenario)
    model = model or setup.plant
    limits, r, ts = setup.heater_limits, setup.setpoint_c, setup.sample_time_s
    if name == "smith_predictor":
        return HeaterPolicy(SmithPredictor(model, sample_time_s=ts, output_limits=limits, setpoint=r), r, limits), ts
    interval = ts * max(1, round(MPCSettings().interval_s / ts))
    settings = MPCSettings(interval_s=interval)
    mpc = LinearMPC(model, settings, output_limits=limits, setpoint=r, ambient_c=setup.ambient_c)
    return HeaterPolicy(mpc, r, limits), interval
