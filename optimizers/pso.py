r"""Standard PSO: global best with Clerc-Kennedy constriction.

.. math::

    v \leftarrow \chi\,[v + \varphi_1 r_1 (p - x) + \varphi_2 r_2 (g - x)],\qquad x \leftarrow x + v

with :math:`\varphi_1 = \varphi_2 = 2.05`, :math:`\chi = 2 / |2 - \varphi - \sqrt{\varphi^2 - 4\varphi}|
= 0.72984` (:math:`\varphi = 4.1`), written in inertia form as w = 0.7298, c1 = c2 = 1.49618.

Source: M. Clerc and J. Kennedy, "The particle swarm - explosion, stability, and convergence
in a multidimensional complex space", IEEE TEC 6(1), 2002; the inertia-form coefficients are
those of Bratton & Kennedy, "Defining a standard for particle swarm optimization", IEEE SIS
2007, the definition of "standard PSO" most often used as a baseline. We choose it because the
paper does not say which standard it used, and this is the one a reader would check against.
Conventions shared with IPSO and LMPSO (initialisation, v_max, walls): :mod:`optimizers.swarm`.
"""

from __future__ import annotations

from .swarm import SwarmOptimizer


class PSO(SwarmOptimizer):
    """Global-best PSO with Clerc-Kennedy constriction (w = 0.7298, c1 = c2 = 1.49618)."""

    name = "pso"

    def __init__(self, bounds, *, seed=None, popsize: int = 20, max_iter: int = 30, w: float = 0.7298,
                 c1: float = 1.49618, c2: float = 1.49618, v_max_fraction: float = 0.2) -> None:
        super().__init__(bounds, seed=seed, popsize=popsize, max_iter=max_iter, v_max_fraction=v_max_fraction)
        self.w, self.c1, self.c2 = float(w), float(c1), float(c2)

    def _move(self) -> None:
        self._velocity_step(self.w, self.c1, self.c2, self.g)
