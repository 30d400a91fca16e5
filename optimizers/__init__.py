"""Pluggable black-box optimisers behind one ask/tell interface.

This package knows nothing of the thermal benchmark: it minimises any batch objective
``f(X: (n, d) array) -> (n,) array`` over a box.

>>> import numpy as np, optimizers
>>> opt = optimizers.get("lmpso")((np.zeros(3), np.ones(3)), seed=0)
>>> result = opt.minimize(lambda X: ((X - 0.5) ** 2).sum(axis=1), budget=600)
>>> result.nfev
600
"""

from .base import Optimizer, Result, as_bounds, as_generator
from .levy import levy_steps, mantegna_sigma
from .registry import ENTRY_POINT_GROUP, available, get, register

__all__ = [
    "ENTRY_POINT_GROUP",
    "Optimizer",
    "Result",
    "as_bounds",
    "as_generator",
    "available",
    "get",
    "levy_steps",
    "mantegna_sigma",
    "register",
]
