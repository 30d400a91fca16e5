r"""The closed-loop kernel behind ``evaluate``, ``evaluate_batch`` and ``ThermalFOPDTEnv.step``.

At each sample *k* the loop (SPEC sections 1, 4 and 5)

1. takes the measured error :math:`e_k` and its rate :math:`ec_k` from the state,
2. computes the heater command :math:`u_k` from one of three sources:
   the fuzzy engine (``SOURCE_FUZZY``), gain corrections given from outside
   (``SOURCE_PHI``, the env's ``action_type="gains"``) or a heater command given
   from outside (``SOURCE_HEATER``),
3. adds sample *k*'s terms to the running metrics,
4. advances the plant, :math:`y_{k+1} = a_k y_k + b_k v_{k-d}`, :math:`v = u + w`,
5. measures :math:`e_{k+1} = r - (y_{k+1} + n_{k+1})` and
   :math:`ec_{k+1} = (e_{k+1} - e_k) / T_s`.

Two loops run it, both built from the same per-sample functions (``fuzzy_inputs``,
``triangle``, ``interpolate``, ``phi_from_parts``, ``fuzzy_pid``, ``add_costs``,
``track_step``, ``track_disturbance``), operation for operation, so that they agree to
the last bit (the tests check it): :func:`advance` steps one episode (the env,
``simulate``, the floors, and ``evaluate`` of a single gain set) and :func:`run_batch` runs
the episodes of ``evaluate_batch`` in groups of 16, 8 or 4 side by side, the layout in which
LLVM vectorises the arithmetic over episodes.

The fuzzy engine's interface is single precision: it reads ``float32(e_k)`` and
``float32(ec_k)`` and its outputs are rounded to ``float32``, exactly what a policy
sees and sends through the env's float32 spaces. That is why a rollout of
:class:`~thermal_env.policy.FuzzyPIDPolicy` equals ``evaluate`` to the last bit;
the rounding moves F by about 1e-7, far inside SPEC's 2e-3 tolerance on F.
"""

from __future__ import annotations

import contextlib
import threading

import numba
import numpy as np

from .fuzzy import divide, interpolate, triangle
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


@numba.njit(cache=True, inline="always", error_model="numpy")
def fuzzy_inputs(e, ec, ke, kec):
    """The fuzzy engine's inputs e_n = Ke float32(e) and ec_n = Kec float32(ec)."""
    return ke * np.float64(np.float32(e)), kec * np.float64(np.float32(ec))


@numba.njit(cache=True, inline="always", error_model="numpy")
def fuzzy_phi(table, e, ec, ke, kec):
    """The fuzzy engine's corrections at (e, ec): float32 in, F (SPEC section 3), float32 out."""
    e_n, ec_n = fuzzy_inputs(e, ec, ke, kec)
    oa, ob, oc, wa, wb, wc = triangle(e_n, ec_n)
    n_p, n_i, n_d, d_p, d_i, d_d = interpolate(table, oa, ob, oc, wa, wb, wc)
    return phi_from_parts(n_p, n_i, n_d, d_p, d_i, d_d)


@numba.njit(cache=True, inline="always", error_model="numpy")
def phi_from_parts(n_p, n_i, n_d, d_p, d_i, d_d):
    """F from the interpolated centroid parts, rounded to float32 like a policy's action."""
    phi_p, phi_i, phi_d = divide(n_p, n_i, n_d, d_p, d_i, d_d)
    return np.float64(np.float32(phi_p)), np.float64(np.float32(phi_i)), np.float64(np.float32(phi_d))


@numba.njit(cache=True, inline="always", error_model="numpy")
def fuzzy_pid(kp0, ki0, kd0, kup, kui, kud, phi_p, phi_i, phi_d, e, ec, integral):
    """The self-tuning PID law of SPEC section 4; returns ``(u, integral, kp, ki, kd)``.

    Written with selects only, so that the batch kernel vectorises it over episodes.
    """
    kp = max(0.0, kp0 + kup * phi_p)
    ki = max(0.0, ki0 + kui * phi_i)
    kd = max(0.0, kd0 + kud * phi_d)
    integral_try = integral + e * _TS
    raw = kp * e + ki * integral_try + kd * ec
    # conditional integration: freeze I while the actuator saturates and e pushes further
    freeze = ((raw > U_MAX) & (e > 0.0)) | ((raw < U_MIN) & (e < 0.0))
    frozen = kp * e + ki * integral + kd * ec
    u = min(max(frozen if freeze else raw, U_MIN), U_MAX)
    return u, (integral if freeze else integral_try), kp, ki, kd


