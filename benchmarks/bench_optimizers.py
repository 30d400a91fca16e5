"""Per-iteration overhead of each optimiser (its own ask + tell, no objective). Prints numbers.

Run: ``python benchmarks/bench_optimizers.py``. Target for the paper's three: < 50 us per
iteration with 20 particles in 8 dimensions, next to about 2 ms for one batch of the benchmark
objective (20 episodes).
"""

from __future__ import annotations

import time

import numpy as np

import optimizers


def overhead_us(name: str, iterations: int = 300, repeats: int = 15) -> float:
    """Best of ``repeats`` runs: the machine's noise only ever adds time."""
    return min(_one_run(name, iterations) for _ in range(repeats))


def _one_run(name: str, iterations: int) -> float:
    bounds = (np.zeros(8), np.ones(8))
    opt = optimizers.get(name)(bounds, seed=0, max_iter=iterations + 1)
    values = np.random.default_rng(0).random((iterations + 1, 20))
    X = opt.ask()
    opt.tell(X, values[0])
    start = time.perf_counter()
    for i in range(1, iterations + 1):
        X = opt.ask()
        opt.tell(X, values[i][: len(X)])
    elapsed = time.perf_counter() - start
    if hasattr(opt, "close"):
        opt.close()
    return elapsed / iterations * 1e6


def main() -> None:
    print(f"{'optimiser':<10} {'us / iteration (20 x 8, ask + tell)':>36}")
    for name in optimizers.available():
        slow = name in ('ngopt', 'cmaes')
        print(f"{name:<10} {overhead_us(name, 50 if slow else 300, 2 if slow else 15):>36.1f}")


if __name__ == "__main__":
    main()
