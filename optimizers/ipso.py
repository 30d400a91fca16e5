r"""IPSO: PSO with a linearly decreasing inertia weight.

.. math::

    v \leftarrow w_t v + c_1 r_1 (p - x) + c_2 r_2 (g - x),\qquad
    w_t = w_{max} - (w_{max} - w_{min})\,\frac{t - 1}{T - 2},\ t = 1 \dots T - 1

with w_max = 0.9, w_min = 0.4 and c1 = c2 = 2.0.

Source: Y. Shi and R. Eberhart, "A modified particle swarm optimizer", IEEE ICEC 1998, and
"Empirical study of particle swarm optimization", CEC 1999 (w from 0.9 to 0.4, c1 = c2 = 2);
the paper's Table 2 uses the same numbers and calls this the "Dynamic Inertia Weight" IPSO.
The velocity clamp matters with c = 2 (Shi & Eberhart use one); ours is 0.2 of the range.
"""

from __future__ import annotations

from .swarm import SwarmOptimizer, linear_inertia


class IPSO(SwarmOptimizer):
    """PSO with inertia falling linearly 0.9 -> 0.4 over the run and c1 = c2 = 2.0."""

    name = "ipso"

    def __init__(self, bounds, *, seed=None, popsize: int = 20, max_iter: int = 30, w_max: float = 0.9,
                 w_min: float = 0.4, c1: float = 2.0, c2: float = 2.0, v_max_fraction: float = 0.2) -> None:
        super().__init__(bounds, seed=seed, popsize=popsize, max_iter=max_iter, v_max_fraction=v_max_fraction)
        self.w_max, self.w_min, self.c1, self.c2 = float(w_max), float(w_min), float(c1), float(c2)

    def inertia(self) -> float:
        """The inertia of the next move."""
        return linear_inertia(self.nit, self.planned_iter, self.w_max, self.w_min)

    def _move(self) -> None:
        self._velocity_step(self.inertia(), self.c1, self.c2, self.g)
