r"""Physical limits that no controller can beat (SPEC section 6), computed from the model.

With :math:`u \le u_{max}` and a plant whose impulse response is positive, the
response to full heat bounds every controller's response from above at every
sample: :math:`y_k \le y^{full}_k`, hence :math:`|e_k| \ge \max(0, r - y^{full}_k)`.
Summing gives the ITAE floor; the first sample at which :math:`y^{full}` enters the
2 % band gives the settling-time floor. Both are computed on the benchmark's own
0.1 s samples, so they bound its metrics exactly; they differ from SPEC's
continuous-time numbers (77.46 s, 97.64 s) by the sampling (77.5 s, 97.7 s).

The disturbance floor is the drop that a feedback controller at steady state cannot
prevent: the load loss reaches y after the dead time, and the controller's answer
needs another dead time plus one sample to arrive, so the open-loop drop after
:math:`d + 1` samples, :math:`K |w| (1 - a^{d+1})`, is unavoidable (continuous time:
:math:`K|w|(1 - e^{-\tau/T}) = 4.424`, sampled: 4.437). A controller that is still
moving at 400 s can show a smaller deviation from r; the floor is measured from
the steady state.
"""

from __future__ import annotations

import numpy as np

from . import kernel
from .fuzzy import fuzzy_table
from .spec import (
    BAND_FRACTION,
    N_SAMPLES,
    NOMINAL_PLANT,
    SAMPLE_TIME_S,
    SETPOINT_C,
    U_MAX,
    mode_profile,
)

__all__ = ["physical_floor", "full_heat_response", "open_loop_response"]


def open_loop_response(mode: str, u: float) -> np.ndarray:
    """The response y_k (degC) of ``mode`` to a constant heater command ``u``, through the kernel."""
    profile = mode_profile(mode)
    record = np.empty((len(kernel.TRAJ_NAMES), N_SAMPLES))
    kernel.run_episode(np.zeros(8), fuzzy_table(), profile.a, profile.b, profile.w, profile.delay_samples,
                       profile.segment_split, kernel.SOURCE_HEATER, np.array([float(u)]), record,
                       np.empty(len(kernel.METRIC_NAMES)))
    return record[0]


def full_heat_response(mode: str) -> np.ndarray:
    """The open-loop response y_k (degC) of ``mode`` to u = U_MAX at every sample."""
    return open_loop_response(mode, U_MAX)


def physical_floor(mode: str) -> dict[str, float]:
    """Lower bounds on the metrics of any controller in ``mode``.

    Returns
    -------
    dict
        ``itae`` and ``settling_time_s`` for every mode; in the disturbance mode also
        ``peak_deviation`` (see the module docstring for its assumption).
    """
    profile = mode_profile(mode)
    y = full_heat_response(mode)
    t = np.arange(N_SAMPLES) * SAMPLE_TIME_S
    gap = np.maximum(0.0, SETPOINT_C - y)
    floor = {"itae": float(np.sum(t * gap * SAMPLE_TIME_S))}
    in_band = np.nonzero(y[: profile.segment_split] >= (1.0 - BAND_FRACTION) * SETPOINT_C)[0]
    floor["settling_time_s"] = float(t[in_band[0]]) if in_band.size else float("inf")
    if profile.segment_split < N_SAMPLES:
        a = profile.a[0]
        w = abs(profile.w[-1])
        floor["peak_deviation"] = float(NOMINAL_PLANT.gain * w * (1.0 - a ** (profile.delay_samples + 1)))
    return floor
