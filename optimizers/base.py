"""The optimiser interface: ``ask`` / ``tell`` / ``minimize`` and all the bookkeeping.

An algorithm subclasses :class:`Optimizer` and implements only ``_ask`` (propose the next
batch inside the box) and ``_tell`` (learn from the evaluated batch). Evaluation count,
best point, best-so-far history, the exact budget and input validation live here.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Optimizer", "Result", "as_generator", "as_bounds", "positive_int"]


def as_generator(seed=None) -> np.random.Generator:
    """The one place where seeds become generators: ``None``, an int, a SeedSequence or a Generator."""
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None or isinstance(seed, (int, np.integer, np.random.SeedSequence)):
        if isinstance(seed, (int, np.integer)) and seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed}")
        return np.random.default_rng(seed)
    raise ValueError(f"seed must be None, a non-negative int or a numpy Generator, got {seed!r}")


def as_bounds(bounds) -> tuple[np.ndarray, np.ndarray]:
    """Validate a box given as ``(lower, upper)`` or ``scipy.optimize.Bounds``."""
    if hasattr(bounds, "lb") and hasattr(bounds, "ub"):
        lower, upper = bounds.lb, bounds.ub
    else:
        try:
            lower, upper = bounds
        except (TypeError, ValueError):
            raise ValueError("bounds must be a (lower, upper) pair of arrays or a scipy.optimize.Bounds") from None
    lower = np.atleast_1d(np.asarray(lower, dtype=float))
    upper = np.atleast_1d(np.asarray(upper, dtype=float))
    if lower.ndim != 1 or lower.shape != upper.shape or lower.size == 0:
        raise ValueError(f"bounds must be two 1-D arrays of the same length d >= 1, got shapes {lower.shape} and {upper.shape}")
    if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
        raise ValueError("bounds must be finite: lower and upper may not hold inf or NaN")
    bad = np.nonzero(lower >= upper)[0]
    if bad.size:
        i = bad[0]
        raise ValueError(f"bounds must have lower < upper in every coordinate; coordinate {i} has {lower[i]} >= {upper[i]}")
    return lower, upper


@dataclass
class Result:
    """The outcome of :meth:`Optimizer.minimize`, in the style of ``scipy.optimize.OptimizeResult``.

    Attributes
    ----------
    x : ndarray (d,)
        The best point evaluated.
    fun : float
        Its objective value.
    nfev : int
        Evaluations used (always the budget).
    nit : int
        Batches told (iterations).
    history : ndarray (nfev,)
        Best-so-far objective value after each evaluation.
    message : str
        Why the run stopped.
    success : bool
        Whether the run used its whole budget (as ``scipy.optimize``: the run ended as planned).
    info : dict
        Algorithm-specific facts (for LMPSO: the iterations at which the Levy mutation fired).
    """

    x: np.ndarray
    fun: float
    nfev: int
    nit: int
    history: np.ndarray
    message: str
    success: bool = True
    info: dict = field(default_factory=dict)


class Optimizer:
    """Base class of every optimiser: a minimiser of a batch objective over a box.

    Parameters
    ----------
    bounds : (lower, upper) or scipy.optimize.Bounds
        The box; finite, with lower < upper in every coordinate.
    seed : None, int or numpy.random.Generator
        All randomness comes from this one generator; the same seed gives bit-identical runs.
    popsize : int
        Points per batch (default 20, the paper's population).
    max_iter : int
        Batches in a run driven by ``ask``/``tell`` (default 30, the paper's iterations).
        :meth:`minimize` plans its run from the budget instead (``planned_iter``) and leaves
        ``max_iter`` as given.
    """

    name = "base"
    #: The distributions the algorithm wraps, whose versions shape its results (numpy, which
    #: every optimiser uses, is not listed): the leaderboard's run key covers their versions.
    libraries: tuple[str, ...] = ()
    #: Seconds the algorithm itself spends per evaluation, beside the objective (measured; 0 for
    #: the vectorised swarms): a scheduler's estimate of a run's length reads it.
    overhead_per_evaluation_s: float = 0.0

    def __init__(self, bounds, *, seed=None, popsize: int = 20, max_iter: int = 30) -> None:
        self.lower, self.upper = as_bounds(bounds)
        self.dim = self.lower.size
        self.popsize = positive_int("popsize", popsize)
        self.max_iter = positive_int("max_iter", max_iter)
        #: Batches of the current run: ``max_iter``, or ceil(budget / popsize) inside :meth:`minimize`.
        #: Schedules (IPSO's inertia) and budget-aware references read this.
        self.planned_iter = self.max_iter
        self.rng = as_generator(seed)
        self.width = self.upper - self.lower
        self.nfev = 0
        self.nit = 0
        self.x_best: np.ndarray | None = None
        self.f_best = math.inf
        self._history: list[np.ndarray] = []
        self._pending: np.ndarray | None = None

    def uniform(self, n: int) -> np.ndarray:
        """``n`` points drawn uniformly from the box (shape (n, d))."""
        return self.lower + self.rng.random((n, self.dim)) * self.width

    # -- what an algorithm implements -------------------------------------------------
    def _ask(self) -> np.ndarray:
        """Return the next batch, shape (popsize, d), inside the box."""
        raise NotImplementedError

    def _tell(self, X: np.ndarray, F: np.ndarray) -> None:
        """Learn from the evaluated batch (possibly only its first rows, at the end of a budget)."""
        raise NotImplementedError

    def _info(self) -> dict:
        return {}

    def _finish(self) -> None:
        """Release what the algorithm holds (threads, files) at the end of :meth:`minimize`."""

    # -- the interface ------------------------------------------------------------------
    def ask(self) -> np.ndarray:
        """The next batch of points to evaluate, shape (popsize, d)."""
        if self._pending is not None:
            raise RuntimeError("ask() called twice: tell() the previous batch first")
        X = np.array(self._ask(), dtype=float)
        if X.ndim != 2 or X.shape[1] != self.dim:
            raise RuntimeError(f"{type(self).__name__}._ask returned shape {X.shape}, expected (n, {self.dim})")
        # Guard against round-off at the walls; the algorithms keep their points inside.
        np.clip(X, self.lower, self.upper, out=X)
        self._pending = X
        return X.copy()

    def tell(self, X, F) -> None:
        """Report the objective values ``F`` of the asked batch ``X`` (or of its first rows)."""
        if self._pending is None:
            raise RuntimeError("tell() called without a pending ask()")
        X = np.asarray(X, dtype=float)
        F = np.asarray(F, dtype=float)
        m = X.shape[0] if X.ndim == 2 else -1
        if not (1 <= m <= self._pending.shape[0] and X.shape[1] == self.dim and (X == self._pending[:m]).all()):
            raise ValueError("X must be the batch returned by ask(), or its first rows")
        if F.shape != (m,):
            raise ValueError(f"the objective must return one value per point, shape ({m},), got shape {F.shape}")
        if np.isnan(F.sum()) and np.isnan(F).any():
            warnings.warn("the objective returned NaN; it counts as +inf", RuntimeWarning, stacklevel=2)
            F = np.where(np.isnan(F), np.inf, F)
        self._pending = None
        best = int(np.argmin(F))
        if F[best] < self.f_best or self.x_best is None:
            self.f_best = float(F[best])
            self.x_best = X[best].copy()
        self._history.append(np.minimum.accumulate(np.minimum(F, self._history[-1][-1] if self._history else np.inf)))
        self.nfev += m
        self.nit += 1
        self._tell(X, F)

    def stop(self) -> str | None:
        """Why the run should stop, or None while it should go on."""
        if self.nit >= self.planned_iter:
            return f"max_iter reached ({self.planned_iter} batches, {self.nfev} evaluations)"
        return None

    @property
    def history(self) -> np.ndarray:
        """Best-so-far objective value after each evaluation."""
        return np.concatenate(self._history) if self._history else np.empty(0)

    def minimize(self, f: Callable[[np.ndarray], np.ndarray], budget: int | None = None) -> Result:
        """Minimise ``f`` (a batch objective: (n, d) -> (n,)) with exactly ``budget`` evaluations.

        ``budget`` defaults to ``popsize * max_iter``; it must cover at least one batch. The
        last batch is truncated if the budget is not a multiple of the population.
        """
        if budget is None:
            budget = self.popsize * self.max_iter
        budget = positive_int("budget", budget)
        if budget < self.popsize:
            raise ValueError(f"budget must be at least one batch (popsize = {self.popsize}), got {budget}")
        if self.nfev:
            raise RuntimeError("minimize() must start from a fresh optimiser")
        self.planned_iter = math.ceil(budget / self.popsize)
        try:
            while self.nfev < budget:
                X = self.ask()[: budget - self.nfev]
                self.tell(X, f(X))
        finally:
            # also when f raises: an algorithm's worker thread or file must not outlive the run
            self._finish()
        return Result(
            x=self.x_best.copy(),
            fun=self.f_best,
            nfev=self.nfev,
            nit=self.nit,
            history=self.history,
            message=f"budget exhausted ({budget} evaluations)",
            success=True,
            info=self._info(),
        )


def positive_int(name: str, value) -> int:
    """``value`` as an int, or a ValueError naming ``name`` unless it is an integer >= 1."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)
