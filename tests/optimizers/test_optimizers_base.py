"""The interface every optimiser shares: budget, determinism, box, validation, registry."""

import warnings
from importlib.metadata import EntryPoint

import numpy as np
import pytest
from scipy.optimize import Bounds

import optimizers
from optimizers import registry

from ..functions import BOX_8D, rosenbrock, sphere
from .params import every_optimiser

NAMES = optimizers.available()


@pytest.mark.parametrize("name", every_optimiser(NAMES))
@pytest.mark.parametrize("budget", [600, 613, 1000])
def test_budget_is_exact(name, budget):
    result = optimizers.get(name)(BOX_8D, seed=0).minimize(sphere, budget)
    assert result.nfev == budget
    assert result.history.shape == (budget,)
    assert result.fun == result.history[-1] == pytest.approx(sphere(result.x[None])[0])
    assert np.all(np.diff(result.history) <= 0)


@pytest.mark.parametrize("name", every_optimiser(NAMES))
def test_same_seed_gives_identical_runs_and_leaves_global_state_alone(name):
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    a = optimizers.get(name)(BOX_8D, seed=7).minimize(rosenbrock, 600)
    b = optimizers.get(name)(BOX_8D, seed=np.random.default_rng(7)).minimize(rosenbrock, 600)
    np.testing.assert_array_equal(a.history, b.history)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(np.random.get_state()[1], before)
    c = optimizers.get(name)(BOX_8D, seed=8).minimize(rosenbrock, 600)
    assert not np.array_equal(a.history, c.history)


@pytest.mark.parametrize("name", every_optimiser(NAMES))
def test_every_point_stays_in_the_box(name):
    lower, upper = np.zeros(8), np.array([5, 0.1, 50, 0.3, 10, 5, 0.1, 50.0])
    asked = []

    def f(X):
        asked.append(X.copy())
        return rosenbrock(X / upper * 4 - 2)

    optimizers.get(name)((lower, upper), seed=1).minimize(f, 600)
    X = np.concatenate(asked)
    assert np.all(X >= lower) and np.all(X <= upper)


@pytest.mark.parametrize("name", every_optimiser(NAMES))
def test_minimize_equals_hand_driven_ask_tell(name):
    auto = optimizers.get(name)(BOX_8D, seed=3).minimize(rosenbrock, 600)
    opt = optimizers.get(name)(BOX_8D, seed=3, max_iter=30)
    while opt.stop() is None:
        X = opt.ask()
        opt.tell(X, rosenbrock(X))
    if hasattr(opt, "close"):
        opt.close()
    np.testing.assert_array_equal(opt.history, auto.history)
    np.testing.assert_array_equal(opt.x_best, auto.x)


@pytest.mark.parametrize("name", [n for n in NAMES if n != "ngopt"])
def test_a_single_batch_budget(name):
    # nevergrad's NGOpt picks a metamodel below ~600 evaluations that fails with numpy >= 2.4
    assert optimizers.get(name)(BOX_8D, seed=0).minimize(sphere, 20).nfev == 20


def test_scipy_bounds_are_accepted():
    result = optimizers.get("pso")(Bounds(BOX_8D[0], BOX_8D[1]), seed=0).minimize(sphere, 100)
    assert result.x.shape == (8,)


@pytest.mark.parametrize(
    "bounds, message",
    [
        ((np.ones(3), np.zeros(3)), "lower < upper"),
        ((np.zeros(3), np.array([1.0, np.inf, 1.0])), "finite"),
        ((np.zeros(3), np.ones(4)), "same length"),
        (5, "bounds must be"),
    ],
)
def test_bad_bounds(bounds, message):
    with pytest.raises(ValueError, match=message):
        optimizers.get("pso")(bounds)


def test_bad_budget_popsize_and_seed():
    with pytest.raises(ValueError, match=r"budget must be at least one batch \(popsize = 20\)"):
        optimizers.get("pso")(BOX_8D).minimize(sphere, 19)
    with pytest.raises(ValueError, match="popsize must be an integer >= 1"):
        optimizers.get("ipso")(BOX_8D, popsize=0)
    with pytest.raises(ValueError, match="seed must be"):
        optimizers.get("lmpso")(BOX_8D, seed="x")


