"""IPSO: linearly decreasing inertia."""

import pytest

from optimizers.ipso import IPSO
from optimizers.swarm import linear_inertia

from ..functions import BOX_8D, sphere


def test_inertia_runs_from_0_9_to_0_4():
    weights = [linear_inertia(t, 30, 0.9, 0.4) for t in range(1, 30)]
    assert weights[0] == pytest.approx(0.9)
    assert weights[-1] == pytest.approx(0.4)
    assert all(a > b for a, b in zip(weights, weights[1:], strict=False))


def test_inertia_used_by_each_move():
    opt = IPSO(BOX_8D, seed=0, max_iter=30)
    seen = []
    for _ in range(30):
        X = opt.ask()
        opt.tell(X, sphere(X))
        seen.append(opt.inertia())
    assert seen[0] == pytest.approx(0.9) and seen[-2] == pytest.approx(0.4)
    assert (opt.c1, opt.c2) == (2.0, 2.0)
