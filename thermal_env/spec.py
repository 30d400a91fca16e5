"""The numbers of the benchmark definition (SPEC sections 1, 2 and 5).

Everything here is fixed for ``ThermalFOPDT-v0``: changing any value is a new
benchmark version, never a silent edit. The plants and the modes, as data, are in
:mod:`thermal_env.scenario`.
"""

from __future__ import annotations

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

#: The benchmark modes of SPEC section 2; ``thermal_env.SCENARIOS`` holds them as data.
MODES: tuple[str, ...] = ("nominal", "disturbance", "composite", "drift")
