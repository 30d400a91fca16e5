r"""Levy-flight steps by Mantegna's algorithm.

R. N. Mantegna, "Fast, accurate algorithm for numerical simulation of Levy stable
stochastic processes", Phys. Rev. E 49, 4677 (1994):

.. math::

    \sigma_u = \left[\frac{\Gamma(1+\beta)\,\sin(\pi\beta/2)}
               {\Gamma\!\left(\frac{1+\beta}{2}\right)\,\beta\,2^{(\beta-1)/2}}\right]^{1/\beta},
    \quad u \sim N(0, \sigma_u^2),\ v \sim N(0, 1),\ s = u / |v|^{1/\beta}.

:math:`\sigma_u` is a *standard deviation* (0.696575 for beta = 1.5); some libraries pass it
where a variance is expected. At beta = 2 the sine vanishes and so does sigma_u: Mantegna's
construction degenerates (no step) instead of becoming Gaussian.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["mantegna_sigma", "levy_steps"]


def mantegna_sigma(beta: float) -> float:
    """Mantegna's sigma_u for the Levy index ``beta`` in (0, 2]."""
    if not (0.0 < beta <= 2.0):
        raise ValueError(f"beta must be in (0, 2], got {beta!r}")
    num = math.gamma(1.0 + beta) * math.sin(math.pi * beta / 2.0)
    den = math.gamma((1.0 + beta) / 2.0) * beta * 2.0 ** ((beta - 1.0) / 2.0)
    return max(num / den, 0.0) ** (1.0 / beta)


def levy_steps(rng: np.random.Generator, beta: float, size) -> np.ndarray:
    """Draw Levy-distributed steps ``s = u / |v|**(1/beta)`` of the given shape."""
    u = rng.normal(0.0, mantegna_sigma(beta), size)
    v = rng.normal(0.0, 1.0, size)
    return u / np.abs(v) ** (1.0 / beta)
