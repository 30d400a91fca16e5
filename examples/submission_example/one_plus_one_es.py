"""A (1+1)-ES with the 1/5th success rule and restarts, on the ask/tell interface of
``optimizers.Optimizer``: the worked example of ``docs/submissions.md``.

One parent, one Gaussian offspring per evaluation; the offspring replaces the parent when it is
no worse. The step size follows the 1/5th success rule in Kern et al.'s form ("Learning
probability distributions in continuous evolutionary algorithms", Natural Computing 3, 2004): times
exp(1/3) after a success, times exp(-1/12) after a failure, so it is stationary at a success rate
of one in five. A step size below ``restart_sigma`` of the box restarts the search from a uniform
point, keeping the best point found. Coordinates are scaled to the box; an offspring outside it is
mirrored back in.

Submit it from the repository's root::

    thermal-bench submit examples.submission_example.one_plus_one_es:OnePlusOneES
"""

from __future__ import annotations

import math

import numpy as np

from optimizers import Optimizer

__all__ = ["OnePlusOneES"]


class OnePlusOneES(Optimizer):
    """(1+1)-ES with the 1/5th success rule and restarts.

    Parameters
    ----------
    bounds : (lower, upper) or scipy.optimize.Bounds
        The box.
    seed : None, int or numpy.random.Generator
        All randomness comes from this generator.
    sigma0 : float
        Initial step size as a fraction of each coordinate's width, in (0, 1] (default 0.2).
    restart_sigma : float
        Step size (fraction of the width) below which the search restarts, in [0, sigma0)
        (default 1e-4; 0: never).
    popsize, max_iter : int
        As :class:`optimizers.Optimizer`; ``popsize`` is 1 (one offspring per batch) and may not
        be changed.
    """

    name = "one_plus_one_es"

    def __init__(self, bounds, *, seed=None, sigma0: float = 0.2, restart_sigma: float = 1e-4, popsize: int = 1,
                 max_iter: int = 600) -> None:
        if popsize != 1:
            raise ValueError(f"popsize must be 1 for a (1+1)-ES, got {popsize!r}")
        super().__init__(bounds, seed=seed, popsize=1, max_iter=max_iter)
        if not (isinstance(sigma0, (int, float)) and 0.0 < sigma0 <= 1.0):
            raise ValueError(f"sigma0 must be a fraction of the box width in (0, 1], got {sigma0!r}")
        if not (isinstance(restart_sigma, (int, float)) and 0.0 <= restart_sigma < sigma0):
            raise ValueError(f"restart_sigma must be in [0, sigma0 = {sigma0}), got {restart_sigma!r}")
        self.sigma0, self.restart_sigma = float(sigma0), float(restart_sigma)
        self.sigma = self.sigma0
        self.parent: np.ndarray | None = None  # in unit coordinates: (x - lower) / width
        self.parent_cost = math.inf
        self.restarts = 0

    def _ask(self) -> np.ndarray:
        if self.parent is None:  # the first point of a (re)start
            return self.uniform(1)
        child = self.parent + self.sigma * self.rng.standard_normal(self.dim)
        child = np.abs(child)  # mirror at 0 and at 1 (a step larger than the box folds again)
        child = 1.0 - np.abs(1.0 - np.mod(child, 2.0))
        return (self.lower + child * self.width)[None, :]

    def _tell(self, X: np.ndarray, F: np.ndarray) -> None:
        unit = (X[0] - self.lower) / self.width
        if self.parent is None:
            self.parent, self.parent_cost = unit, float(F[0])
            return
        if F[0] <= self.parent_cost:
            self.parent, self.parent_cost = unit, float(F[0])
            self.sigma *= math.exp(1.0 / 3.0)
        else:
            self.sigma *= math.exp(-1.0 / 12.0)
        self.sigma = min(self.sigma, 1.0)
        if self.sigma < self.restart_sigma:
            self.parent, self.parent_cost, self.sigma = None, math.inf, self.sigma0
            self.restarts += 1

    def _info(self) -> dict:
        return {"restarts": self.restarts, "final_sigma": self.sigma}