@numba.njit(cache=True, inline="always", error_model="numpy")
def add_costs(itae, iae, ise, isu, t, true_e, u):
    """Sample k's terms of the integrals of SPEC section 5 (rectangle rule, weight Ts)."""
    abs_e = abs(true_e)
    return itae + t * abs_e * _TS, iae + abs_e * _TS, ise + true_e * true_e * _TS, isu + u * u * _TS


@numba.njit(cache=True, inline="always", error_model="numpy")
def track_step(y_max, last_out, first_10, first_90, k, y, true_e):
    """Peak, last sample outside the band, first samples at 10 % and 90 % of r (step segment)."""
    y_max = y if y > y_max else y_max
    last_out = k if abs(true_e) > _BAND else last_out
    first_10 = k if (first_10 < 0) & (y >= 0.1 * _R) else first_10
    first_90 = k if (first_90 < 0) & (y >= 0.9 * _R) else first_90
    return y_max, last_out, first_10, first_90


@numba.njit(cache=True, inline="always", error_model="numpy")
def track_disturbance(peak_dev, last_out, k, true_e):
    """Largest deviation and last sample outside the band (disturbance segment)."""
    abs_e = abs(true_e)
    return (abs_e if abs_e > peak_dev else peak_dev), (k if abs_e > _BAND else last_out)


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
                phi_p, phi_i, phi_d = fuzzy_phi(table, e, ec, ke, kec)
            else:
                phi_p, phi_i, phi_d = external[0], external[1], external[2]
            u, integral, kp, ki, kd = fuzzy_pid(kp0, ki0, kd0, kup, kui, kud, phi_p, phi_i, phi_d, e, ec, integral)

        true_e = _R - y
        itae, iae, ise, isu = add_costs(itae, iae, ise, isu, k * _TS, true_e, u)
        if k < split:
            y_max, last_out_step, first_10, first_90 = track_step(y_max, last_out_step, first_10, first_90, k, y, true_e)
        else:
            peak_dev, last_out_dist = track_disturbance(peak_dev, last_out_dist, k, true_e)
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


# Larger than any delay line (at most N_SAMPLES long), a power of two minus one.
_SLOT_MASK = 16383
# (width, more than): groups of a width while more than that many episodes are left (split_batch)
_SPLIT_RULE = ((16, 12), (8, 4), (4, 1))
#: The numbers of episodes that the batch kernel runs side by side (multiples of 4, one AVX2
#: vector of float64); ``run_batch`` splits a batch into groups of these sizes.
LANE_WIDTHS = tuple(width for width, _ in _SPLIT_RULE)
_MAX_LANES = LANE_WIDTHS[0]
# Rows of the batch kernel's state, one entry per lane each: rows 0-7 the gains Kp0 ... Kud,
# then the loop state, the metrics, and the scratch that carries the fuzzy lookup from one
# pass to the next.
(_Y, _E, _E_PREV, _EC, _INTEGRAL, _V, _ITAE, _IAE, _ISE, _ISU, _Y_MAX, _LAST_OUT_STEP, _FIRST_10, _FIRST_90,
 _PEAK_DEV, _LAST_OUT_DIST, _OFFSET_A, _OFFSET_B, _OFFSET_C, _WEIGHT_A, _WEIGHT_B, _WEIGHT_C,
 _NUM_P, _NUM_I, _NUM_D, _DEN_P, _DEN_I, _DEN_D, _ROWS) = range(8, 8 + 29)


