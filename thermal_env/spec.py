"""The numbers of the benchmark definition (SPEC sections 1, 2, 5 and 7).

Everything here is fixed for ``ThermalFOPDT-v0``: changing any value is a new
benchmark version, never a silent edit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "VERSION",
    "SAMPLE_TIME_S",
    "HORIZON_S",
    "N_SAMPLES",
    "SETPOINT_C",
    "U_MIN",
    "U_MAX",
    "GAMMA",
    "BAND_FRACTION",
    "DISTURBANCE_TIME_S",
    "DISTURBANCE_FRACTION",
    "MODES",
    "PlantParams",
    "NOMINAL_PLANT",
    "COMPOSITE_PLANT",
    "ModeProfile",
    "mode_plant",
    "mode_profile",
    "check_mode",
]

VERSION = "ThermalFOPDT-v0"

SAMPLE_TIME_S = 0.1
HORIZON_S = 1000.0
N_SAMPLES = 10_000
SETPOINT_C = 100.0
U_MIN = 0.0
U_MAX = 200.0
#: Weight of the control effort in the cost J = ITAE + GAMMA * ISU (the paper's eq. 4).
GAMMA = 1e-3
#: Settling band: abs(e) <= BAND_FRACTION * r.
BAND_FRACTION = 0.02
DISTURBANCE_TIME_S = 400.0
#: The load loss of the disturbance mode, as a fraction of the nominal steady-state demand r / K.
DISTURBANCE_FRACTION = 0.2

MODES: tuple[str, ...] = ("nominal", "disturbance", "composite", "drift")


@dataclass(frozen=True)
class PlantParams:
    """A first-order-plus-dead-time plant G(s) = K exp(-tau s) / (T s + 1)."""

    gain: float
    time_constant_s: float
    dead_time_s: float

    @property
    def delay_samples(self) -> int:
        """The dead time in samples, tau / Ts (SPEC: 300 for the benchmark plants)."""
        return int(round(self.dead_time_s / SAMPLE_TIME_S))


NOMINAL_PLANT = PlantParams(gain=1.5, time_constant_s=120.0, dead_time_s=30.0)
COMPOSITE_PLANT = PlantParams(gain=1.35, time_constant_s=150.0, dead_time_s=30.0)


@dataclass(frozen=True)
class ModeProfile:
    """Per-sample plant coefficients and disturbance of one mode.

    The plant update is ``y[k+1] = a[k] * y[k] + b[k] * v[k - delay]`` with
    ``v[k] = u[k] + w[k]`` (SPEC section 1, exact zero-order hold).
    """

    mode: str
    a: np.ndarray
    b: np.ndarray
    w: np.ndarray
    delay_samples: int
    #: First sample of the disturbance segment (N_SAMPLES when the mode has none).
    segment_split: int


def check_mode(mode: str) -> str:
    """Return ``mode`` or raise a ValueError that lists the valid modes."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    return mode


def mode_plant(mode: str) -> PlantParams:
    """The constant plant of ``mode`` (the drift mode's plant varies, and is its own)."""
    check_mode(mode)
    if mode == "drift":
        raise ValueError("the 'drift' mode has no constant plant: K and T age over the episode")
    return COMPOSITE_PLANT if mode == "composite" else NOMINAL_PLANT


def _constant_plant(plant: PlantParams) -> tuple[np.ndarray, np.ndarray]:
    a = np.exp(-SAMPLE_TIME_S / plant.time_constant_s)
    return np.full(N_SAMPLES, a), np.full(N_SAMPLES, plant.gain * (1.0 - a))


def mode_profile(mode: str, plant: PlantParams | None = None) -> ModeProfile:
    """Build the per-sample arrays of ``mode`` (SPEC section 2).

    Parameters
    ----------
    mode : {"nominal", "disturbance", "composite", "drift"}
    plant : PlantParams, optional
        Replaces the mode's plant (used by the env's randomised-plant extra). Only
        for the modes with a constant plant; ``drift`` defines its own.
    """
    check_mode(mode)
    t = np.arange(N_SAMPLES) * SAMPLE_TIME_S
    w = np.zeros(N_SAMPLES)
    split = N_SAMPLES
    if mode == "drift":
        if plant is not None:
            raise ValueError("plant cannot be overridden in the 'drift' mode, which defines its own ageing")
        gain = NOMINAL_PLANT.gain - 0.15 * t / HORIZON_S
        time_constant = NOMINAL_PLANT.time_constant_s + 30.0 * t / HORIZON_S
        a = np.exp(-SAMPLE_TIME_S / time_constant)
        b = gain * (1.0 - a)
        delay = NOMINAL_PLANT.delay_samples
    else:
        if plant is None:
            plant = mode_plant(mode)
        a, b = _constant_plant(plant)
        delay = plant.delay_samples
        if mode == "disturbance":
            split = int(round(DISTURBANCE_TIME_S / SAMPLE_TIME_S))
            w[split:] = -DISTURBANCE_FRACTION * SETPOINT_C / NOMINAL_PLANT.gain
    for arr in (a, b, w):
        arr.setflags(write=False)
    return ModeProfile(mode=mode, a=a, b=b, w=w, delay_samples=delay, segment_split=split)
