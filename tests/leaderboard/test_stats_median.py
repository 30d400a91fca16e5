"""The Hodges-Lehmann shift's median by a sort gives np.median's bits, NaN and ties included."""

import warnings

import numpy as np

from leaderboard import stats


def test_median_by_sort_is_np_median_to_the_bit():
    rng = np.random.default_rng(5)
    for trial in range(600):
        n, m = (int(v) for v in rng.integers(1, 35, 2))
        shape = (int(rng.integers(1, 4)),) if trial % 2 else ()
        x, y = rng.lognormal(10, 1, shape + (n,)), rng.lognormal(10, 1, shape + (m,))
        if trial % 3 == 0:
            x, y = np.round(x, -4), np.round(y, -4)  # ties
        if trial % 25 == 0:
            x.flat[0] = np.nan
        if trial % 35 == 0:
            y.flat[-1] = np.inf
        d = stats._pairwise(x, y)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            want = np.asarray(np.median(d, axis=-1))
        got = np.asarray(stats._median_last(d))
        assert np.array_equal(np.asarray(stats._median_last(d.copy(), overwrite=True)), got, equal_nan=True)
        assert got.shape == want.shape
        assert np.array_equal(np.isnan(got), np.isnan(want))
        assert np.array_equal(got[~np.isnan(got)].view(np.int64), want[~np.isnan(want)].view(np.int64))


def test_hodges_lehmann_keeps_its_types():
    assert isinstance(stats.hodges_lehmann(np.array([1.0, 2.0]), np.array([0.5])), float)
    assert stats.hodges_lehmann(np.array([1.0, 2.0]), np.array([0.5])) == 1.0
    batch = stats.hodges_lehmann(np.ones((4, 3)), np.zeros((4, 2)))
    assert batch.shape == (4,) and np.all(batch == 1.0)


def test_compare_many_on_threads_is_the_loop_to_the_bit():
    import pandas as pd
    import pytest

    rng = np.random.default_rng(3)
    jobs = [(pd.Series(rng.lognormal(12, 0.3, n)), pd.Series(rng.lognormal(12, 0.3, 12)), paired)
            for n, paired in ((12, True), (7, False), (12, False), (3, True), (12, False))]
    loop = [stats.compare(a, b, paired=p, seed=4) for a, b, p in jobs]
    assert stats.compare_many(jobs, seed=4, threads=3) == loop
    assert stats.compare_many(jobs, seed=4, threads=1) == loop
    assert stats.compare_many([], threads=2) == []
    with pytest.raises(ValueError, match="threads"):
        stats.compare_many(jobs, threads=0)
