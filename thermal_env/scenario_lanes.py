"""Episodes on plants of their own, side by side: gain sets scored over many scenarios in lanes.

:mod:`thermal_env.lanes` runs many gain sets on one plant: its lanes share the plant's
coefficients, its dead-time line and its load-step sample. The robust track scores one gain set
on 216 plants, each with its own dead time and load step, which there ran as 216 single
episodes. Here each lane has its own plant coefficients, its own dead-time line (the slots of the
longest line, each lane cycling through its own ``delay + 1``) and its own load-step sample; every
other pass of a sample is the kernel's own (:mod:`thermal_env.kernel`, inlined), so each lane does
the arithmetic that its episode does alone, in the same order: the same bits (the tests check it).

Only noise-free episodes on SPEC's set-up (every scenario of ``scenario_family``) take the lanes;
any other scenario runs through :func:`thermal_env.loop.batch_metrics`, one scenario at a time.
"""

from __future__ import annotations

import functools
import hashlib
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np
from numba.core import caching

from . import _numba_cache, kernel, lanes
from .fuzzy import fuzzy_table
from .gains import as_gain_array
from .kernel import METRIC_NAMES, _command, _fuzzy_passes, add_costs, track_disturbance, track_step
from .loop import batch_metrics
from .scenario import Scenario, as_scenario, plant_profile
from .spec import N_SAMPLES

__all__ = ["scenario_metrics", "scenario_costs"]

_HERE = Path(__file__).resolve()


class _StampedLocator(_numba_cache.SourcesStampedLocator):
    """numba's locator for this file's compiled functions: they inline the kernel's loop, so
    their stamp covers the kernel's sources (``_numba_cache.sources_digest``) and this file."""

    @classmethod
    def from_function(cls, py_func, py_file):
        if Path(py_file).resolve() != _HERE:
            return None
        for locator_class in caching.CacheImpl._locator_classes:
            if issubclass(locator_class, _numba_cache.SourcesStampedLocator):
                continue
            inner = locator_class.from_function(py_func, py_file)
            if inner is not None:
                digest = hashlib.sha256((_numba_cache.sources_digest() + _HERE.read_text()).encode()).hexdigest()
                return cls(inner, digest)
        return None


if _StampedLocator not in caching.CacheImpl._locator_classes:
    caching.CacheImpl._locator_classes.insert(0, _StampedLocator)

_R, _Y0, _TS, _U_MIN, _U_MAX, _ALPHA, _BAND, _DIRECTION, _RISE_10, _RISE_90 = kernel._SPEC_LOOP
_SLOT_MASK = kernel._SLOT_MASK


@numba.njit(cache=True, inline="always", error_model="numpy")
def _track_own_splits(S, L, kf, r, band, direction, rise_10, rise_90):
    """The kernel's trackers (``kernel._track``), each lane before or after its own load step:
    both trackers' updates, each kept or dropped by a select, so that the loop has no branch and
    LLVM vectorises it as it does the kernel's."""
    for lane in range(L):
        y = S[kernel._Y * L + lane]
        pre = kf < S[kernel._SPLIT * L + lane]
        old_max, old_out = S[kernel._Y_MAX * L + lane], S[kernel._LAST_OUT_STEP * L + lane]
        old_10, old_90 = S[kernel._FIRST_10 * L + lane], S[kernel._FIRST_90 * L + lane]
        old_peak, old_dist = S[kernel._PEAK_DEV * L + lane], S[kernel._LAST_OUT_DIST * L + lane]
        y_max, last_out, first_10, first_90 = track_step(
            old_max, old_out, old_10, old_90, kf, y, r - y, band, direction, rise_10, rise_90)
        peak_dev, last_dist = track_disturbance(old_peak, old_dist, kf, r - y, band)
        S[kernel._Y_MAX * L + lane] = y_max if pre else old_max
        S[kernel._LAST_OUT_STEP * L + lane] = last_out if pre else old_out
        S[kernel._FIRST_10 * L + lane] = first_10 if pre else old_10
        S[kernel._FIRST_90 * L + lane] = first_90 if pre else old_90
        S[kernel._PEAK_DEV * L + lane] = old_peak if pre else peak_dev
        S[kernel._LAST_OUT_DIST * L + lane] = old_dist if pre else last_dist


