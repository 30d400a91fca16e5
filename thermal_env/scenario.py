r"""The process of one episode as data: :class:`PlantParams`, :class:`Drift`, :class:`Scenario`.

A :class:`Scenario` says everything about the plant side of an episode: the FOPDT plant,
an optional load step at the plant input and an optional linear ageing of K and T. The
four benchmark modes are four named scenarios in :data:`SCENARIOS`; every function that
takes ``mode`` takes a mode name or a :class:`Scenario`.

Discretisation (exact zero-order hold, SPEC section 1, extended to any dead time). With
:math:`\tau = d T_s + \theta`, :math:`0 \le \theta < T_s`, the input held over a sample
interval reaches the plant split in two: :math:`v_{k-d-1}` for the first :math:`\theta`
seconds and :math:`v_{k-d}` for the rest, so

.. math::

    y_{k+1} = a\,y_k + b_1 v_{k-d} + b_2 v_{k-d-1}, \quad a = e^{-T_s/T},\quad
    b_1 = K (1 - e^{-(T_s-\theta)/T}),\quad b_2 = K (e^{-(T_s-\theta)/T} - a).

For a whole-sample dead time :math:`\theta = 0`, :math:`b_2 = 0` exactly and this is SPEC's
:math:`y_{k+1} = a y_k + K (1 - a) v_{k-d}` to the last bit.
"""

from __future__ import annotations

import functools
import math
import types
from dataclasses import dataclass, field

import numpy as np

from .spec import (
    DISTURBANCE_FRACTION,
    DISTURBANCE_TIME_S,
    HORIZON_S,
    MODES,
    N_SAMPLES,
    SAMPLE_TIME_S,
    SETPOINT_C,
)

__all__ = [
    "PlantParams",
    "Drift",
    "Scenario",
    "PlantProfile",
    "NOMINAL_PLANT",
    "COMPOSITE_PLANT",
    "SCENARIOS",
    "as_scenario",
    "plant_profile",
]

# A dead time within this many samples of a whole number of samples counts as whole
# (30 / 0.1 is 299.99999999999994 in floating point).
_WHOLE_SAMPLE_TOLERANCE = 1e-9