@numba.njit(cache=True, inline="always", error_model="numpy")
def _lanes(L, gains, first, n_lanes, table, a, b, w, delay, split, lanes, out):
    """Full fuzzy-PID episodes for the rows ``first ... first + n_lanes - 1`` of ``gains``, L side by side.

    The same arithmetic as :func:`advance`, operation for operation, so the results are
    identical to the last bit; only the order of the work differs. Each sample runs in
    passes over the L episodes: the fuzzy triangles (vectorised), the table loads
    (scalar loads, which LLVM's SLP vectoriser packs into vectors), the settling trackers
    and the PID law, the costs and the plant (vectorised). ``lanes`` is scratch for the
    state, at least (_ROWS + delay) x L numbers: one row per quantity with the episodes side
    by side, then the delay line. Lanes beyond ``n_lanes`` repeat the last episode and are
    not written out. Inlined into one function per width, so that LLVM sees L as a constant.
    """
    S = lanes
    S[:] = 0.0
    for lane in range(L):
        src = first + min(lane, n_lanes - 1)
        for p in range(8):
            S[p * L + lane] = gains[src, p]
        S[_E * L + lane] = _R
        S[_E_PREV * L + lane] = _R  # e_{-1} = e_0: no derivative kick
        S[_Y_MAX * L + lane] = -np.inf
        S[_LAST_OUT_STEP * L + lane] = -1.0
        S[_FIRST_10 * L + lane] = -1.0
        S[_FIRST_90 * L + lane] = -1.0
        S[_LAST_OUT_DIST * L + lane] = -1.0
    ring = _ROWS * L
    pos = 0
    written = -1  # the delay-line slot whose value the next pass writes (see below)
    for k in range(N_SAMPLES):
        t = k * _TS
        kf = float(k)
        ak = a[k]
        bk = b[k]
        wk = w[k]
        pre = k < split
        # Pass 1: the triangle of the fuzzy table that holds each episode's (e, ec).
        for lane in range(L):
            e = S[_E * L + lane]
            ec = (e - S[_E_PREV * L + lane]) / _TS
            S[_EC * L + lane] = ec
            e_n, ec_n = fuzzy_inputs(e, ec, S[3 * L + lane], S[4 * L + lane])
            oa, ob, oc, wa, wb, wc = triangle(e_n, ec_n)
            S[_OFFSET_A * L + lane] = oa
            S[_OFFSET_B * L + lane] = ob
            S[_OFFSET_C * L + lane] = oc
            S[_WEIGHT_A * L + lane] = wa
            S[_WEIGHT_B * L + lane] = wb
            S[_WEIGHT_C * L + lane] = wc
        # The delay line gets the previous sample's v here, not in pass 3: a store through a
        # computed index there would stop LLVM from vectorising pass 3.
        if written >= 0:
            for lane in range(L):
                S[ring + (written & _SLOT_MASK) * L + lane] = S[_V * L + lane]
        # Pass 2: the table loads, four episodes at a time so that each store fills a vector.
        for g in range(0, L, 4):
            p0 = _lane_parts(table, S, L, g)
            p1 = _lane_parts(table, S, L, g + 1)
            p2 = _lane_parts(table, S, L, g + 2)
            p3 = _lane_parts(table, S, L, g + 3)
            S[_NUM_P * L + g], S[_NUM_P * L + g + 1], S[_NUM_P * L + g + 2], S[_NUM_P * L + g + 3] = p0[0], p1[0], p2[0], p3[0]
            S[_NUM_I * L + g], S[_NUM_I * L + g + 1], S[_NUM_I * L + g + 2], S[_NUM_I * L + g + 3] = p0[1], p1[1], p2[1], p3[1]
            S[_NUM_D * L + g], S[_NUM_D * L + g + 1], S[_NUM_D * L + g + 2], S[_NUM_D * L + g + 3] = p0[2], p1[2], p2[2], p3[2]
            S[_DEN_P * L + g], S[_DEN_P * L + g + 1], S[_DEN_P * L + g + 2], S[_DEN_P * L + g + 3] = p0[3], p1[3], p2[3], p3[3]
            S[_DEN_I * L + g], S[_DEN_I * L + g + 1], S[_DEN_I * L + g + 2], S[_DEN_I * L + g + 3] = p0[4], p1[4], p2[4], p3[4]
            S[_DEN_D * L + g], S[_DEN_D * L + g + 1], S[_DEN_D * L + g + 2], S[_DEN_D * L + g + 3] = p0[5], p1[5], p2[5], p3[5]
        # The settling and peak trackers, in their own loop: a branch inside the next one
        # would keep it from being vectorised.
        if pre:
            for lane in range(L):
                y = S[_Y * L + lane]
                y_max, last_out, first_10, first_90 = track_step(
                    S[_Y_MAX * L + lane], S[_LAST_OUT_STEP * L + lane], S[_FIRST_10 * L + lane],
                    S[_FIRST_90 * L + lane], kf, y, _R - y,
                )
                S[_Y_MAX * L + lane] = y_max
                S[_LAST_OUT_STEP * L + lane] = last_out
                S[_FIRST_10 * L + lane] = first_10
                S[_FIRST_90 * L + lane] = first_90
        else:
            for lane in range(L):
                peak_dev, last_out = track_disturbance(
                    S[_PEAK_DEV * L + lane], S[_LAST_OUT_DIST * L + lane], kf, _R - S[_Y * L + lane]
                )
                S[_PEAK_DEV * L + lane] = peak_dev
                S[_LAST_OUT_DIST * L + lane] = last_out
        # Pass 3: F, the PID law, the costs and the plant (SPEC sections 1, 4 and 5).
        # (pos & _SLOT_MASK == pos; the mask tells LLVM that the index is not negative.)
        slot = ring + (pos & _SLOT_MASK) * L
        for lane in range(L):
            delayed = S[slot + lane]
            e = S[_E * L + lane]
            ec = S[_EC * L + lane]
            y = S[_Y * L + lane]
            phi_p, phi_i, phi_d = phi_from_parts(
                S[_NUM_P * L + lane], S[_NUM_I * L + lane], S[_NUM_D * L + lane],
                S[_DEN_P * L + lane], S[_DEN_I * L + lane], S[_DEN_D * L + lane],
            )
            u, integral, _, _, _ = fuzzy_pid(
                S[lane], S[L + lane], S[2 * L + lane], S[5 * L + lane], S[6 * L + lane], S[7 * L + lane],
                phi_p, phi_i, phi_d, e, ec, S[_INTEGRAL * L + lane],
            )
            S[_INTEGRAL * L + lane] = integral
            true_e = _R - y
            itae, iae, ise, isu = add_costs(
                S[_ITAE * L + lane], S[_IAE * L + lane], S[_ISE * L + lane], S[_ISU * L + lane], t, true_e, u
            )
            S[_ITAE * L + lane] = itae
            S[_IAE * L + lane] = iae
            S[_ISE * L + lane] = ise
            S[_ISU * L + lane] = isu
            S[_V * L + lane] = u + wk
            y_next = ak * y + bk * delayed
            S[_Y * L + lane] = y_next
            S[_E_PREV * L + lane] = e
            S[_E * L + lane] = _R - y_next
        written = pos
        pos += 1
        if pos == delay:
            pos = 0
    state = np.zeros(STATE_SIZE)
    for lane in range(n_lanes):
        state[S_ITAE] = S[_ITAE * L + lane]
        state[S_IAE] = S[_IAE * L + lane]
        state[S_ISE] = S[_ISE * L + lane]
        state[S_ISU] = S[_ISU * L + lane]
        state[S_Y_MAX] = S[_Y_MAX * L + lane]
        state[S_LAST_OUT_STEP] = S[_LAST_OUT_STEP * L + lane]
        state[S_FIRST_10] = S[_FIRST_10 * L + lane]
        state[S_FIRST_90] = S[_FIRST_90 * L + lane]
        state[S_PEAK_DEV] = S[_PEAK_DEV * L + lane]
        state[S_LAST_OUT_DIST] = S[_LAST_OUT_DIST * L + lane]
        finalise(state, split, out[first + lane])