# Rows of scratch between the kernel's rows and the dead-time lines: each lane's delayed commands
# and plant coefficients of the sample, gathered in a pass of their own so that pass 3 reads rows
# of L numbers at offsets known at compile time, as the kernel's does (so that LLVM can tell the
# rows apart and vectorise the loop), and the per-lane indexing stays in the gather and scatter.
_SCRATCH_ROWS = 7
_OLDER, _NEWER, _SA, _SB1, _SB2, _SW, _NO_DELAY = range(kernel.N_ROWS, kernel.N_ROWS + _SCRATCH_ROWS)
_RING_ROW = kernel.N_ROWS + _SCRATCH_ROWS


def state_size(longest_delay: int, lanes_: int) -> int:
    """Numbers in the state of ``lanes_`` lanes whose longest dead time is ``longest_delay`` samples."""
    return kernel.state_size(longest_delay, lanes_) + _SCRATCH_ROWS * lanes_


@numba.njit(cache=True, inline="always", error_model="numpy")
def _gather(S, L, k, plants, lane_plants, lane_pos):
    """Each lane's v[k-d-1], v[k-d] (its own line: slot ``lane_pos[lane]`` and the next) and its
    plant's coefficients at sample k, into the scratch rows."""
    ring = _RING_ROW * L
    for lane in range(L):
        p = lane_plants[lane]
        pos = lane_pos[lane]
        next_pos = 0 if S[_NO_DELAY * L + lane] != 0.0 else pos + 1
        if next_pos > int(S[kernel._DELAY * L + lane]):
            next_pos = 0
        S[_OLDER * L + lane] = S[ring + (pos & _SLOT_MASK) * L + lane]
        S[_NEWER * L + lane] = S[ring + (next_pos & _SLOT_MASK) * L + lane]
        S[_SA * L + lane] = plants[p, kernel._A, k]
        S[_SB1 * L + lane] = plants[p, kernel._B1, k]
        S[_SB2 * L + lane] = plants[p, kernel._B2, k]
        S[_SW * L + lane] = plants[p, kernel._W, k]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _plant_pass(S, L, t, no_external):
    """Pass 3 of ``kernel.step_lanes`` (the command, the costs, the plant), each lane with its own
    plant coefficients and delayed commands from the scratch rows (:func:`_gather`)."""
    for lane in range(L):
        older_v = S[_OLDER * L + lane]
        newer_v = S[_NEWER * L + lane]
        ak, b1k = S[_SA * L + lane], S[_SB1 * L + lane]
        b2k, wk = S[_SB2 * L + lane], S[_SW * L + lane]
        no_delay = S[_NO_DELAY * L + lane]
        e = S[kernel._E * L + lane]
        u, integral, _, _, _ = _command(S, L, lane, kernel.SOURCE_FUZZY, no_external, _TS, _U_MIN, _U_MAX)
        S[kernel._INTEGRAL * L + lane] = integral
        y = S[kernel._Y * L + lane]
        true_e = _R - y
        itae, iae, ise, isu = add_costs(
            S[kernel._ITAE * L + lane], S[kernel._IAE * L + lane], S[kernel._ISE * L + lane],
            S[kernel._ISU * L + lane], t, true_e, u, _TS,
        )
        S[kernel._ITAE * L + lane] = itae
        S[kernel._IAE * L + lane] = iae
        S[kernel._ISE * L + lane] = ise
        S[kernel._ISU * L + lane] = isu
        v = u + wk
        S[kernel._U * L + lane] = u
        S[kernel._V * L + lane] = v
        delayed = v if no_delay != 0.0 else newer_v
        y_next = ak * y + b1k * delayed + b2k * older_v
        S[kernel._Y * L + lane] = y_next
        S[kernel._E_PREV * L + lane] = e
        S[kernel._E * L + lane] = _R - y_next


@numba.njit(cache=True, inline="always", error_model="numpy")
def _scatter(S, L, lane_pos):
    """Each lane's v[k] into the slot of its v[k-d-1] (read by :func:`_gather`); the line moves on."""
    ring = _RING_ROW * L
    for lane in range(L):
        pos = lane_pos[lane]
        S[ring + (pos & _SLOT_MASK) * L + lane] = S[kernel._V * L + lane]
        lane_pos[lane] = 0 if pos >= int(S[kernel._DELAY * L + lane]) else pos + 1


