"""Steps per second of the native vector env against Gymnasium's SyncVectorEnv, in one run.

    python benchmarks/bench_vector_env.py [--num-envs 64] [--repeats 5]

Both run ``ThermalFOPDT-v0`` with the heater action at a 1 s control interval (the RL set-up)
and random actions; the figure is env steps (one per env and call) per second, best of the
repeats, the two interleaved so that a noisy neighbour hits both alike.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import thermal_env  # noqa: F401  (registers the env)


def steps_per_s(mode: str, num_envs: int, calls: int, observation: str) -> float:
    env = gym.make_vec("ThermalFOPDT-v0", num_envs=num_envs, vectorization_mode=mode, action_type="heater",
                       control_interval_s=1.0, observation=observation)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (calls, num_envs, 1)).astype(np.float32)
    start = time.perf_counter()
    for a in actions:
        env.step(a)
    elapsed = time.perf_counter() - start
    env.close()
    return calls * num_envs / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    for observation in ("default", "markov"):
        best = {"vector_entry_point": 0.0, "sync": 0.0}
        for _ in range(args.repeats):
            for mode, calls in (("vector_entry_point", 2000), ("sync", 200)):
                best[mode] = max(best[mode], steps_per_s(mode, args.num_envs, calls, observation))
        ratio = best["vector_entry_point"] / best["sync"]
        print(f"N = {args.num_envs}, observation {observation}: native {best['vector_entry_point']:,.0f} steps/s, "
              f"SyncVectorEnv {best['sync']:,.0f} steps/s: {ratio:.1f}x")


if __name__ == "__main__":
    main()
