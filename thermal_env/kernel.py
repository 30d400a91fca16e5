r"""The closed-loop kernel: one compiled loop behind ``evaluate``, ``evaluate_batch``
and ``ThermalFOPDTEnv.step``, so that the three can never disagree.

At each sample *k* the kernel (SPEC sections 1, 4 and 5)

1. takes the measured error :math:`e_k` and its rate :math:`ec_k` from the state,
2. computes the heater command :math:`u_k` from one of three sources:
   the fuzzy engine (``SOURCE_FUZZY``), gain corrections given from outside
   (``SOURCE_PHI``, the env's ``action_type="gains"``) or a heater command given
   from outside (``SOURCE_HEATER``),
3. adds sample *k*'s terms to the running metrics,
4. advances the plant, :math:`y_{k+1} = a_k y_k + b_k v_{k-d}`, :math:`v = u + w`,
5. measures :math:`e_{k+1} = r - (y_{k+1} + n_{k+1})` and
   :math:`ec_{k+1} = (e_{k+1} - e_k) / T_s`.

The fuzzy engine's interface is single precision: it reads ``float32(e_k)`` and
``float32(ec_k)`` and its outputs are rounded to ``float32``, exactly what a policy
sees and sends through the env's float32 spaces. That is why a rollout of
:class:`~thermal_env.policy.FuzzyPIDPolicy` equals ``evaluate`` to the last bit;
the rounding moves F by about 1e-7, far inside SPEC's 2e-3 tolerance on F.
"""

from __future__ import annotations

import numba
import numpy as np

from .fuzzy import lookup
from .spec import BAND_FRACTION, GAMMA, N_SAMPLES, SAMPLE_TIME_S, SETPOINT_C, U_MAX, U_MIN

SOURCE_FUZZY = 0
SOURCE_PHI = 1
SOURCE_HEATER = 2

# Layout of the state vector.
S_Y, S_E, S_EC, S_INTEGRAL, S_U_PREV = 0, 1, 2, 3, 4
S_ITAE, S_IAE, S_ISE, S_ISU = 5, 6, 7, 8
S_Y_MAX, S_LAST_OUT_STEP, S_FIRST_10, S_FIRST_90 = 9, 10, 11, 12
S_PEAK_DEV, S_LAST_OUT_DIST = 13, 14
S_K, S_RING_POS = 15, 16
STATE_SIZE = 17

#: Metric names in the order of the kernel's output rows (SPEC section 5).
METRIC_NAMES: tuple[str, ...] = (
    "cost",
    "itae",
    "iae",
    "ise",
    "isu",
    "overshoot_pct",
    "settling_time_s",
    "rise_time_s",
    "peak_deviation",
    "recovery_time_s",
)
#: The metrics that exist only in modes with a disturbance segment.
DISTURBANCE_METRICS: tuple[str, ...] = ("peak_deviation", "recovery_time_s")

#: Rows of a recorded trajectory.
TRAJ_NAMES: tuple[str, ...] = ("y", "u", "e", "kp", "ki", "kd")

_TS = SAMPLE_TIME_S
_R = SETPOINT_C
_BAND = BAND_FRACTION * SETPOINT_C


@numba.njit(cache=True, error_model="numpy")
def init_state(state, ring, noise):
    """Reset ``state`` and the delay line ``ring`` to sample 0 (y = 0, v[j < 0] = 0)."""
    state[:] = 0.0
    ring[:] = 0.0
    measured_y = noise[0] if noise.size > 0 else 0.0
    state[S_E] = _R - measured_y
    state[S_EC] = 0.0  # e_{-1} = e_0: no derivative kick
    state[S_Y_MAX] = -np.inf
    state[S_LAST_OUT_STEP] = -1.0
    state[S_FIRST_10] = -1.0
    state[S_FIRST_90] = -1.0
    state[S_LAST_OUT_DIST] = -1.0


