"""Standard PSO: the paper's settings and Clerc-Kennedy constriction."""

import numpy as np

from optimizers.pso import PSO, ConstrictionPSO

from ..functions import BOX_8D, sphere


def test_constriction_coefficients():
    phi = 4.1
    chi = 2 / abs(2 - phi - np.sqrt(phi**2 - 4 * phi))
    opt = ConstrictionPSO(BOX_8D)
    assert abs(opt.w - chi) < 1e-4
    assert abs(opt.c1 - chi * 2.05) < 1e-4 and opt.c1 == opt.c2


def test_the_papers_settings():
    opt = PSO(BOX_8D)  # Table 2: c1 = c2 = 2.0; constant w = the mean of IPSO's 0.9 -> 0.4
    assert (opt.w, opt.c1, opt.c2) == (0.65, 2.0, 2.0)
    assert PSO(BOX_8D, w=0.5, c2=1.0).c1 == 2.0 and PSO(BOX_8D, w=0.5, c2=1.0).c2 == 1.0


def test_first_batch_is_uniform_and_pbest_tracks():
    opt = PSO(BOX_8D, seed=0)
    X = opt.ask()
    opt.tell(X, sphere(X))
    np.testing.assert_array_equal(opt.p, X)
    X2 = opt.ask()
    F2 = sphere(X2)
    opt.tell(X2, F2)
    assert np.all(opt.p_f <= np.minimum(sphere(X), F2))


def test_velocity_is_clamped():
    opt = PSO(BOX_8D, seed=0, v_max_fraction=0.05)
    for _ in range(5):
        X = opt.ask()
        opt.tell(X, sphere(X))
    assert np.all(np.abs(opt.v) <= opt.v_max + 1e-12)
