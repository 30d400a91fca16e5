"""LMPSO: elite pool, stagnation detection, Levy mutation."""

import numpy as np
import pytest

from optimizers.lmpso import LMPSO, reflect

from ..functions import BOX_8D, flat, sphere


def test_elite_pool_is_ten_percent_at_least_one():
    assert LMPSO(BOX_8D, popsize=20).elite_size == 2
    assert LMPSO(BOX_8D, popsize=5).elite_size == 1
    opt = LMPSO(BOX_8D, seed=0)
    X = opt.ask()
    F = sphere(X)
    opt.tell(X, F)
    np.testing.assert_array_equal(opt.elite_pool(), X[np.argsort(F)[:2]])


def test_stagnation_triggers_the_levy_mutation():
    # On a flat function the best never improves. Batch 1 sets the best; batches 2-4 are
    # three flat ones, so the move after batch 4 is a mutation; the mutated batch 5 is the
    # first of the next three flat batches, and so on: a mutation after every third batch.
    result = LMPSO(BOX_8D, seed=0, stagnation_iters=3).minimize(flat, 600)
    assert result.info["levy_triggers"] == [4, 7, 10, 13, 16, 19, 22, 25, 28]


def test_no_trigger_while_improving():
    calls = iter(range(10**6))
    result = LMPSO(BOX_8D, seed=0).minimize(lambda X: -np.array([next(calls) for _ in X], dtype=float), 600)
    assert result.info["levy_triggers"] == []


def test_mutation_keeps_the_best_and_stays_in_the_box():
    opt = LMPSO(BOX_8D, seed=0, stagnation_iters=1)
    X = opt.ask()
    opt.tell(X, sphere(X))
    X2 = opt.ask()
    opt.tell(X2, sphere(X2) + 1e9)  # no improvement: stagnation
    holder = int(np.argmin(opt.p_f))
    before = opt.x.copy()
    X3 = opt.ask()
    assert opt.levy_triggers == [2]
    assert np.all((X3 >= -5) & (X3 <= 5))
    unmoved = np.all(X3 == before, axis=1)
    assert unmoved[holder] and unmoved.sum() == 1


def test_reflect_folds_any_step_into_the_box():
    lower, upper = np.zeros(3), np.ones(3)
    x = np.array([[1.25, -0.25, 7.6]])
    np.testing.assert_allclose(reflect(x, lower, upper), [[0.75, 0.25, 0.4]])
    big = np.random.default_rng(0).standard_cauchy((1000, 3)) * 1e6
    y = reflect(big, lower, upper)
    assert np.all((y >= 0) & (y <= 1))


@pytest.mark.parametrize("kwargs, message", [({"beta": 0}, "beta"), ({"alpha": -1}, "alpha"),
                                             ({"elite_fraction": 0}, "elite_fraction"), ({"stagnation_iters": 0}, "stagnation")])
def test_bad_options(kwargs, message):
    with pytest.raises(ValueError, match=message):
        LMPSO(BOX_8D, **kwargs)
