"""Reference optimisers a user would pick instead of a PSO variant.

* ``random``: uniform random search, ``popsize`` points per batch.
* ``cmaes``: pycma's CMA-ES (N. Hansen, "The CMA evolution strategy: a tutorial",
  arXiv:1604.00772), in the box scaled to [0, 1]^d, x0 = centre, sigma0 = 0.3, population 20,
  pycma's ``BoundTransform`` for the box. pycma's own termination criteria are ignored:
  the budget decides.
* ``de``: scipy's ``differential_evolution`` (Storn & Price 1997; scipy's defaults:
  ``best1bin``, mutation dithered in [0.5, 1), recombination 0.7), population 20 drawn
  uniformly from our generator, ``vectorized=True`` and ``updating="deferred"`` so that a
  generation is one batch, no polishing, tolerance 0; restarted if it converges early.
* ``ngopt`` (extra, if nevergrad is installed): nevergrad's NGOpt algorithm selector with
  ``num_workers = popsize``. Known issue: with nevergrad 1.0.12 and numpy >= 2.4, the metamodel
  algorithms that NGOpt selects for budgets below about 600 in 8-D fail inside nevergrad
  (``float()`` of a 1-element array); at the benchmark's budget of 600 it selects NGOpt16, which works.
* ``pyswarms`` (extra, if pyswarms is installed): pyswarms' ``GlobalBestPSO`` with the same
  constriction coefficients as our ``pso_constriction`` (w = 0.7298, c1 = c2 = 1.49618), its default
  periodic bound handling and no velocity clamp: an independent implementation to check ours.
"""

from __future__ import annotations

import os
import threading
import warnings
from pathlib import Path

import numpy as np

from .base import Optimizer
from .isolation import CallbackDriven, PrivateGlobalRandom

# pycma's BoundTransform reports, as a UserWarning, every repair of a point far outside [0, 1];
# it repairs them as it should, and the notices flooded long runs' logs.
warnings.filterwarnings("ignore", message="elements of z2", category=UserWarning, module="cma")


class RandomSearch(Optimizer):
    """Uniform random search over the box."""

    name = "random"

    def _ask(self) -> np.ndarray:
        return self.uniform(self.popsize)

    def _tell(self, X: np.ndarray, F: np.ndarray) -> None:
        pass


class CMAES(Optimizer):
    """pycma's CMA-ES on the box scaled to [0, 1]^d (sigma0 = 0.3 of the range).

    ``restarts="ipop"`` gives IPOP-CMA-ES (A. Auger and N. Hansen, "A restart CMA evolution
    strategy with increasing population size", CEC 2005): when pycma's own termination criteria
    fire, the strategy restarts from a uniform random point with twice the population. Without
    it (the default) pycma's criteria are ignored and one strategy runs until the budget ends.
    """

    name = "cmaes"
    libraries = ("cma",)
    overhead_per_evaluation_s = 1e-4  # measured on a trivial objective

    def __init__(self, bounds, *, seed=None, popsize: int = 20, max_iter: int = 30, sigma0: float = 0.3,
                 restarts: str | None = None) -> None:
        super().__init__(bounds, seed=seed, popsize=popsize, max_iter=max_iter)
        if not (0.0 < sigma0 < 1.0):
            raise ValueError(f"sigma0 must be in (0, 1) (a fraction of the range), got {sigma0!r}")
        if restarts not in (None, "ipop"):
            raise ValueError(f"restarts must be None or 'ipop', got {restarts!r}")
        self.sigma0, self.restarts = sigma0, restarts
        cma_seed = int(self.rng.integers(1, 2**31))
        self._random = PrivateGlobalRandom(cma_seed)
        self._population = self.popsize
        self._n_restarts = 0
        self._es = self._strategy(np.full(self.dim, 0.5), cma_seed)
        self._z: list[np.ndarray] = []

    def _strategy(self, x0: np.ndarray, cma_seed: int):
        import cma

        options = {"popsize": self._population, "bounds": [0.0, 1.0], "seed": cma_seed, "verbose": -9, "verb_log": 0}
        if self.restarts:
            # pycma's absolute tolerances (1e-11) never fire on costs of 1e5: stop on relative ones.
            options.update({"tolfunrel": 1e-9, "tolx": 1e-9})
        with self._random:
            return cma.CMAEvolutionStrategy(x0, self.sigma0, options)

    def _ask(self) -> np.ndarray:
        if self.restarts and self._es.stop():
            self._population *= 2
            self._n_restarts += 1
            self._es = self._strategy(self.rng.random(self.dim), int(self.rng.integers(1, 2**31)))
        with self._random:
            self._z = self._es.ask()
        return self.lower + np.clip(np.array(self._z), 0.0, 1.0) * self.width

    def _tell(self, X: np.ndarray, F: np.ndarray) -> None:
        if F.size < len(self._z):
            return  # a truncated final batch: the run ends here
        finite = np.where(np.isfinite(F), F, np.finfo(float).max)
        with self._random:
            self._es.tell(self._z, finite.tolist())

    def _info(self) -> dict:
        return {"restarts": self._n_restarts, "final_popsize": self._population} if self.restarts else {}


