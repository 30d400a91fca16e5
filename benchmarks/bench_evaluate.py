"""Speed of the evaluator and the env (issue: thermal_env). Prints numbers; asserts nothing.

Run: ``python benchmarks/bench_evaluate.py``. Everything runs on one core (numba
compiles serial code; the plain-Python loop is the kernel's own source, interpreted).
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
from numba.core.dispatcher import Dispatcher

import optimizers
from thermal_env import ClosedLoop, GainSet, evaluate_batch, kernel
from thermal_env.spec import N_SAMPLES


def best_of(fn, repeats: int = 15) -> float:
    # The best of many, as timeit does: on a shared machine the other tenants only ever make a
    # call slower, and their bursts last long enough that a short series can miss every quiet moment.
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def plain_python_episode(gains: np.ndarray, mode: str = "nominal") -> float:
    """One episode through the kernel's Python source, numba bypassed.

    ``kernel.advance.py_func`` calls the per-sample functions as module globals, so those are
    swapped for their ``py_func`` for the run.
    """
    compiled = {name: obj for name, obj in vars(kernel).items() if isinstance(obj, Dispatcher)}
    for name, obj in compiled.items():
        setattr(kernel, name, obj.py_func)
    try:
        loop = ClosedLoop(mode, gains)
        loop.advance(N_SAMPLES)
        return loop.metrics()["cost"]
    finally:
        for name, obj in compiled.items():
            setattr(kernel, name, obj)


def pso_run(seed: int) -> float:
    pso = optimizers.get("pso")(GainSet.bounds(), seed=seed, popsize=20)
    return pso.minimize(lambda X: evaluate_batch(X)["cost"], 600).fun


def main() -> None:
    lower, upper = GainSet.bounds()
    batch = np.random.default_rng(0).uniform(lower, upper, (200, 8))
    evaluate_batch(batch[:2])  # compile
    seconds = best_of(lambda: evaluate_batch(batch), 60)  # about 1.2 s
    eps = batch.shape[0] / seconds
    print(f"evaluate_batch: {eps:,.0f} episodes/s  ({seconds / batch.shape[0] / 1e4 * 1e9:.1f} ns per closed-loop sample, "
          f"batch of 200, nominal, one core, best of 60 calls)")

    ref = evaluate_batch(batch[:1])["cost"][0]
    start = time.perf_counter()
    py_cost = plain_python_episode(batch[0])
    py_seconds = time.perf_counter() - start
    assert abs(py_cost - ref) <= 1e-9 * abs(ref), (py_cost, ref)
    print(f"plain Python:   {1 / py_seconds:,.2f} episodes/s  (same kernel source, interpreted; same cost to 1e-9)")
    print(f"ratio:          {eps * py_seconds:,.0f}x")

    budget = np.random.default_rng(1).uniform(lower, upper, (600, 8))
    print(f"paper budget:   600 episodes in {best_of(lambda: evaluate_batch(budget), 15):.3f} s as one batch; "
          f"{best_of(lambda: pso_run(0), 15):.3f} s as a PSO run (30 batches of 20, the paper's swarm)")

    def steps(env, action, n=20_000):
        def run():
            env.reset(seed=0)
            for _ in range(n):
                _, _, term, trunc, _ = env.step(action)
                if term or trunc:
                    env.reset()

        return n / best_of(run, 3)

    ours = steps(gym.make("ThermalFOPDT-v0"), np.zeros(3, dtype=np.float32))
    cart = steps(gym.make("CartPole-v1"), 0)
    print(f"env.step():     {ours:,.0f} steps/s  (gym.make, wrappers included)   CartPole-v1: {cart:,.0f} steps/s")


if __name__ == "__main__":
    main()
