"""The fixed runs behind tests/data/optimizer_regression.json."""

import optimizers
from thermal_env.provenance import library_versions as _versions

from .functions import BOX_8D, rosenbrock


def regression_run(name: str) -> float:
    """Best value of ``name`` on Rosenbrock in d = 8, [-5, 5]^8, budget 600, seed 0."""
    return float(optimizers.get(name)(BOX_8D, seed=0).minimize(rosenbrock, 600).fun)


def library_versions(name: str) -> dict[str, str]:
    """Versions of the libraries the optimiser wraps (empty for our own): its ``libraries``, which the run key covers."""
    return _versions(optimizers.get(name).libraries)
