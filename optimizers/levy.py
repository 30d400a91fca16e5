r"""Levy-flight steps: Mantegna's algorithm, and exact symmetric stable draws.

R. N. Mantegna, "Fast, accurate algorithm for numerical simulation of Levy stable
stochastic processes", Phys. Rev. E 49, 4677 (1994):

.. math::

    \sigma_u = \left[\frac{\Gamma(1+\beta)\,\sin(\pi\beta/2)}
               {\Gamma\!\left(\frac{1+\beta}{2}\right)\,\beta\,2^{(\beta-1)/2}}\right]^{1/\beta},
    \quad u \sim N(0, \sigma_u^2),\ v \sim N(0, 1),\ s = u / |v|^{1/\beta}.

:math:`\sigma_u` is a *standard deviation* (0.696575 for beta = 1.5); some libraries pass it
where a variance is expected. At beta = 2 the sine vanishes and so does sigma_u: Mantegna's
construction degenerates (no step) instead of becoming Gaussian.

:func:`stable_steps` draws the symmetric alpha-stable law S(beta, 0, 1) itself, for every beta
in (0, 2], by the Chambers-Mallows-Stuck method (``scipy.stats.levy_stable``; J. M. Chambers,
C. L. Mallows and B. W. Stuck, JASA 71, 1976): Cauchy at beta = 1, Gaussian with variance 2 at
beta = 2. Mantegna's ratio (without his nonlinear correction) has the right tail but not the
right body: at beta = 1.5 the median step length is 0.63 against the stable law's 0.97, the
99th percentile 11.6 against 11.9 (``tests/optimizers/test_levy.py``).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["mantegna_sigma", "levy_steps", "stable_steps", "STEP_GENERATORS"]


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


def stable_steps(rng: np.random.Generator, beta: float, size) -> np.ndarray:
    """Draw steps from the symmetric stable law S(``beta``, 0, 1), ``beta`` in (0, 2] (CMS, exact)."""
    if not (0.0 < beta <= 2.0):
        raise ValueError(f"beta must be in (0, 2], got {beta!r}")
    from scipy.stats import levy_stable

    return levy_stable.rvs(beta, 0.0, size=size, random_state=rng)


#: The Levy step generators LMPSO can use, by name.
STEP_GENERATORS = {"mantegna": levy_steps, "stable": stable_steps}