def _positive(name: str, value) -> float:
    value = _real(name, value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return value


def _real(name: str, value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None


@dataclass(frozen=True)
class PlantParams:
    """A first-order-plus-dead-time plant G(s) = K exp(-tau s) / (T s + 1).

    Parameters
    ----------
    gain : float
        K, degC of temperature rise per heater unit, > 0.
    time_constant_s : float
        T in seconds, > 0.
    dead_time_s : float
        tau in seconds, >= 0; any value, not only multiples of the 0.1 s sample time.
    """

    gain: float
    time_constant_s: float
    dead_time_s: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", _positive("gain", self.gain))
        object.__setattr__(self, "time_constant_s", _positive("time_constant_s", self.time_constant_s))
        dead_time = _real("dead_time_s", self.dead_time_s)
        if not (math.isfinite(dead_time) and dead_time >= 0.0):
            raise ValueError(f"dead_time_s must be a finite number >= 0, got {self.dead_time_s!r}")
        object.__setattr__(self, "dead_time_s", dead_time)

    @property
    def delay_samples(self) -> int:
        """d, the whole samples of the dead time (SPEC: 300 for the benchmark plants)."""
        samples = self.dead_time_s / SAMPLE_TIME_S
        whole = round(samples)
        return int(whole) if abs(samples - whole) <= _WHOLE_SAMPLE_TOLERANCE * max(1.0, samples) else math.floor(samples)

    @property
    def fractional_delay_s(self) -> float:
        """theta = tau - d Ts, in [0, Ts): 0 for a whole-sample dead time."""
        theta = self.dead_time_s - self.delay_samples * SAMPLE_TIME_S
        return 0.0 if theta <= _WHOLE_SAMPLE_TOLERANCE * SAMPLE_TIME_S else theta


@dataclass(frozen=True)
class Drift:
    """Linear ageing of the plant over the horizon (the drift mode of SPEC section 2).

    ``K(t) = K + gain_change * t / H`` and ``T(t) = T + time_constant_change_s * t / H``;
    the plant at sample k uses K(t_k), T(t_k). Both must stay positive over the horizon.
    """

    gain_change: float = 0.0
    time_constant_change_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("gain_change", "time_constant_change_s"):
            value = _real(name, getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
            object.__setattr__(self, name, value)


@dataclass(frozen=True)
class Scenario:
    """The process side of one episode: a plant, a load step and an optional drift.

    Parameters
    ----------
    plant : PlantParams
    load_step : float
        Added to the heater command at the plant input from ``load_time_s`` on (heater
        units; negative is a load loss). 0 means no disturbance segment.
    load_time_s : float
        When the load step enters, in (0, 1000) s. With a load step the metrics split the
        episode there (SPEC section 5): the step segment before, the disturbance one after.
    drift : Drift, optional
    name : str, optional
        A label for tables and plots; defaults to a description of the plant.
    """

    plant: PlantParams
    load_step: float = 0.0
    load_time_s: float = DISTURBANCE_TIME_S
    drift: Drift | None = None
    name: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.plant, PlantParams):
            raise ValueError(f"plant must be a PlantParams, got {self.plant!r}")
        if self.drift is not None and not isinstance(self.drift, Drift):
            raise ValueError(f"drift must be None or a Drift, got {self.drift!r}")
        load_step = _real("load_step", self.load_step)
        if not math.isfinite(load_step):
            raise ValueError(f"load_step must be a finite number (heater units), got {self.load_step!r}")
        load_time = _real("load_time_s", self.load_time_s)
        if not 0.0 < load_time < HORIZON_S:
            raise ValueError(f"load_time_s must be in (0, {HORIZON_S:g}) s, got {self.load_time_s!r}")
        object.__setattr__(self, "load_step", load_step)
        object.__setattr__(self, "load_time_s", load_time)
        if self.drift is not None:
            end = self.drift
            if self.plant.gain + end.gain_change <= 0.0 or self.plant.time_constant_s + end.time_constant_change_s <= 0.0:
                raise ValueError(f"drift must keep the gain and the time constant > 0 over the horizon, got {self.drift!r}")
        if not self.name:
            p = self.plant
            label = f"K={p.gain:g}, T={p.time_constant_s:g} s, tau={p.dead_time_s:g} s"
            object.__setattr__(self, "name", label)

    @property
    def has_disturbance(self) -> bool:
        """Whether the episode has a disturbance segment (and so its two metrics)."""
        return self.load_step != 0.0

    @property
    def load_sample(self) -> int:
        """The first sample of the disturbance segment (N when there is none)."""
        if not self.has_disturbance:
            return N_SAMPLES
        return int(math.ceil(self.load_time_s / SAMPLE_TIME_S - _WHOLE_SAMPLE_TOLERANCE))


@dataclass(frozen=True)
class PlantProfile:
    """A scenario's plant per sample, as the kernel reads it.

    ``coefficients`` is a read-only (4, N) array with the rows a, b1, b2 and w (the load at
    the plant input) of ``y[k+1] = a[k] y[k] + b1[k] v[k-d] + b2[k] v[k-d-1]``,
    ``v = u + w``; ``delay_samples`` is d (capped at N: a longer dead time shows no
    response within the horizon either), ``segment_split`` the first sample of the
    disturbance segment (N if none).
    """

    coefficients: np.ndarray
    delay_samples: int
    segment_split: int

    @property
    def a(self) -> np.ndarray:
        return self.coefficients[0]

    @property
    def w(self) -> np.ndarray:
        return self.coefficients[3]


# Bounded: an env that draws a new plant at every reset makes a new scenario each time.
@functools.lru_cache(maxsize=64)
def plant_profile(scenario: Scenario) -> PlantProfile:
    """The per-sample arrays of ``scenario``, computed once per scenario (64 kept per process)."""
    plant = scenario.plant
    theta = plant.fractional_delay_s
    t = np.arange(N_SAMPLES) * SAMPLE_TIME_S
    if scenario.drift is None:
        gain = np.full(N_SAMPLES, plant.gain)
        time_constant = np.full(N_SAMPLES, plant.time_constant_s)
    else:
        gain = plant.gain + scenario.drift.gain_change * t / HORIZON_S
        time_constant = plant.time_constant_s + scenario.drift.time_constant_change_s * t / HORIZON_S
    a = np.exp(-SAMPLE_TIME_S / time_constant)
    a_late = np.exp(-(SAMPLE_TIME_S - theta) / time_constant)  # == a when theta == 0
    coefficients = np.empty((4, N_SAMPLES))
    coefficients[0] = a
    coefficients[1] = gain * (1.0 - a_late)
    coefficients[2] = gain * (a_late - a)
    coefficients[3] = 0.0
    split = scenario.load_sample
    coefficients[3, split:] = scenario.load_step
    coefficients.setflags(write=False)
    return PlantProfile(coefficients, min(plant.delay_samples, N_SAMPLES), split)


#: The plants of SPEC section 1.
NOMINAL_PLANT = PlantParams(gain=1.5, time_constant_s=120.0, dead_time_s=30.0)
COMPOSITE_PLANT = PlantParams(gain=1.35, time_constant_s=150.0, dead_time_s=30.0)

#: The four modes of SPEC section 2, by name.
SCENARIOS: types.MappingProxyType[str, Scenario] = types.MappingProxyType({
    "nominal": Scenario(NOMINAL_PLANT, name="nominal"),
    "disturbance": Scenario(
        NOMINAL_PLANT, load_step=-DISTURBANCE_FRACTION * SETPOINT_C / NOMINAL_PLANT.gain,
        load_time_s=DISTURBANCE_TIME_S, name="disturbance",
    ),
    "composite": Scenario(COMPOSITE_PLANT, name="composite"),
    "drift": Scenario(NOMINAL_PLANT, drift=Drift(gain_change=-0.15, time_constant_change_s=30.0), name="drift"),
})


def as_scenario(mode: str | Scenario) -> Scenario:
    """``mode`` as a :class:`Scenario`: a mode name of :data:`SCENARIOS`, or a Scenario itself."""
    if isinstance(mode, Scenario):
        return mode
    if isinstance(mode, str) and mode in SCENARIOS:
        return SCENARIOS[mode]
    raise ValueError(f"mode must be one of {MODES} or a thermal_env.Scenario, got {mode!r}")
