"""The reference optimisers: random, CMA-ES, DE and the optional extras."""

import numpy as np
import pytest

import optimizers

from ..functions import BOX_8D, flat, sphere


def test_random_search_is_uniform():
    opt = optimizers.get("random")(BOX_8D, seed=0, max_iter=100)
    X = np.concatenate([opt.ask() for _ in range(1) if True])
    opt.tell(X, sphere(X))
    samples = np.concatenate([X] + [_step(opt) for _ in range(99)])
    assert abs(samples.mean()) < 0.1
    assert samples.std() == pytest.approx(10 / np.sqrt(12), rel=0.05)


def _step(opt):
    X = opt.ask()
    opt.tell(X, sphere(X))
    return X


def test_de_generation_is_one_batch_and_restarts_on_convergence():
    opt = optimizers.get("de")(BOX_8D, seed=0)
    result = opt.minimize(flat, 600)  # DE converges at once on a flat function, then restarts
    assert result.nfev == 600
    assert result.info["restarts"] >= 1
    assert not opt._thread.is_alive()


def test_cmaes_uses_population_20_in_the_scaled_box():
    opt = optimizers.get("cmaes")(BOX_8D, seed=0)
    X = opt.ask()
    assert X.shape == (20, 8)
    assert opt._es.popsize == 20


@pytest.mark.parametrize("name, module", [("ngopt", "nevergrad"), ("pyswarms", "pyswarms")])
def test_extras_register_only_when_installed(name, module, monkeypatch):
    import importlib.util

    from optimizers import registry

    present = importlib.util.find_spec(module) is not None
    assert (name in optimizers.available()) == present
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda m, *a: None if m == module else real(m, *a))
    registry._installed.cache_clear()  # looked up once per process
    try:
        assert name not in registry.available()
    finally:
        monkeypatch.undo()
        registry._installed.cache_clear()
    assert (name in registry.available()) == present


def test_pyswarms_leaves_logging_and_the_working_directory_alone(tmp_path, monkeypatch):
    import importlib.util
    import logging

    if importlib.util.find_spec("pyswarms") is None:  # importing it here would configure logging itself
        pytest.skip("pyswarms is not installed")

    monkeypatch.chdir(tmp_path)
    handlers = list(logging.getLogger().handlers)
    optimizers.get("pyswarms")(BOX_8D, seed=0).minimize(sphere, 100)
    assert logging.getLogger().handlers == handlers
    assert not (tmp_path / "report.log").exists()


def _best(name, seed, budget=100):
    return optimizers.get(name)(BOX_8D, seed=seed).minimize(sphere, budget).fun


def test_global_random_optimisers_give_their_sequential_results_on_threads():
    # pycma and pyswarms draw from np.random's one global state: without GLOBAL_RANDOM_LOCK,
    # runs on two threads (a Dask worker's) draw from each other's state.
    from concurrent.futures import ThreadPoolExecutor

    jobs = [(name, seed) for name in ("cmaes", "pyswarms") if name in optimizers.available() for seed in range(4)]
    sequential = [_best(*job) for job in jobs]
    with ThreadPoolExecutor(4) as pool:
        threaded = list(pool.map(lambda job: _best(*job), jobs))
    assert threaded == sequential




@pytest.mark.slow  # NGOpt's own overhead, as the other NGOpt runs
def test_ngopt_reusing_cmas_strategy_gives_nevergrads_own_run_bit_for_bit(monkeypatch):
    pytest.importorskip("nevergrad")
    from nevergrad.optimization import optimizerlib

    from optimizers import references

    def run():
        result = optimizers.get("ngopt")(BOX_8D, seed=3).minimize(lambda X: ((X - 0.3) ** 2).sum(axis=1), 2400)
        return result.x.tobytes(), result.history.tobytes(), result.fun

    references._reuse_cma_strategy()
    patched = optimizerlib._CMA.__dict__["es"]
    if not getattr(patched.fget, "_reuses_strategy", False):
        pytest.skip("another nevergrad release: its own property is kept")
    reads = []

    def counted(self):
        reads.append(self._es is None)
        return patched.fget(self)

    counted._reuses_strategy = True
    monkeypatch.setattr(optimizerlib._CMA, "es", property(counted))
    ours = run()
    assert len(reads) > 2400 and reads.count(True) >= 1  # every tell reads it; the first read creates it
    monkeypatch.setattr(optimizerlib._CMA, "es", patched.fget._nevergrad_es)  # nevergrad's own property
    monkeypatch.setattr(references, "_NEVERGRAD_CMA_CHECKED", "none")  # and no patch on the way
    assert run() == ours
