"""One run: the cores it evaluates on, and the swarms' common random numbers."""

import numpy as np

import optimizers
import thermal_env
from leaderboard import runner


def test_a_run_told_one_worker_evaluates_on_one_core(monkeypatch):
    from thermal_env import lanes

    seen = []
    real = lanes.run_batch
    monkeypatch.setattr(lanes, "run_batch", lambda *args: (seen.append(args[-1]), real(*args))[1])
    runner.execute_run(runner.RunSpec("optimizer", "pso", "pso", 0, 40), workers=1)
    assert seen and set(seen) == {1}
    monkeypatch.delenv("THERMAL_ENV_WORKERS", raising=False)
    assert runner.remote_workers() == 1  # what the pool and Dask paths pass to each run
    monkeypatch.setenv("THERMAL_ENV_WORKERS", "2")
    assert runner.remote_workers() == 2


def test_common_random_numbers_seed_s_gives_the_swarms_one_initial_population():
    bounds = thermal_env.GainSet.bounds()
    for seed in (0, 7):
        first = {name: optimizers.get(name)(bounds, seed=seed).ask() for name in ("pso", "ipso", "lmpso", "random")}
        assert all(np.array_equal(x, first["pso"]) for x in first.values())
        beta2 = optimizers.get("lmpso")(bounds, seed=seed, beta=2.0).ask()
        assert np.array_equal(beta2, first["pso"])
        de = optimizers.get("de")(bounds, seed=seed).ask()
        assert not np.array_equal(de, first["pso"])  # its own population, documented