@numba.njit(cache=True, inline="always", error_model="numpy")
def _lane_parts(table, S, L, lane):
    return interpolate(
        table, S[_OFFSET_A * L + lane], S[_OFFSET_B * L + lane], S[_OFFSET_C * L + lane],
        S[_WEIGHT_A * L + lane], S[_WEIGHT_B * L + lane], S[_WEIGHT_C * L + lane],
    )


@numba.njit(cache=True, error_model="numpy")
def _run_lanes_16(gains, first, n_lanes, table, a, b, w, delay, split, lanes, out):
    _lanes(16, gains, first, n_lanes, table, a, b, w, delay, split, lanes, out)


@numba.njit(cache=True, error_model="numpy")
def _run_lanes_8(gains, first, n_lanes, table, a, b, w, delay, split, lanes, out):
    _lanes(8, gains, first, n_lanes, table, a, b, w, delay, split, lanes, out)


@numba.njit(cache=True, error_model="numpy")
def _run_lanes_4(gains, first, n_lanes, table, a, b, w, delay, split, lanes, out):
    _lanes(4, gains, first, n_lanes, table, a, b, w, delay, split, lanes, out)


_LANE_KERNELS = {16: _run_lanes_16, 8: _run_lanes_8, 4: _run_lanes_4}


def split_batch(n: int) -> list[tuple[int, int]]:
    """The groups ``(width, count)`` that :func:`run_batch` runs ``n`` episodes in, in order.

    ``width`` is a lane width (``count`` of its lanes in use) or 1 for one episode through
    :func:`advance`. Measured per sample here: 16 lanes cost about 150 ns, 8 lanes 82 ns,
    4 lanes 52 ns and one episode through :func:`advance` 35 ns, whence the rule: groups of 16
    while more than 12 episodes are left, of 8 while more than 4, of 4 while at least 2.
    """
    groups = []
    left = n
    for width, more_than in _SPLIT_RULE:
        while left > more_than:
            count = min(width, left)
            groups.append((width, count))
            left -= count
    if left:
        groups.append((1, left))
    return groups


