"""Convergence on sphere and Rosenbrock in d = 8, box [-5, 5]^8, seed 0.

Documented tolerances (docs/optimizers.md): what each algorithm reaches with the budget,
with a margin; a regression of an algorithm shows up here as a miss.
"""

import pytest

import optimizers

from ..functions import BOX_8D, rosenbrock, sphere
from .params import every_optimiser

# name: (sphere tolerance with 2 000 evaluations, Rosenbrock tolerance with 4 000)
TOLERANCES = {
    "pso": (1e-3, 10.0),
    "pso_constriction": (1e-3, 10.0),
    "ipso": (1e-3, 10.0),
    "lmpso": (0.5, 30.0),
    "random": (25.0, 3000.0),
    "cmaes": (1e-6, 0.1),
    "de": (1e-4, 5.0),
    "ngopt": (1e-6, 20.0),
    "pyswarms": (1e-2, 1.0),
}


@pytest.mark.parametrize("name", every_optimiser(optimizers.available()))
def test_convergence(name):
    sphere_tol, rosen_tol = TOLERANCES[name]
    assert optimizers.get(name)(BOX_8D, seed=0).minimize(sphere, 2000).fun < sphere_tol
    assert optimizers.get(name)(BOX_8D, seed=0).minimize(rosenbrock, 4000).fun < rosen_tol
