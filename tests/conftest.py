"""Session fixtures: the compiled kernels warmed up once, one tiny leaderboard for the tests that read it,
and one tiny trained RL agent.

The numba kernels compile on their first call (one to two minutes on a cold cache, under a second
from numba's on-disk cache). ``compiled_kernels`` makes every entry point of the closed loop compile
(or load) at the start of the session, so that time is the session's, not the first test's.
"""

import numpy as np
import pytest

from .leaderboard.options import TINY, TINY_LONG


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    """Call each compiled entry point once with the argument types the package passes.

    * ``evaluate_batch`` of 16, 8, 4 and 1 gain sets: the lane kernels of ``thermal_env.lanes``
      (compiled through ``run_batch`` with the SLP vectoriser, as the package does) and the
      one-by-one loop; the fuzzy table (``fuzzy._parts_many``) on the way;
    * ``ClosedLoop`` (``simulate``, and with measurement noise): ``kernel.init_state``,
      ``kernel.advance``, ``kernel.finalise``;
    * ``ClosedLoops`` with each action source, with and without noise: the four lane steps of the
      native vector env (``kernel.advance_lanes``) and ``kernel.observe_lanes``;
    * ``FuzzyPIDPolicy`` (``policy._phi``) and ``fuzzy.lookup`` called from Python.
    """
    from thermal_env import DEFAULT_GAINS, FuzzyPIDPolicy, evaluate_batch, simulate
    from thermal_env.fuzzy import fuzzy_table, lookup
    from thermal_env.loop import ClosedLoop, ClosedLoops
    from thermal_env.spec import N_SAMPLES

    gains = DEFAULT_GAINS.to_array()
    for n in (16, 8, 4, 1):
        evaluate_batch(np.tile(gains, (n, 1)), workers=1)
    simulate(gains)
    loop = ClosedLoop("nominal", gains)
    loop.reset(noise_c=np.zeros(N_SAMPLES))
    loop.advance(10)
    loop.metrics()
    low, high = np.full(5, -np.inf), np.full(5, np.inf)
    for source, action_size in (("phi", 3), ("heater", 1)):
        loops = ClosedLoops(4, "nominal", gains, source=source)
        for noise in (None, np.zeros((4, N_SAMPLES))):
            loops.reset(noise)
            loops.advance(10, np.zeros((4, action_size)))
            loops.observations(low, high)
        loops.metrics()
    FuzzyPIDPolicy(gains)(np.zeros(5, dtype=np.float32))
    lookup(fuzzy_table(), 0.0, 0.0)


@pytest.fixture(scope="session")
def tiny_leaderboard(tmp_path_factory):
    """``thermal-bench leaderboard`` at a tiny size (``TINY`` and ``TINY_LONG``, one job), built once for
    the session: the directory it wrote. Read it, do not write into it.

    Every track but RL (``--no-rl``: a leaderboard's RL run is tested with a tiny agent in
    tests/baselines/test_rl.py) and the references (``--no-references``, see ``TINY_LONG``).
    """
    from leaderboard.cli import main

    out = tmp_path_factory.mktemp("tiny") / "lb"
    assert main(["leaderboard", "--out", str(out), *TINY, *TINY_LONG, "--no-rl", "--jobs", "1"]) == 0
    return out


@pytest.fixture(scope="session")
def trained(tmp_path_factory):
    """A tiny PPO heater agent (4 envs, 8 episodes), trained once for the session: ``(recipe, root, info)``.

    Used by tests/baselines/test_rl.py and by the recipe-key test of tests/leaderboard/test_keys.py.
    """
    pytest.importorskip("stable_baselines3")
    from baselines import rl

    root = tmp_path_factory.mktemp("rl")
    recipe = rl.tiny("ppo_heater")
    info = rl.train(recipe, root)
    return recipe, root, info
