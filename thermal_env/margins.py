r"""Stability margins of a linear loop with dead time, from its exact frequency response.

For a loop transfer function :math:`L(j\omega)` (here a PID on a FOPDT plant,
:math:`L = (K_p + K_i/s + K_d s)\,K e^{-\tau s}/(T s + 1)`, the delay kept exact, no Pade
approximation):

* **maximum sensitivity** :math:`M_s = \max_\omega |1/(1 + L(j\omega))|`;
* **gain margin** :math:`1/|L(j\omega_{180})|`, the smallest over the phase crossovers (where
  the phase is -180 degrees modulo 360);
* **phase margin** :math:`180^\circ + \arg L(j\omega_c)`, the smallest over the gain crossovers
  (where :math:`|L| = 1`);
* **delay margin**: the smallest extra dead time that destabilises the loop,
  :math:`\min_c \mathrm{PM}_c / \omega_c` (phase margins in radians).

The frequency grid runs from 1e-6 rad/s to the Nyquist frequency of the benchmark's 0.1 s
sample (pi / 0.1 s): beyond it the sampled controller cannot act, and an unfiltered derivative
term would make :math:`|L|` tend to the constant :math:`K_d K / T` there for ever. Crossovers are
refined with ``scipy.optimize.brentq`` and the peak of :math:`|S|` with a bounded scalar search,
so the results do not depend on the grid's resolution beyond finding each crossover.

Checked (``tests/thermal_env/test_margins.py``) against python-control's ``stability_margins`` on rational
loops and against the hand-worked SIMC PI on the nominal plant (:math:`L = e^{-\theta s}/(2\theta s)`:
Ms = 1.59, GM = pi, PM = 61.4 degrees, DM = 64.2 s).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from .controller import FuzzyPIDController
from .gains import as_gain_array
from .scenario import NOMINAL_PLANT, PlantParams
from .spec import SAMPLE_TIME_S

__all__ = ["Margins", "loop_margins", "pid_loop", "pid_margins", "linearised_pid", "NYQUIST_RAD_S"]

#: The highest frequency the benchmark's sampled controller acts on (pi / Ts).
NYQUIST_RAD_S = math.pi / SAMPLE_TIME_S

_GRID = np.geomspace(1e-6, NYQUIST_RAD_S, 40_000)


@dataclass(frozen=True)
class Margins:
    """Robustness margins of a loop. ``inf`` where no crossover exists (no finite limit)."""

    max_sensitivity: float
    gain_margin: float
    phase_margin_deg: float
    delay_margin_s: float
    crossover_rad_s: float  # the gain crossover of the phase margin (nan if none)

    def as_dict(self) -> dict[str, float]:
        return {"ms": self.max_sensitivity, "gain_margin": self.gain_margin, "phase_margin_deg": self.phase_margin_deg,
                "delay_margin_s": self.delay_margin_s}


def pid_loop(kp: float, ki: float, kd: float, plant: PlantParams = NOMINAL_PLANT
             ) -> tuple[Callable[[np.ndarray], np.ndarray], Callable[[np.ndarray], np.ndarray]]:
    """The PID-FOPDT loop: its frequency response, and its continuous (unwrapped) phase in rad."""
    def rational(w):
        s = 1j * np.asarray(w, dtype=float)
        return (kp + ki / s + kd * s) * plant.gain / (plant.time_constant_s * s + 1.0)

    def response(w):
        w = np.asarray(w, dtype=float)
        return rational(w) * np.exp(-1j * w * plant.dead_time_s)

    def phase(w):
        # the rational part's phase lies in (-180, 90) degrees: its principal value is continuous
        w = np.asarray(w, dtype=float)
        return np.angle(rational(w)) - w * plant.dead_time_s

    return response, phase


def loop_margins(response: Callable[[np.ndarray], np.ndarray], phase: Callable[[np.ndarray], np.ndarray] | None = None,
                 w: np.ndarray = _GRID) -> Margins:
    """The margins of the loop ``response(w) = L(jw)`` on the grid ``w`` (rad/s, increasing).

    ``phase(w)`` is the continuous phase of L in radians (default: ``np.unwrap`` of the
    grid's angles, which needs a grid fine enough for the delay's phase rotation).
    """
    w = np.asarray(w, dtype=float)
    if phase is None:
        grid_phase = np.unwrap(np.angle(response(w)))

        def phase(x):
            return np.interp(x, w, grid_phase)
    magnitude = np.abs(response(w))
    ms = _peak_sensitivity(response, w)
    gain_crossings = _roots(lambda x: np.abs(response(x)) - 1.0, w, magnitude - 1.0)
    pms = [(math.degrees(math.remainder(float(phase(wc)) + math.pi, 2 * math.pi)), wc) for wc in gain_crossings]

    def turns(x):  # an integer at a phase crossover: phase = -180 degrees modulo 360
        return (np.asarray(phase(x)) + math.pi) / (2 * math.pi)

    grid_turns = turns(w)
    phase_crossings = []
    for n in range(math.ceil(grid_turns.min()), math.floor(grid_turns.max()) + 1):
        phase_crossings += _roots(lambda x, n=n: turns(x) - n, w, grid_turns - n)
    gm = min((1.0 / float(np.abs(response(x))) for x in phase_crossings), default=math.inf)
    if not pms:
        return Margins(ms, gm, math.inf, math.inf, math.nan)
    pm, wc = min(pms)
    dm = min((math.radians(p) / x if p > 0 else 0.0) for p, x in pms)
    return Margins(ms, gm, pm, dm, wc)


def _roots(f, w: np.ndarray, values: np.ndarray) -> list[float]:
    """Every root of ``f`` between grid points where ``values`` (f on the grid) changes sign."""
    sign = np.sign(values)
    idx = np.nonzero(sign[:-1] * sign[1:] < 0)[0]
    return [brentq(lambda x: float(f(x)), w[i], w[i + 1], xtol=1e-14, rtol=1e-12) for i in idx]


def _peak_sensitivity(response, w: np.ndarray) -> float:
    s = 1.0 / np.abs(1.0 + response(w))
    i = int(np.argmax(s))
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
    if hi <= lo:
        return float(s[i])
    best = minimize_scalar(lambda x: -1.0 / abs(1.0 + complex(response(np.array([x]))[0])), bounds=(lo, hi),
                           method="bounded", options={"xatol": 1e-12 * hi})
    return max(float(s[i]), -float(best.fun))


def pid_margins(kp: float, ki: float, kd: float, plant: PlantParams = NOMINAL_PLANT) -> Margins:
    """The margins of the PID (ideal form, gains per second) on the FOPDT ``plant``."""
    return loop_margins(*pid_loop(kp, ki, kd, plant))


def linearised_pid(gains) -> tuple[float, float, float]:
    """The gains (Kp, Ki, Kd) the fuzzy PID applies at the set-point (e = ec = 0).

    Small deviations around the set-point keep the fuzzy engine's output near F(0, 0), so
    this is the PID whose margins describe the loop near steady state (the tuning rules:
    their own gains, as Kup = Kui = Kud = 0 there).
    """
    controller = FuzzyPIDController(as_gain_array(gains))
    phi_p, phi_i, phi_d = controller.fuzzy(0.0, 0.0)
    g = controller.gains
    return max(0.0, g.kp0 + g.kup * phi_p), max(0.0, g.ki0 + g.kui * phi_i), max(0.0, g.kd0 + g.kud * phi_d)
