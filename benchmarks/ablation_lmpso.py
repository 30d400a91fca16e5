"""Does LMPSO's stagnation setting decide the leaderboard? Prints median [IQR] of the nominal cost.

Run: ``python benchmarks/ablation_lmpso.py``: 30 seeds x 600 evaluations for LMPSO with the
mutation after 3 (default), 5 and 8 flat batches and with it effectively off (100), next to IPSO.
"""

from __future__ import annotations

import numpy as np

import optimizers
from thermal_env import GainSet, evaluate_batch


def costs(name: str, seeds: range, **options) -> np.ndarray:
    objective = lambda X: evaluate_batch(X)["cost"]  # noqa: E731
    return np.array([optimizers.get(name)(GainSet.bounds(), seed=s, **options).minimize(objective, 600).fun for s in seeds])


def main() -> None:
    seeds = range(30)
    rows = [("ipso", {})] + [("lmpso", {"stagnation_iters": n}) for n in (3, 5, 8, 100)]
    for name, options in rows:
        c = costs(name, seeds, **options)
        q1, med, q3 = np.quantile(c, [0.25, 0.5, 0.75])
        label = name + (f" stagnation_iters={options['stagnation_iters']}" if options else "")
        print(f"{label:<32} median {med:>9,.0f}   IQR [{q1:,.0f}, {q3:,.0f}]")


if __name__ == "__main__":
    main()