def test_nan_counts_as_inf_with_a_warning():
    def f(X):
        F = sphere(X)
        F[::2] = np.nan
        return F

    with pytest.warns(RuntimeWarning, match="NaN"):
        result = optimizers.get("pso")(BOX_8D, seed=0).minimize(f, 100)
    assert np.isfinite(result.fun)


def test_wrong_shape_is_an_error():
    with pytest.raises(ValueError, match=r"one value per point, shape \(20,\)"):
        optimizers.get("pso")(BOX_8D, seed=0).minimize(lambda X: sphere(X)[:, None], 100)


def test_tell_checks_the_protocol():
    opt = optimizers.get("random")(BOX_8D, seed=0)
    with pytest.raises(RuntimeError, match="without a pending ask"):
        opt.tell(np.zeros((20, 8)), np.zeros(20))
    X = opt.ask()
    with pytest.raises(RuntimeError, match="tell\\(\\) the previous batch"):
        opt.ask()
    with pytest.raises(ValueError, match="batch returned by ask"):
        opt.tell(X + 1, np.zeros(20))


def test_unknown_name_lists_the_choices():
    with pytest.raises(ValueError, match="unknown optimiser 'sa'; available"):
        optimizers.get("sa")


def test_builtins_are_registered():
    for name in ("pso", "ipso", "lmpso", "random", "cmaes", "de"):
        assert name in NAMES


def test_entry_point_plugin(monkeypatch):
    ep = EntryPoint(name="centre_then_random", value="tests.plugin_example:CentreThenRandom",
                    group=registry.ENTRY_POINT_GROUP)
    monkeypatch.setattr(registry, "_entry_points", lambda: [ep])
    assert "centre_then_random" in optimizers.available()
    cls = optimizers.get("centre_then_random")
    result = cls(BOX_8D, seed=0).minimize(sphere, 40)
    assert result.fun == 0.0  # the centre is the sphere's optimum


def test_entry_point_that_is_not_an_optimizer(monkeypatch):
    ep = EntryPoint(name="bogus", value="tests.functions:sphere", group=registry.ENTRY_POINT_GROUP)
    monkeypatch.setattr(registry, "_entry_points", lambda: [ep])
    with pytest.raises(ValueError, match="not a subclass of optimizers.Optimizer"):
        optimizers.get("bogus")


def test_register_in_process():
    from ..plugin_example import CentreThenRandom

    optimizers.register("centre", CentreThenRandom)
    try:
        assert optimizers.get("centre") is CentreThenRandom
    finally:
        registry._REGISTERED.clear()
    with pytest.raises(ValueError, match="subclass"):
        optimizers.register("f", sphere)


def test_optimizers_do_not_import_the_benchmark():
    import subprocess
    import sys

    code = "import sys, optimizers; optimizers.get('lmpso'); print('thermal_env' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_no_warnings_on_a_normal_run():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in NAMES:
            optimizers.get(name)(BOX_8D, seed=0).minimize(sphere, 600)


@pytest.mark.parametrize("name", every_optimiser(NAMES))
def test_minimize_leaves_max_iter_alone_and_reports_success(name):
    opt = optimizers.get(name)(BOX_8D, seed=0, max_iter=7)
    result = opt.minimize(sphere, 600)  # ngopt needs 600 here (docs/optimizers.md)
    assert opt.max_iter == 7 and opt.planned_iter == 30
    assert result.success and result.nfev == 600


@pytest.mark.parametrize("name", ["de", "pyswarms"])
def test_an_objective_that_raises_leaves_no_worker_thread(name):
    import threading

    if name == "pyswarms":
        pytest.importorskip("pyswarms")
    before = threading.active_count()
    calls = []

    def failing(X):
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("the plant is on fire")
        return sphere(X)

    with pytest.raises(RuntimeError, match="on fire"):
        optimizers.get(name)(BOX_8D, seed=0).minimize(failing, 600)
    assert threading.active_count() == before