@numba.njit(cache=True, inline="always", error_model="numpy")
def _group(L, S, gains, plants, delays, splits, plant_of, first, n_lanes, table, setup, out):
    """Whole noise-free fuzzy-PID episodes ``first ... first + n_lanes - 1`` (episode i: gains row i
    on plant ``p = plant_of[i]``, ``plants[p]``, with dead time ``delays[p]`` and load step at
    ``splits[p]``), on SPEC's set-up; ``S`` holds :func:`state_size` numbers for the longest delay."""
    no_noise = np.empty((0, 0))
    no_external = np.empty((0, 0))
    kernel.init_state(S, L, gains, first, n_lanes, 0, 0, setup, no_noise)
    lane_plants = np.empty(L, dtype=np.int64)
    lane_pos = np.zeros(L, dtype=np.int64)
    for lane in range(L):
        lane_plants[lane] = plant_of[first + min(lane, n_lanes - 1)]  # lanes beyond n_lanes repeat the last episode
        S[kernel._DELAY * L + lane] = delays[lane_plants[lane]]
        S[kernel._SPLIT * L + lane] = splits[lane_plants[lane]]
        S[_NO_DELAY * L + lane] = 1.0 if delays[lane_plants[lane]] == 0 else 0.0
    for k in range(N_SAMPLES):
        _fuzzy_passes(S, L, table, _TS, _ALPHA)
        _track_own_splits(S, L, float(k), _R, _BAND, _DIRECTION, _RISE_10, _RISE_90)
        _gather(S, L, k, plants, lane_plants, lane_pos)
        _plant_pass(S, L, k * _TS, no_external)
        _scatter(S, L, lane_pos)
    for lane in range(L):
        S[kernel._K * L + lane] = N_SAMPLES
        S[kernel._POS * L + lane] = lane_pos[lane]
    for lane in range(n_lanes):
        kernel.finalise(S, L, lane, out[first + lane])


@numba.njit(cache=True, error_model="numpy", nogil=True)
def _lanes_16(S, gains, plants, delays, splits, plant_of, first, n_lanes, table, setup, out):
    _group(16, S, gains, plants, delays, splits, plant_of, first, n_lanes, table, setup, out)


@numba.njit(cache=True, error_model="numpy", nogil=True)
def _lanes_8(S, gains, plants, delays, splits, plant_of, first, n_lanes, table, setup, out):
    _group(8, S, gains, plants, delays, splits, plant_of, first, n_lanes, table, setup, out)


@numba.njit(cache=True, error_model="numpy", nogil=True)
def _lanes_4(S, gains, plants, delays, splits, plant_of, first, n_lanes, table, setup, out):
    _group(4, S, gains, plants, delays, splits, plant_of, first, n_lanes, table, setup, out)


@numba.njit(cache=True, error_model="numpy", nogil=True)
def _one_by_one(S, gains, plants, delays, splits, plant_of, first, count, table, setup, out):
    no_noise = np.empty((0, 0))
    no_external = np.empty((0, 0))
    no_record = np.empty((0, 0, 0))
    for row in range(first, first + count):
        p = plant_of[row]
        kernel.init_state(S, 1, gains, row, 1, delays[p], splits[p], setup, no_noise)
        kernel.advance(S, table, plants[p], no_noise, no_external, no_record, N_SAMPLES, kernel.SOURCE_FUZZY)
        kernel.finalise(S, 1, 0, out[row])


_LANE_KERNELS = {16: _lanes_16, 8: _lanes_8, 4: _lanes_4}


class _Plants(NamedTuple):
    """The lanes' view of some scenarios: the indices of those that take the lanes, their plant
    coefficients stacked (m, 4, N), dead times and load-step samples (m,)."""

    laned: tuple[int, ...]
    coefficients: np.ndarray
    delays: np.ndarray
    splits: np.ndarray


# A few sets kept: the robust track's training and test sets are asked for again at every gain set
# (the 216 plants' profiles, 64 of them cached by plant_profile, cost more than their episodes).
@functools.lru_cache(maxsize=4)
def _plants(scenarios: tuple[Scenario, ...]) -> _Plants:
    profiles = [plant_profile(s) for s in scenarios]
    laned = tuple(j for j, p in enumerate(profiles) if p.n_samples == N_SAMPLES and kernel.is_spec_setup(p.setup))
    chosen = [profiles[j] for j in laned]
    coefficients = np.stack([p.coefficients for p in chosen]) if chosen else np.empty((0, 4, N_SAMPLES))
    delays = np.array([p.delay_samples for p in chosen], dtype=np.int64)
    splits = np.array([p.segment_split for p in chosen], dtype=np.int64)
    for array in (coefficients, delays, splits):
        array.setflags(write=False)
    return _Plants(laned, coefficients, delays, splits)