@numba.njit(cache=True, error_model="numpy")
def advance(state, ring, n_steps, gains, table, a, b, w, noise, split, source, external, record):
    """Advance the closed loop by ``n_steps`` samples (stops at the horizon N).

    Parameters
    ----------
    state, ring : float64 arrays (STATE_SIZE,) and (d,)
        The loop state (layout ``S_*``) and the plant's dead-time line.
    n_steps : int
        Samples to run.
    gains : float64 array (8,)
        Kp0, Ki0, Kd0, Ke, Kec, Kup, Kui, Kud.
    table : the fuzzy table of :func:`thermal_env.fuzzy.fuzzy_table`.
    a, b, w : float64 arrays (N,)
        Plant coefficients and load disturbance per sample (a ``ModeProfile``).
    noise : float64 array, (N,) or empty
        Measurement noise added to y before the controller sees it.
    split : int
        First sample of the disturbance segment (N if the mode has none).
    source : int
        ``SOURCE_FUZZY``, ``SOURCE_PHI`` (``external[:3]`` = phi) or ``SOURCE_HEATER``
        (``external[0]`` = u, already in [U_MIN, U_MAX]).
    record : float64 array, (6, N) or (0, 0)
        If not empty, receives the rows ``TRAJ_NAMES`` of every sample run.

    Returns
    -------
    int
        The number of samples run.
    """
    kp0, ki0, kd0, ke, kec, kup, kui, kud = gains[0], gains[1], gains[2], gains[3], gains[4], gains[5], gains[6], gains[7]
    delay = ring.size
    has_noise = noise.size > 0
    recording = record.shape[1] > 0
    # The state lives in locals inside the loop (registers); it is stored back at the end.
    y = state[S_Y]
    e = state[S_E]
    ec = state[S_EC]
    integral = state[S_INTEGRAL]
    u = state[S_U_PREV]
    itae = state[S_ITAE]
    iae = state[S_IAE]
    ise = state[S_ISE]
    isu = state[S_ISU]
    y_max = state[S_Y_MAX]
    last_out_step = int(state[S_LAST_OUT_STEP])
    first_10 = int(state[S_FIRST_10])
    first_90 = int(state[S_FIRST_90])
    peak_dev = state[S_PEAK_DEV]
    last_out_dist = int(state[S_LAST_OUT_DIST])
    k = int(state[S_K])
    pos = int(state[S_RING_POS])
    stop = min(k + n_steps, N_SAMPLES)
    n_run = stop - k
    kp = ki = kd = 0.0
    while k < stop:
        if source == SOURCE_HEATER:
            u = external[0]
            integral += e * _TS
        else:
            if source == SOURCE_FUZZY:
                e32 = np.float64(np.float32(e))
                ec32 = np.float64(np.float32(ec))
                phi_p, phi_i, phi_d = lookup(table, ke * e32, kec * ec32)
                phi_p = np.float64(np.float32(phi_p))
                phi_i = np.float64(np.float32(phi_i))
                phi_d = np.float64(np.float32(phi_d))
            else:
                phi_p, phi_i, phi_d = external[0], external[1], external[2]
            kp = max(0.0, kp0 + kup * phi_p)
            ki = max(0.0, ki0 + kui * phi_i)
            kd = max(0.0, kd0 + kud * phi_d)
            integral_try = integral + e * _TS
            raw = kp * e + ki * integral_try + kd * ec
            if (raw > U_MAX and e > 0.0) or (raw < U_MIN and e < 0.0):
                # conditional integration: freeze I while the actuator saturates and e pushes further
                raw = kp * e + ki * integral + kd * ec
            else:
                integral = integral_try
            u = min(max(raw, U_MIN), U_MAX)

        true_e = _R - y
        abs_e = abs(true_e)
        t = k * _TS
        itae += t * abs_e * _TS
        iae += abs_e * _TS
        ise += true_e * true_e * _TS
        isu += u * u * _TS
        if k < split:
            if y > y_max:
                y_max = y
            if abs_e > _BAND:
                last_out_step = k
            if first_10 < 0 and y >= 0.1 * _R:
                first_10 = k
            if first_90 < 0 and y >= 0.9 * _R:
                first_90 = k
        else:
            if abs_e > peak_dev:
                peak_dev = abs_e
            if abs_e > _BAND:
                last_out_dist = k
        if recording:
            record[0, k] = y
            record[1, k] = u
            record[2, k] = true_e
            record[3, k] = kp
            record[4, k] = ki
            record[5, k] = kd

        v = u + w[k]
        if delay > 0:
            delayed = ring[pos]
            ring[pos] = v
            pos += 1
            if pos == delay:
                pos = 0
        else:
            delayed = v
        y = a[k] * y + b[k] * delayed

        k += 1
        if k < N_SAMPLES:
            e_prev = e
            e = _R - (y + noise[k]) if has_noise else _R - y
            ec = (e - e_prev) / _TS

    state[S_Y] = y
    state[S_E] = e
    state[S_EC] = ec
    state[S_INTEGRAL] = integral
    state[S_U_PREV] = u
    state[S_ITAE] = itae
    state[S_IAE] = iae
    state[S_ISE] = ise
    state[S_ISU] = isu
    state[S_Y_MAX] = y_max
    state[S_LAST_OUT_STEP] = last_out_step
    state[S_FIRST_10] = first_10
    state[S_FIRST_90] = first_90
    state[S_PEAK_DEV] = peak_dev
    state[S_LAST_OUT_DIST] = last_out_dist
    state[S_K] = k
    state[S_RING_POS] = pos
    return n_run


@numba.njit(cache=True, error_model="numpy")
def _settling(last_out, first, last, offset_s):
    """The settling rule of SPEC section 5 on the samples first ... last."""
    if last_out < first:
        return 0.0
    if last_out == last:
        return np.inf
    return (last_out + 1) * _TS - offset_s


@numba.njit(cache=True, error_model="numpy")
def finalise(state, split, out):
    """Write the metrics of a finished episode into ``out`` (order ``METRIC_NAMES``)."""
    out[0] = state[S_ITAE] + GAMMA * state[S_ISU]
    out[1] = state[S_ITAE]
    out[2] = state[S_IAE]
    out[3] = state[S_ISE]
    out[4] = state[S_ISU]
    out[5] = max(0.0, (state[S_Y_MAX] - _R) / _R * 100.0)
    out[6] = _settling(int(state[S_LAST_OUT_STEP]), 0, split - 1, 0.0)
    first_10 = int(state[S_FIRST_10])
    first_90 = int(state[S_FIRST_90])
    out[7] = np.inf if first_10 < 0 or first_90 < 0 else first_90 * _TS - first_10 * _TS
    if split < N_SAMPLES:
        out[8] = state[S_PEAK_DEV]
        out[9] = _settling(int(state[S_LAST_OUT_DIST]), split, N_SAMPLES - 1, split * _TS)
    else:
        out[8] = np.nan
        out[9] = np.nan


@numba.njit(cache=True, error_model="numpy")
def run_batch(gains, table, a, b, w, delay, split, out):
    """Run full fuzzy-PID episodes for each row of ``gains`` (n, 8) into ``out`` (n, 10)."""
    state = np.empty(STATE_SIZE)
    ring = np.empty(delay)
    no_noise = np.empty(0)
    no_external = np.empty(0)
    no_record = np.empty((0, 0))
    for n in range(gains.shape[0]):
        init_state(state, ring, no_noise)
        advance(state, ring, N_SAMPLES, gains[n], table, a, b, w, no_noise, split, SOURCE_FUZZY, no_external, no_record)
        finalise(state, split, out[n])