@numba.njit(cache=True, error_model="numpy")
def run_episode(gains, table, a, b, w, delay, split, source, external, record, out):
    """One whole noise-free episode through :func:`advance`; its metrics go into ``out`` (10,).

    ``source``, ``external`` and ``record`` as in :func:`advance` (``record`` of shape (0, 0)
    records nothing).
    """
    state = np.empty(STATE_SIZE)
    ring = np.empty(delay)
    no_noise = np.empty(0)
    init_state(state, ring, no_noise)
    advance(state, ring, N_SAMPLES, gains, table, a, b, w, no_noise, split, source, external, record)
    finalise(state, split, out)


@numba.njit(cache=True, error_model="numpy")
def _run_one_by_one(gains, first, count, table, a, b, w, delay, split, out):
    no_external = np.empty(0)
    no_record = np.empty((0, 0))
    for row in range(first, first + count):
        run_episode(gains[row], table, a, b, w, delay, split, SOURCE_FUZZY, no_external, no_record, out[row])


_COMPILE_LOCK = threading.Lock()


@contextlib.contextmanager
def _slp_vectorizer():
    """Switch on LLVM's SLP vectoriser for the numba compilations inside the block.

    numba leaves it off unless ``NUMBA_SLP_VECTORIZE`` is set. :func:`_lanes` needs it to
    build vectors from pass 2's table loads (about 12 % faster); :func:`advance` is better
    without it. It changes no result: without fast-math flags, LLVM vectorises IEEE
    operations one for one.
    """
    before = numba.config.SLP_VECTORIZE
    numba.config.SLP_VECTORIZE = 1
    try:
        yield
    finally:
        numba.config.SLP_VECTORIZE = before


def _cache_aligned_empty(n: int) -> np.ndarray:
    """``np.empty(n)`` that starts on a 64-byte cache line.

    numpy aligns to 16 bytes; on a row that starts mid-line, a quarter of the kernel's 32-byte
    vector loads and stores straddle two cache lines, which made it about 10 % slower.
    """
    buffer = np.empty(n + 8)
    start = (-buffer.ctypes.data % 64) // 8
    return buffer[start:start + n]


def run_batch(gains, table, a, b, w, delay, split, out) -> None:
    """Run full fuzzy-PID episodes for each row of ``gains`` (n, 8) into ``out`` (n, 10).

    The episodes run in the groups of :func:`split_batch`: side by side in :func:`_lanes`, and
    a last single one through :func:`advance`; both give the same numbers to the last bit.
    """
    lanes = _cache_aligned_empty((_ROWS + delay) * _MAX_LANES)
    first = 0
    for width, count in split_batch(gains.shape[0]):
        if width == 1 or not 0 < delay <= N_SAMPLES:
            _run_one_by_one(gains, first, count, table, a, b, w, delay, split, out)
        else:
            args = (gains, first, count, table, a, b, w, delay, split, lanes, out)
            _compiled_with_slp(_LANE_KERNELS[width], args)(*args)
        first += count


def _compiled_with_slp(kernel, args):
    """``kernel``, compiled (or loaded from numba's cache) for ``args`` with the SLP vectoriser on.

    Only the first call compiles; the lock keeps two threads from toggling numba's setting at once.
    """
    if not kernel.signatures:
        with _COMPILE_LOCK:
            if not kernel.signatures:
                with _slp_vectorizer():
                    kernel.compile(tuple(numba.typeof(arg) for arg in args))
    return kernel
