"""Mantegna's Levy sampler."""

import math

import numpy as np
import pytest

from optimizers import levy_steps, mantegna_sigma


def test_sigma_u_for_the_paper_indices():
    assert mantegna_sigma(1.0) == pytest.approx(1.0, rel=1e-12)  # [Gamma(2) sin(pi/2) / (Gamma(1) 1 2^0)]^1
    assert mantegna_sigma(1.5) == pytest.approx(0.696575, abs=1e-6)
    # beta = 2: sin(pi) = 0, so Mantegna's construction has no spread left (not a Gaussian).
    assert mantegna_sigma(2.0) == pytest.approx(0.0, abs=1e-7)


def test_sigma_is_a_standard_deviation():
    rng = np.random.default_rng(0)
    u = rng.normal(0.0, mantegna_sigma(1.5), 200_000)
    assert np.std(u) == pytest.approx(0.696575, rel=0.01)


def test_tail_is_heavy():
    rng = np.random.default_rng(1)
    s = levy_steps(rng, 1.5, 200_000)
    heavy = np.mean(np.abs(s) > 10)
    gaussian = math.erfc(10 / (np.std(s[np.abs(s) < 10]) * math.sqrt(2)))
    assert heavy > 0.01
    assert heavy > 1000 * gaussian


def test_bad_beta():
    with pytest.raises(ValueError, match=r"beta must be in \(0, 2\]"):
        mantegna_sigma(2.5)
