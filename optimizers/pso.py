r"""Standard PSO, global best: the paper's settings (``pso``) and Clerc-Kennedy constriction
(``pso_constriction``).

.. math::

    v \leftarrow w\,v + c_1 r_1 (p - x) + c_2 r_2 (g - x),\qquad x \leftarrow x + v

* ``pso``: the paper's Table 2 gives c1 = c2 = 2.0 for every swarm "to ensure a fair
  comparison"; its standard PSO has a constant inertia that it does not state. We take
  w = 0.65, the time average of the inertia schedule the same table gives IPSO (0.9 -> 0.4), so
  that standard PSO and IPSO differ in the schedule alone, not in the mean inertia. With c1 + c2
  = 4 the swarm is not order-2 stable on its own (Poli 2009 needs c1 + c2 < 24 (1 - w^2) / (7 - 5w)
  = 3.97 here); the velocity clamp (0.2 of the range, as Shi & Eberhart 1998 use one) keeps it in
  hand, as it does IPSO's early moves.
* ``pso_constriction``: :math:`\varphi_1 = \varphi_2 = 2.05`, :math:`\chi = 2 / |2 - \varphi -
  \sqrt{\varphi^2 - 4\varphi}| = 0.72984`, in inertia form w = 0.7298, c1 = c2 = 1.49618
  (M. Clerc and J. Kennedy, IEEE TEC 6(1), 2002; Bratton & Kennedy, "Defining a standard for
  particle swarm optimization", IEEE SIS 2007): the "standard PSO" most often used as a
  baseline, and a stronger one than the paper's.

Conventions shared with IPSO and LMPSO (initialisation, v_max, walls): :mod:`optimizers.swarm`.
"""

from __future__ import annotations

from .swarm import SwarmOptimizer


class PSO(SwarmOptimizer):
    """Global-best PSO with the paper's settings: constant inertia w = 0.65, c1 = c2 = 2.0."""

    name = "pso"
    defaults = {"w": 0.65, "c1": 2.0, "c2": 2.0}

    def __init__(self, bounds, *, seed=None, popsize: int = 20, max_iter: int = 30, w: float | None = None,
                 c1: float | None = None, c2: float | None = None, v_max_fraction: float = 0.2) -> None:
        super().__init__(bounds, seed=seed, popsize=popsize, max_iter=max_iter, v_max_fraction=v_max_fraction)
        given = {"w": w, "c1": c1, "c2": c2}
        self.w, self.c1, self.c2 = (float(self.defaults[k] if given[k] is None else given[k]) for k in ("w", "c1", "c2"))

    def _move(self) -> None:
        self._velocity_step(self.w, self.c1, self.c2, self.g)


class ConstrictionPSO(PSO):
    """Global-best PSO with Clerc-Kennedy constriction (w = 0.7298, c1 = c2 = 1.49618)."""

    name = "pso_constriction"
    defaults = {"w": 0.7298, "c1": 1.49618, "c2": 1.49618}
