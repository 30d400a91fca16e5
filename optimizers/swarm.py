"""The machinery the three particle swarms share: particles, personal bests, the move.

Every swarm here uses the same conventions, documented once:

* initial positions uniform in the box, initial velocities uniform in [-v_max, v_max];
* velocity clamp ``v_max = v_max_fraction * (upper - lower)`` per coordinate
  (default 0.2; Eberhart & Shi, "Comparing inertia weights and constriction factors in
  particle swarm optimization", CEC 2000, recommend limiting v to the dynamic range);
* bound handling by absorbing walls: a particle that leaves the box is put on the wall
  and the offending velocity component is set to zero (Robinson & Rahmat-Samii,
  "Particle swarm optimization in electromagnetics", IEEE TAP 52(2), 2004);
* global-best topology; r1, r2 ~ U(0, 1) drawn per particle and coordinate.
"""

from __future__ import annotations

import numpy as np

from .base import Optimizer


class SwarmOptimizer(Optimizer):
    """A particle swarm: subclasses implement ``_move`` (one velocity/position update)."""

    def __init__(self, bounds, *, seed=None, popsize: int = 20, max_iter: int = 30, v_max_fraction: float = 0.2) -> None:
        super().__init__(bounds, seed=seed, popsize=popsize, max_iter=max_iter)
        if not (0.0 < v_max_fraction <= 1.0):
            raise ValueError(f"v_max_fraction must be in (0, 1], got {v_max_fraction!r}")
        self.v_max = v_max_fraction * self.width
        self.x: np.ndarray | None = None
        self.v: np.ndarray | None = None
        self.p: np.ndarray | None = None
        self.p_f: np.ndarray | None = None

    def _ask(self) -> np.ndarray:
        if self.x is None:
            self.x = self.uniform(self.popsize)
            self.v = (2.0 * self.rng.random((self.popsize, self.dim)) - 1.0) * self.v_max
            self.p = self.x.copy()
            self.p_f = np.full(self.popsize, np.inf)
        else:
            self._move()
        return self.x

    def _tell(self, X: np.ndarray, F: np.ndarray) -> None:
        m = F.size
        better = F < self.p_f[:m]
        self.p[:m][better] = X[better]
        self.p_f[:m][better] = F[better]

    @property
    def g(self) -> np.ndarray:
        """The swarm's global best position."""
        return self.p[int(np.argmin(self.p_f))]

    def _move(self) -> None:
        raise NotImplementedError

    def _velocity_step(self, w: float, c1: float, c2: float, social: np.ndarray) -> None:
        """v <- w v + c1 r1 (p - x) + c2 r2 (social - x), clamped; x <- x + v inside the box."""
        r = self.rng.random((2, self.popsize, self.dim))  # r1, r2
        v = self.v * w
        v += c1 * r[0] * (self.p - self.x)
        v += c2 * r[1] * (social - self.x)
        np.clip(v, -self.v_max, self.v_max, out=v)
        x = self.x + v
        outside = (x < self.lower) | (x > self.upper)
        if outside.any():
            v[outside] = 0.0  # absorbing wall
            np.clip(x, self.lower, self.upper, out=x)
        self.x = x
        self.v = v


def linear_inertia(iteration: int, max_iter: int, w_max: float, w_min: float) -> float:
    """Inertia of the ``iteration``-th move (1 = first), falling linearly from w_max to w_min.

    A run of ``max_iter`` batches makes ``max_iter - 1`` moves; the first uses w_max and the
    last w_min (Shi & Eberhart 1998).
    """
    moves = max_iter - 1
    if moves <= 1:
        return w_max
    return w_max - (w_max - w_min) * (min(iteration, moves) - 1) / (moves - 1)
