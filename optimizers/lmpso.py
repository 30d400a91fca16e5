r"""LMPSO: the paper's Levy-Memory PSO.

Jin (CAIC 2026) describes LMPSO in words only: IPSO's dynamic inertia, an Elite Memory Pool
that "preserves the top performing solutions" and guides the swarm, and a Levy-flight
mutation (Mantegna's algorithm, beta = 1.5, step factor alpha = 0.01) that "triggers
long-distance jumps upon stagnation detection". Our reading, each choice a parameter:

**Move** (no stagnation): IPSO's update with the social attractor drawn from the pool,

.. math::

    v_i \leftarrow w_t v_i + c_1 r_1 (p_i - x_i) + c_2 r_2 (m_{j(i)} - x_i),

where the pool :math:`\{m_j\}` holds the best ``elite_fraction`` of the personal bests
(10 %, at least one: 2 of 20) and :math:`j(i)` is drawn uniformly for every particle at every
move. Inertia 0.9 -> 0.4 and c1 = c2 = 2.0 as in :mod:`optimizers.ipso` (the paper's Table 2).
The global best is always in the pool, so with one elite this is exactly IPSO.

**Stagnation**: the global best has not improved for ``stagnation_iters`` consecutive
batches (default 3: early in a run the best improves nearly every batch, so three flat
batches in a row mean the swarm has stalled; with 30 batches this leaves room for several
escapes, as the paper's convergence figure shows one near generation 16).

**Levy mutation** (instead of the move, once per detected stagnation; the counter then
restarts): every particle but the one holding the global best jumps

.. math::

    x_i \leftarrow x_i + \alpha\, s \odot (u - l), \qquad s \sim \text{Levy}(\beta)\ \text{(Mantegna)},

with alpha = 0.01 (the paper; the value comes from Yang & Deb's cuckoo search). ``steps``
chooses the generator: ``"mantegna"`` (the paper's, the default) or ``"stable"``, exact
symmetric stable draws for every beta in (0, 2] (:mod:`optimizers.levy`), which the
leaderboard's beta sensitivity uses: Mantegna's steps vanish at beta = 2. The step
scales with the box (u - l) rather than with (x_i - g) as in cuckoo search, because at
stagnation the swarm has collapsed onto g and steps proportional to (x_i - g) vanish exactly
when they are needed. Velocities are kept.

**Bounds**: heavy-tailed steps land far outside the box, so a Levy jump is folded back by
mirror reflection at the walls (repeatedly, so any step lands inside, and a very long jump
becomes a uniform "teleport"); the ordinary moves use the absorbing walls of all swarms.
"""

from __future__ import annotations

import numpy as np

from .base import positive_int
from .ipso import IPSO
from .levy import STEP_GENERATORS


def reflect(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Fold ``x`` into [lower, upper] by repeated mirror reflection at the walls."""
    width = upper - lower
    y = np.mod(x - lower, 2.0 * width)
    folded = lower + np.where(y > width, 2.0 * width - y, y)
    return np.where((x >= lower) & (x <= upper), x, folded)  # points inside stay exactly where they are


class LMPSO(IPSO):
    """Levy-Memory PSO: IPSO guided by an elite pool, with Levy mutation on stagnation."""

    name = "lmpso"

    def __init__(self, bounds, *, seed=None, popsize: int = 20, max_iter: int = 30, w_max: float = 0.9,
                 w_min: float = 0.4, c1: float = 2.0, c2: float = 2.0, beta: float = 1.5, alpha: float = 0.01,
                 elite_fraction: float = 0.1, stagnation_iters: int = 3, v_max_fraction: float = 0.2,
                 steps: str = "mantegna") -> None:
        super().__init__(bounds, seed=seed, popsize=popsize, max_iter=max_iter, w_max=w_max, w_min=w_min, c1=c1, c2=c2,
                         v_max_fraction=v_max_fraction)
        if not (0.0 < beta <= 2.0):
            raise ValueError(f"beta must be in (0, 2], got {beta!r}")
        if not (alpha > 0.0 and np.isfinite(alpha)):
            raise ValueError(f"alpha must be a finite number > 0, got {alpha!r}")
        if not (0.0 < elite_fraction <= 1.0):
            raise ValueError(f"elite_fraction must be in (0, 1], got {elite_fraction!r}")
        if steps not in STEP_GENERATORS:
            raise ValueError(f"steps must be one of {tuple(STEP_GENERATORS)}, got {steps!r}")
        self.steps = steps
        self.stagnation_iters = positive_int("stagnation_iters", stagnation_iters)
        self.beta, self.alpha = float(beta), float(alpha)
        self.elite_size = max(1, int(round(elite_fraction * popsize)))
        self.levy_triggers: list[int] = []
        self._stagnant = 0
        self._last_best = np.inf

    def elite_pool(self) -> np.ndarray:
        """Positions of the pool: the best ``elite_size`` personal bests, best first."""
        return self.p[np.argsort(self.p_f, kind="stable")[: self.elite_size]]

    def _tell(self, X: np.ndarray, F: np.ndarray) -> None:
        super()._tell(X, F)
        self._stagnant = 0 if self.f_best < self._last_best else self._stagnant + 1
        self._last_best = self.f_best

    def _move(self) -> None:
        if self._stagnant >= self.stagnation_iters:
            self._levy_mutation()
            return
        pool = self.elite_pool()
        social = pool[self.rng.integers(pool.shape[0], size=self.popsize)]
        self._velocity_step(self.inertia(), self.c1, self.c2, social)

    def _levy_mutation(self) -> None:
        steps = self.alpha * STEP_GENERATORS[self.steps](self.rng, self.beta, (self.popsize, self.dim)) * self.width
        steps[int(np.argmin(self.p_f))] = 0.0  # the holder of the global best stays
        self.x = reflect(self.x + steps, self.lower, self.upper)
        self.levy_triggers.append(self.nit)
        self._stagnant = 0

    def _info(self) -> dict:
        return {"levy_triggers": list(self.levy_triggers)}