class DifferentialEvolution(CallbackDriven):
    """scipy's ``differential_evolution``, one generation per batch."""

    name = "de"
    libraries = ("scipy",)
    overhead_per_evaluation_s = 2e-5  # measured on a trivial objective

    def _run(self, objective) -> None:
        from scipy.optimize import differential_evolution

        init = self.uniform(self.popsize)
        differential_evolution(
            lambda x: objective(x.T),
            list(zip(self.lower, self.upper, strict=True)),
            init=init,
            popsize=self.popsize,
            maxiter=10**9,
            tol=0.0,
            polish=False,
            vectorized=True,
            updating="deferred",
            rng=self.rng,
        )


class PySwarmsGlobalBest(CallbackDriven):
    """pyswarms' ``GlobalBestPSO`` (w = 0.7298, c1 = c2 = 1.49618)."""

    name = "pyswarms"
    libraries = ("pyswarms",)
    overhead_per_evaluation_s = 6e-5  # measured on a trivial objective

    def _run(self, objective) -> None:
        init = self.uniform(self.popsize)
        # Every pyswarms Reporter (some built at import, others with the swarm) applies a logging
        # config that adds a file handler (./report.log) and an INFO stream handler to the root
        # logger. LOG_CFG points them at an empty config instead, while they are being built.
        previous = os.environ.get("LOG_CFG")
        os.environ["LOG_CFG"] = str(Path(__file__).with_name("pyswarms_logging.yaml"))
        try:
            from pyswarms.single import GlobalBestPSO

            swarm = GlobalBestPSO(self.popsize, self.dim, {"c1": 1.49618, "c2": 1.49618, "w": 0.7298},
                                  bounds=(self.lower, self.upper), init_pos=init)
        finally:
            if previous is None:
                del os.environ["LOG_CFG"]
            else:
                os.environ["LOG_CFG"] = previous
        swarm.optimize(lambda x: objective(np.clip(x, self.lower, self.upper)), iters=10**9, verbose=False)


#: The nevergrad release whose ``_CMA.es`` :func:`_reuse_cma_strategy` was checked against.
_NEVERGRAD_CMA_CHECKED = "1.0.12"
_CMA_PATCH_LOCK = threading.Lock()


def _reuse_cma_strategy() -> None:
    """Let nevergrad's CMA return its existing strategy without rebuilding a bound check first.

    In nevergrad 1.0.12 the property ``_CMA.es`` builds a ``Normalizer`` of the parametrization
    (two copies of it and a round trip of test data, about 0.5 ms) on every read, only to pick
    the initial step size of a strategy it may have to create; then it returns the existing one
    unless that one has stopped. At 6 000 evaluations NGOpt runs a portfolio of seven CMAs,
    every tell goes to all of them, and the property is read 37 500 times: 60 % of the run.

    The replacement returns the existing strategy when nevergrad's own would (it exists, the
    problem is not 1-D, and it is fcmaes or pycma's ``stop()`` is empty) and hands every other
    read, creation and restart, to nevergrad's property. ``Normalizer`` draws no random number
    and changes nothing; pycma checks ``stop()`` once per iteration, so the second read of it on
    a restart returns the same answer. The asks and results are the same to the bit
    (``tests/test_references.py``). Any other nevergrad release keeps its own property.
    """
    import nevergrad
    from nevergrad.optimization import optimizerlib

    if nevergrad.__version__ != _NEVERGRAD_CMA_CHECKED:
        return
    with _CMA_PATCH_LOCK:
        original = optimizerlib._CMA.__dict__.get("es")
        if not isinstance(original, property) or getattr(original.fget, "_reuses_strategy", False):
            return

        def es(self):
            strategy = self._es
            if strategy is not None and self.dimension != 1 and (self._config.fcmaes or not strategy.stop()):
                return strategy
            return original.fget(self)

        es._reuses_strategy = True
        es._nevergrad_es = original
        optimizerlib._CMA.es = property(es, doc=original.__doc__)


class NGOpt(Optimizer):
    """nevergrad's NGOpt, ``popsize`` candidates per batch."""

    name = "ngopt"
    libraries = ("nevergrad",)
    overhead_per_evaluation_s = 1.2e-3  # measured on a trivial objective

    def __init__(self, bounds, *, seed=None, popsize: int = 20, max_iter: int = 30) -> None:
        super().__init__(bounds, seed=seed, popsize=popsize, max_iter=max_iter)
        self._random = PrivateGlobalRandom(int(self.rng.integers(2**32)))
        self._opt = None
        self._candidates: list = []

    def _ask(self) -> np.ndarray:
        import nevergrad as ng

        with self._random:
            if self._opt is None:  # built here: the budget is known once minimize() has planned the run
                _reuse_cma_strategy()
                param = ng.p.Array(shape=(self.dim,), lower=self.lower, upper=self.upper)
                param.random_state = np.random.RandomState(int(self.rng.integers(2**32)))
                self._opt = ng.optimizers.NGOpt(parametrization=param, budget=self.popsize * self.planned_iter,
                                                num_workers=self.popsize)
            self._candidates = [self._opt.ask() for _ in range(self.popsize)]
        return np.array([c.value for c in self._candidates])

    def _tell(self, X: np.ndarray, F: np.ndarray) -> None:
        finite = np.where(np.isfinite(F), F, np.finfo(float).max)
        with self._random:
            for candidate, value in zip(self._candidates, finite, strict=False):
                self._opt.tell(candidate, float(value))
