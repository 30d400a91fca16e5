"""Recorded results: a silent change of any optimiser's behaviour fails here.

Rosenbrock in d = 8 on [-5, 5]^8, budget 600, seed 0. Optimisers that wrap a library are
compared only against a record made with the same library version.
"""

import json
from pathlib import Path

import pytest

import optimizers

from ..regression_cases import library_versions, regression_run
from .params import every_optimiser

RECORD = json.loads((Path(__file__).parents[1] / "data" / "optimizer_regression.json").read_text())


@pytest.mark.parametrize("name", every_optimiser(sorted(RECORD)))
def test_recorded_best_value(name):
    if name not in optimizers.available():
        pytest.skip(f"{name} is not installed here")
    recorded = RECORD[name]
    if recorded["versions"] != library_versions(name):
        pytest.skip(f"{name} was recorded with {recorded['versions']}, this is {library_versions(name)}")
    assert regression_run(name) == pytest.approx(recorded["fun"], rel=1e-12)


def test_every_builtin_has_a_record():
    for name in ("pso", "ipso", "lmpso", "random", "cmaes", "de"):
        assert name in RECORD
