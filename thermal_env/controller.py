"""``FuzzyPIDController``: the benchmark's self-tuning fuzzy PID as a controller to take away."""

from __future__ import annotations

import math

import numpy as np

from .fuzzy import fuzzy_infer, fuzzy_table, lookup
from .gains import DEFAULT_GAINS, GainSet, as_gain_array
from .spec import SAMPLE_TIME_S, SETPOINT_C, U_MAX, U_MIN

__all__ = ["FuzzyPIDController", "ENGINES"]

#: ``"table"`` is the benchmark's own tabulated F (what ``evaluate`` runs, within 6.9e-4 of the
#: definition); ``"exact"`` is the definition itself, SPEC section 3 (about 20 us a call).
ENGINES: tuple[str, ...] = ("table", "exact")


class FuzzyPIDController:
    """A self-tuning fuzzy PID (SPEC section 4) that you call once per sample: ``u = controller(y)``.

    At each call with the measured temperature y: ``e = setpoint - y``, ``ec = (e - e_prev) / dt``
    (0 at the first call: no derivative kick), ``(phi_p, phi_i, phi_d) = F(Ke e, Kec ec)``,
    ``Kp = max(0, Kp0 + Kup phi_p)`` (likewise Ki, Kd) and ``u = clip(Kp e + Ki I + Kd ec)``
    with conditional-integration anti-windup. With the benchmark's settings (the defaults) and
    ``engine="table"`` it computes exactly what ``thermal_env.evaluate`` computes; with
    ``Kup = Kui = Kud = 0`` it is a plain PID.

    Parameters
    ----------
    gains : GainSet, mapping or array of 8 numbers, optional
        ``DEFAULT_GAINS`` if not given; e.g. the ``x`` of an optimiser's result.
    sample_time_s : float
        dt, the time between calls, > 0 (the benchmark: 0.1 s). The gains are per second, so
        gains tuned at 0.1 s keep their meaning at another dt (the loop will behave differently).
    output_limits : (float, float)
        The actuator range (u_min, u_max), u_min < u_max.
    setpoint : float
        r, the target temperature, in the unit of the measurement.
    engine : {"table", "exact"}
        How F is computed, see :data:`ENGINES`.

    Attributes
    ----------
    kp, ki, kd : float
        The gains of the last call, after the fuzzy correction.
    phi : tuple of float
        The last (phi_p, phi_i, phi_d).
    integral : float
        I, the integral of e held by the controller (degC s).
    last_output : float or None

    Examples
    --------
    >>> from thermal_env import FuzzyPIDController
    >>> controller = FuzzyPIDController()
    >>> u = controller(20.0)          # measured 20 degC: full of heat to give
    >>> 0.0 <= u <= 200.0, controller.kp > 0
    (True, True)
    """

    def __init__(
        self,
        gains=None,
        sample_time_s: float = SAMPLE_TIME_S,
        output_limits: tuple[float, float] = (U_MIN, U_MAX),
        setpoint: float = SETPOINT_C,
        engine: str = "table",
    ) -> None:
        self.gains = GainSet.from_array(as_gain_array(DEFAULT_GAINS if gains is None else gains))
        dt = float(sample_time_s)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"sample_time_s must be a finite number > 0, got {sample_time_s!r}")
        self.sample_time_s = dt
        low, high = (float(v) for v in output_limits)
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ValueError(f"output_limits must be two finite numbers (u_min, u_max) with u_min < u_max, got {output_limits!r}")
        self.output_limits = (low, high)
        if not math.isfinite(float(setpoint)):
            raise ValueError(f"setpoint must be a finite number, got {setpoint!r}")
        self.setpoint = float(setpoint)
        if engine not in ENGINES:
            raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
        self.engine = engine
        self._table = fuzzy_table() if engine == "table" else None
        self.reset()

    def reset(self) -> None:
        """Forget the past: integral 0, no previous error (the next call has ec = 0)."""
        self.integral = 0.0
        self.kp = self.ki = self.kd = 0.0
        self.phi = (0.0, 0.0, 0.0)
        self.last_output: float | None = None
        self._e_prev: float | None = None

    def fuzzy(self, e_n: float, ec_n: float) -> tuple[float, float, float]:
        """F at the normalised inputs, rounded to float32 as in the benchmark."""
        if self._table is not None:
            phi = lookup(self._table, e_n, ec_n)
        else:
            phi = fuzzy_infer(e_n, ec_n)
        return tuple(float(np.float32(p)) for p in phi)

    def __call__(self, measurement: float) -> float:
        """The heater command for the measured value ``measurement``; advances the controller by dt."""
        g = self.gains
        dt = self.sample_time_s
        u_min, u_max = self.output_limits
        e = self.setpoint - float(measurement)
        ec = 0.0 if self._e_prev is None else (e - self._e_prev) / dt
        # F reads the error and its rate in single precision, as the benchmark's env does
        self.phi = phi_p, phi_i, phi_d = self.fuzzy(g.ke * float(np.float32(e)), g.kec * float(np.float32(ec)))
        self.kp = kp = max(0.0, g.kp0 + g.kup * phi_p)
        self.ki = ki = max(0.0, g.ki0 + g.kui * phi_i)
        self.kd = kd = max(0.0, g.kd0 + g.kud * phi_d)
        integral_try = self.integral + e * dt
        raw = kp * e + ki * integral_try + kd * ec
        if (raw > u_max and e > 0.0) or (raw < u_min and e < 0.0):
            raw = kp * e + ki * self.integral + kd * ec  # anti-windup: hold I while saturated and pushing on
        else:
            self.integral = integral_try
        u = min(max(raw, u_min), u_max)
        self._e_prev = e
        self.last_output = u
        return u

    def __repr__(self) -> str:
        return (f"FuzzyPIDController({self.gains!r}, sample_time_s={self.sample_time_s!r}, "
                f"output_limits={self.output_limits!r}, setpoint={self.setpoint!r}, engine={self.engine!r})")
