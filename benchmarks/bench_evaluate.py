"""Speed of the evaluator and the env. Prints numbers; asserts nothing.

Run: ``python benchmarks/bench_evaluate.py [--plot docs/scaling.png]``. The first lines run
on one core (``workers=1``; the plain-Python loop is the kernel's own source, interpreted);
the scaling table times batches of 1 to 10 000 episodes with one worker and with every core,
and ``--plot`` draws it.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
from numba.core.dispatcher import Dispatcher

import optimizers
from thermal_env import ClosedLoop, GainSet, evaluate_batch, kernel, lanes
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


def best_of_pair(f, g, repeats: int) -> tuple[float, float]:
    """Best of ``repeats`` calls of ``f`` and of ``g``, interleaved, so that both see the same
    moments of a shared machine (a speed-up from two separate series measures the neighbours)."""
    best_f = best_g = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        f()
        best_f = min(best_f, time.perf_counter() - start)
        start = time.perf_counter()
        g()
        best_g = min(best_g, time.perf_counter() - start)
    return best_f, best_g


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


#: Batch sizes of the scaling table: one episode, a lane group, the paper's swarm, a large
#: swarm, the paper's budget, a big sweep.
SCALING_SIZES = (1, 4, 20, 64, 600, 10_000)


def scaling(cores: int) -> list[tuple[int, float, float]]:
    """(batch size, seconds per episode with 1 worker, with ``cores``), best of several calls."""
    lower, upper = GainSet.bounds()
    X = np.random.default_rng(2).uniform(lower, upper, (max(SCALING_SIZES), 8))
    rows = []
    for n in SCALING_SIZES:
        repeats = max(5, min(200, 30_000 // n))
        one, many = best_of_pair(lambda n=n: evaluate_batch(X[:n], workers=1),
                                 lambda n=n: evaluate_batch(X[:n], workers=cores), repeats)
        rows.append((n, one / n, many / n))
    return rows


def plot_scaling(rows, cores: int, path: str) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 3.6))
    ax = fig.subplots()
    sizes = [r[0] for r in rows]
    ax.loglog(sizes, [1e6 * r[1] for r in rows], "o-", label="1 worker")
    ax.loglog(sizes, [1e6 * r[2] for r in rows], "s-", label=f"{cores} workers (every core)")
    ax.axvline(lanes.PARALLEL_MIN_EPISODES, color="0.6", ls=":", label="default switches to every core")
    ax.set_xlabel("episodes per evaluate_batch call")
    ax.set_ylabel("time per episode (us)")
    ax.set_title("evaluate_batch: time per 10 000-sample episode")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", help="write the scaling figure to this PNG")
    args = parser.parse_args()
    lower, upper = GainSet.bounds()
    batch = np.random.default_rng(0).uniform(lower, upper, (200, 8))
    evaluate_batch(batch[:2])  # compile
    seconds = best_of(lambda: evaluate_batch(batch, workers=1), 60)  # about 1.2 s
    eps = batch.shape[0] / seconds
    print(f"evaluate_batch: {eps:,.0f} episodes/s  ({seconds / batch.shape[0] / 1e4 * 1e9:.1f} ns per closed-loop sample, "
          f"batch of 200, nominal, one core, best of 60 calls)")

    ref = evaluate_batch(batch[:1], workers=1)["cost"][0]
    start = time.perf_counter()
    py_cost = plain_python_episode(batch[0])
    py_seconds = time.perf_counter() - start
    assert abs(py_cost - ref) <= 1e-9 * abs(ref), (py_cost, ref)
    print(f"plain Python:   {1 / py_seconds:,.2f} episodes/s  (same kernel source, interpreted; same cost to 1e-9)")
    print(f"ratio:          {eps * py_seconds:,.0f}x")

    budget = np.random.default_rng(1).uniform(lower, upper, (600, 8))
    cores = lanes.available_cores()
    one, many = best_of_pair(lambda: evaluate_batch(budget, workers=1), lambda: evaluate_batch(budget, workers=cores), 60)
    print(f"paper budget:   600 episodes in {one:.3f} s as one batch on one core, {many:.3f} s on {cores} cores "
          f"({one / many:.2f}x, best of 60 interleaved); {best_of(lambda: pso_run(0), 15):.3f} s as a PSO run "
          "(30 batches of 20, the paper's swarm)")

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
    print(f"env.step():     {ours:,.0f} steps/s  (gym.make, wrappers included)   CartPole-v1: {cart:,.0f} steps/s "
          f"({ours / cart:.2f}x)")

    rows = scaling(cores)
    print(f"scaling:        time per episode, 1 worker and {cores} workers (best of several calls)")
    print(f"{'episodes':>10} {'1 worker us':>12} {f'{cores} workers us':>14} {'speed-up':>9}")
    for n, one_s, many_s in rows:
        print(f"{n:>10,} {1e6 * one_s:>12.1f} {1e6 * many_s:>14.1f} {one_s / many_s:>9.2f}")
    if args.plot:
        plot_scaling(rows, cores, args.plot)
        print(f"figure:         {args.plot}")


if __name__ == "__main__":
    main()