def scenario_metrics(gains, scenarios: Sequence[Scenario | str], *, workers: int | None = None) -> np.ndarray:
    """Whole noise-free fuzzy-PID episodes of every gain set on every scenario, in lanes.

    Parameters
    ----------
    gains : array_like, shape (n, 8)
        Gain sets, one per row (order ``GAIN_NAMES``); a single set is accepted too.
    scenarios : sequence of Scenario or mode names
        The processes (at least one).
    workers : int, optional
        Threads that share the episodes (the same bits for any number); default as
        :func:`thermal_env.evaluate_batch` (``lanes.default_workers`` of the number of episodes).

    Returns
    -------
    ndarray, shape (n, len(scenarios), len(METRIC_NAMES))
        The metrics of gain set i on scenario j, the numbers that ``evaluate_batch(gains[i],
        scenarios[j])`` gives, to the bit (``METRIC_NAMES`` order; NaN for the disturbance
        metrics of a scenario without a load step).
    """
    arr = as_gain_array(gains, batch=True)
    resolved = tuple(as_scenario(s) for s in scenarios)
    if not resolved:
        raise ValueError("scenarios must hold at least one scenario, got none")
    n_episodes = arr.shape[0] * len(resolved)
    workers = lanes.default_workers(n_episodes) if workers is None else lanes.check_workers(workers)
    out = np.empty((arr.shape[0], len(resolved), len(METRIC_NAMES)))
    plants = _plants(resolved)
    for j in sorted(set(range(len(resolved))) - set(plants.laned)):  # another set-up or horizon: the general loop
        out[:, j] = batch_metrics(arr, resolved[j], workers)
    if plants.laned:
        laned = list(plants.laned)
        out[:, laned] = _run(arr, plants, workers).reshape(arr.shape[0], len(laned), -1)
    return out


def scenario_costs(gains, scenarios: Sequence[Scenario | str], *, workers: int | None = None) -> np.ndarray:
    """The cost J of every gain set on every scenario, shape (n, len(scenarios)): :func:`scenario_metrics`'s."""
    return scenario_metrics(gains, scenarios, workers=workers)[:, :, kernel.M_COST]


def _run(gains: np.ndarray, plants: _Plants, workers: int) -> np.ndarray:
    """The metrics (n * m, n_metrics) of episode ``i * m + j``: gain set i on laned scenario j."""
    m = len(plants.laned)
    episode_gains = np.repeat(gains, m, axis=0)
    plant_of = np.tile(np.arange(m, dtype=np.int64), gains.shape[0])
    out = np.empty((episode_gains.shape[0], len(METRIC_NAMES)))
    args = (episode_gains, plants.coefficients, plants.delays, plants.splits, plant_of, fuzzy_table(),
            kernel.SPEC_SETUP, out)
    ranges = lanes.split_workers(episode_gains.shape[0], workers)
    if len(ranges) <= 1:
        _run_rows(0, episode_gains.shape[0], *args)
        return out
    with ThreadPoolExecutor(max_workers=len(ranges) - 1, thread_name_prefix="thermal-env") as pool:
        futures = [pool.submit(_run_rows, first, count, *args) for first, count in ranges[1:]]
        _run_rows(*ranges[0], *args)
        for future in futures:
            future.result()
    return out


def _run_rows(first, count, gains, plants, delays, splits, plant_of, table, setup, out) -> None:
    """Episodes ``first .. first + count - 1``, group by group, with a state buffer of their own."""
    longest = int(delays[plant_of[first:first + count]].max())
    for width, size in lanes.split_batch(count):
        S = lanes.cache_aligned_empty(state_size(longest, width))
        args = (S, gains, plants, delays, splits, plant_of, first, size, table, setup, out)
        if width == 1:
            _one_by_one(*args)
        else:
            lanes._compiled_with_slp(_LANE_KERNELS[width], args)(*args)
        first += size
