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


def test_stable_steps_are_the_stable_law_and_differ_from_mantegna_in_the_body():
    from scipy import stats as scipy_stats

    from optimizers.levy import levy_steps, stable_steps

    rng = np.random.default_rng(0)
    gaussian = stable_steps(rng, 2.0, 50_000)  # S(2, 0, 1) is N(0, 2): Gaussian steps where Mantegna gives none
    assert abs(gaussian.std() - np.sqrt(2.0)) < 0.02
    cauchy = stable_steps(rng, 1.0, 50_000)
    assert scipy_stats.kstest(cauchy, "cauchy").pvalue > 0.01
    exact, mantegna = np.abs(stable_steps(rng, 1.5, 100_000)), np.abs(levy_steps(rng, 1.5, 100_000))
    assert abs(np.median(exact) - 0.97) < 0.02 and abs(np.median(mantegna) - 0.63) < 0.02  # the bodies differ
    assert abs(np.quantile(exact, 0.99) / np.quantile(mantegna, 0.99) - 1.0) < 0.1  # the tails agree
    assert np.abs(levy_steps(rng, 2.0, 100)).max() < 1e-6  # Mantegna's degenerate beta = 2: sin(pi) in floats


def test_lmpso_steps_option():
    import optimizers

    from ..functions import BOX_8D

    with pytest.raises(ValueError, match="steps must be one of"):
        optimizers.get("lmpso")(BOX_8D, steps="gauss")
    assert optimizers.get("lmpso")(BOX_8D, steps="stable", beta=2.0).steps == "stable"
