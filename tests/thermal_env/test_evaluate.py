"""evaluate, evaluate_batch and simulate: agreement, properties, pinned numbers and bad input."""

import json
from pathlib import Path

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from thermal_env import DEFAULT_GAINS, GAIN_NAMES, MODES, GainSet, evaluate, evaluate_batch, lanes, physical_floor, simulate
from thermal_env.gains import GAIN_MAX

LOWER, UPPER = GainSet.bounds()


def gain_sets_in_box():
    return st.tuples(*[st.floats(float(lo), float(hi)) for lo, hi in zip(LOWER, UPPER, strict=True)]).map(np.array)


@settings(max_examples=40, deadline=None)
@given(gains=gain_sets_in_box(), mode=st.sampled_from(MODES))
def test_evaluate_and_batch_agree(gains, mode):
    single = evaluate(gains, mode)
    batch = evaluate_batch(np.stack([DEFAULT_GAINS.to_array(), gains]), mode)
    for name, value in single.items():
        assert_same(batch[name][1], value)


def assert_same(a, b):
    assert a == b or (np.isnan(a) and np.isnan(b)), (a, b)


def test_batch_groups_cover_every_episode_once():
    for n in range(1, 70):
        groups = lanes.split_batch(n)
        assert sum(count for _, count in groups) == n
        assert all(0 < count <= width and width in (1, *lanes.LANE_WIDTHS) for width, count in groups)
        assert sum(width == 1 for width, _ in groups) <= 1
    assert lanes.split_batch(20) == [(16, 16), (4, 4)]  # the paper's swarm of 20


def test_batch_kernel_agrees_with_one_episode_at_a_time():
    # Batch sizes that reach every lane width, part-filled groups and the single-episode path;
    # evaluate() runs each row alone through kernel.advance, the entry point that the env steps.
    rng = np.random.default_rng(7)
    pool = np.vstack([rng.uniform(LOWER, UPPER, (33, 8)), DEFAULT_GAINS.to_array(), np.zeros(8), UPPER,
                      rng.uniform(0.0, GAIN_MAX, 8)])
    single = {mode: [evaluate(g, mode) for g in pool] for mode in MODES}
    widths = set()
    for n in (3, 12, 25, 37):
        widths.update(width for width, _ in lanes.split_batch(n))
        for mode in MODES:
            batch = evaluate_batch(pool[:n], mode)
            for row in range(n):
                for name, value in single[mode][row].items():
                    assert_same(batch[name][row], value)
    assert widths == {1, *lanes.LANE_WIDTHS}


@settings(max_examples=15, deadline=None)
@given(gains=arrays(np.float64, st.tuples(st.integers(2, 20), st.just(8)), elements=st.floats(0.0, GAIN_MAX)),
       mode=st.sampled_from(MODES))
def test_batch_kernel_agrees_for_any_accepted_gains(gains, mode):
    batch = evaluate_batch(gains, mode)
    for row, g in enumerate(gains):
        for name, value in evaluate(g, mode).items():
            assert_same(batch[name][row], value)


def test_batch_kernel_leaves_numba_config_as_it_was_and_compiles_once():
    before = numba.config.SLP_VECTORIZE
    for mode in MODES:
        evaluate_batch(np.tile(DEFAULT_GAINS.to_array(), (28, 1)), mode)  # groups of 16, 8 and 4
    assert numba.config.SLP_VECTORIZE == before
    # one specialisation per width: a second one would have been compiled without the SLP vectoriser
    assert [len(k.signatures) for k in lanes._LANE_KERNELS.values()] == [1, 1, 1]


@settings(max_examples=40, deadline=None)
@given(gains=arrays(np.float64, 8, elements=st.floats(0.0, GAIN_MAX)))
def test_cost_is_finite_for_every_accepted_gain_set(gains):
    for mode in MODES:
        assert np.isfinite(evaluate(gains, mode)["cost"])


def test_simulate_agrees_with_evaluate():
    for mode in MODES:
        assert simulate(DEFAULT_GAINS, mode).metrics == evaluate(DEFAULT_GAINS, mode)


def test_accepts_gainset_mapping_and_array():
    as_array = evaluate(DEFAULT_GAINS.to_array())
    assert evaluate(DEFAULT_GAINS) == as_array
    assert evaluate(DEFAULT_GAINS.as_dict()) == as_array
    assert evaluate(list(DEFAULT_GAINS.to_array())) == as_array


def test_gainset_round_trip_and_bounds():
    g = GainSet.from_array(np.arange(8) * 0.01)
    np.testing.assert_array_equal(GainSet.from_array(g.to_array()).to_array(), g.to_array())
    lower, upper = GainSet.bounds()
    assert lower.shape == upper.shape == (8,)
    np.testing.assert_array_equal(upper, [5, 0.1, 50, 0.3, 10, 5, 0.1, 50])


def test_fuzzy_scalings_change_the_response():
    plain = GainSet(DEFAULT_GAINS.kp0, DEFAULT_GAINS.ki0, DEFAULT_GAINS.kd0)
    assert evaluate(plain)["cost"] != evaluate(DEFAULT_GAINS)["cost"]


@pytest.mark.parametrize(
    "bad, message",
    [
        ([np.nan, 0, 0, 0, 0, 0, 0, 0], "kp0 must be a finite number"),
        ([0, np.inf, 0, 0, 0, 0, 0, 0], "ki0 must be a finite number"),
        ([0, 0, -1, 0, 0, 0, 0, 0], r"kd0 must be a finite number in \[0, 1e\+06\]"),
        ([0, 0, 0, 0, 0, 0, 0, 2e6], "kud must be"),
        ([1, 2, 3], r"shape \(8,\)"),
        ({"kp0": 1, "ki0": 0, "kd0": 0, "kx": 1}, "unknown keys"),
        ("fast", "gains must be"),
    ],
)
def test_bad_gains_are_rejected_with_the_parameter_named(bad, message):
    with pytest.raises(ValueError, match=message):
        evaluate(bad)


def test_bad_batch_names_the_row():
    gains = np.tile(DEFAULT_GAINS.to_array(), (3, 1))
    gains[2, 4] = -1.0
    with pytest.raises(ValueError, match=r"kec \(row 2\)"):
        evaluate_batch(gains)
    with pytest.raises(ValueError, match=r"shape \(n, 8\)"):
        evaluate_batch(np.zeros((2, 7)))


def test_unknown_mode_is_rejected():
    with pytest.raises(ValueError, match="mode must be one of"):
        evaluate(DEFAULT_GAINS, "cold")
    with pytest.raises(ValueError, match="mode must be one of"):
        evaluate_batch([DEFAULT_GAINS.to_array()], 3)


PINNED = json.loads((Path(__file__).parents[1] / "data" / "pinned_metrics.json").read_text())


@pytest.mark.parametrize("mode", MODES)
def test_the_four_modes_give_the_pinned_numbers_to_the_last_bit(mode):
    # tests/data/pinned_metrics.json was written by thermal-fopdt-bench 0.1 before the scenarios
    # and the one-loop kernel: any change of a bit in a mode's numbers is a new benchmark version.
    for name, gains in PINNED["gains"].items():
        got = evaluate(gains, mode)
        assert {k: float(v).hex() for k, v in got.items()} == PINNED["metrics"][mode][name]
        batch = evaluate_batch([gains] * 5, mode)  # a 4-lane group and a single episode
        assert {k: [float(v).hex() for v in values] for k, values in batch.items()} == {
            k: [v] * 5 for k, v in PINNED["metrics"][mode][name].items()}
    assert {k: float(v).hex() for k, v in physical_floor(mode).items()} == PINNED["floors"][mode]


def test_gainset_validates_its_fields():
    with pytest.raises(ValueError, match="ke must be"):
        GainSet(1, 0, 0, ke=-0.1)
    assert GAIN_NAMES == ("kp0", "ki0", "kd0", "ke", "kec", "kup", "kui", "kud")


@pytest.mark.parametrize("mode", MODES)
def test_any_number_of_workers_gives_the_same_bits(mode):
    rng = np.random.default_rng(7)
    X = GainSet.bounds()[0] + rng.random((203, 8)) * (GainSet.bounds()[1] - GainSet.bounds()[0])
    for n in (1, 5, 20, 33, 203):
        one = evaluate_batch(X[:n], mode, workers=1)
        for workers in (2, 3, 7):
            many = evaluate_batch(X[:n], mode, workers=workers)
            for name, values in one.items():
                assert values.tobytes() == many[name].tobytes(), (n, workers, name)


def test_workers_split_rows_into_consecutive_ranges_of_about_equal_cost():
    for n in (1, 4, 20, 32, 64, 600, 613, 10_000):
        for workers in (1, 2, 3, 8):
            ranges = lanes.split_workers(n, workers)
            assert len(ranges) <= workers
            assert [first for first, _ in ranges] == list(np.cumsum([0] + [c for _, c in ranges])[:-1])
            assert sum(count for _, count in ranges) == n
    assert lanes.split_workers(600, 2) == [(0, 304), (304, 296)]


@pytest.mark.parametrize("workers", [0, -1, 1.5, "two", True])
def test_bad_workers_are_rejected(workers):
    with pytest.raises(ValueError, match="workers must be an integer >= 1"):
        evaluate_batch(DEFAULT_GAINS.to_array(), workers=workers)


def test_default_workers(monkeypatch):
    monkeypatch.delenv("THERMAL_ENV_WORKERS", raising=False)
    assert lanes.default_workers(lanes.PARALLEL_MIN_EPISODES - 1) == 1
    assert lanes.default_workers(lanes.PARALLEL_MIN_EPISODES) == lanes.available_cores()
    monkeypatch.setenv("THERMAL_ENV_WORKERS", "3")
    assert lanes.default_workers(10_000) == 3
    monkeypatch.setenv("THERMAL_ENV_WORKERS", "0")
    with pytest.raises(ValueError, match="THERMAL_ENV_WORKERS must be an integer >= 1, got '0'"):
        evaluate_batch(np.tile(DEFAULT_GAINS.to_array(), (40, 1)))
