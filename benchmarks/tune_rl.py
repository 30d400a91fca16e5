"""The RL agents' hyperparameter search, on tuning seeds that are not the committed agents' seeds.

Every agent of ``baselines.rl.AGENTS`` is trained for the optimisers' budget (600 episodes) with
each variant of its algorithm's grid, on the tuning seeds (100 and 101 for PPO; 100 for SAC,
whose trainings take seven times longer); the score of a variant is the median over tuning seeds
of the deterministic policy's nominal cost at 600 episodes. Two stages:

1. PPO: learning rate x initial log-std with minibatches of 2 000; SAC: learning rate.
2. PPO: minibatches of 256 (eight times more gradient steps per sample) x learning rate, each
   agent with its best initial log-std of stage 1.
3. PPO: rollouts of 40 steps per env (2 000 samples, five times more policy iterations) in
   minibatches of 500 x learning rate, with the same log-std.

The best variant per agent is written into ``hyperparams/<algo>.yml`` by hand
(docs/baselines.md has the table this prints).

    python benchmarks/tune_rl.py --stage 1 [--jobs 2] [--out /tmp/rl-search]
    python benchmarks/tune_rl.py --stage 2
    python benchmarks/tune_rl.py --stage 3

Writes ``results/rl/search.csv`` (one row per training; a stage adds its rows to the earlier ones').
"""

from __future__ import annotations

import argparse
import csv
import itertools
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

STAGE_1 = {
    "ppo": {"learning_rate": (3e-4, 1e-3), "log_std_init": (-1.0, -2.0)},
    "sac": {"learning_rate": (3e-4, 1e-3)},
}
STAGE_2 = {"ppo": {"batch_size": (256,), "learning_rate": (3e-4, 1e-3)}}
STAGE_3 = {"ppo": {"n_steps": (40,), "batch_size": (500,), "learning_rate": (3e-4, 1e-3)}}
STAGES = {1: STAGE_1, 2: STAGE_2, 3: STAGE_3}
TUNING_SEEDS = {"ppo": (100, 101), "sac": (100,)}
BUDGET_EPISODES = 600


def _overrides(algo: str, variant: dict) -> dict:
    from baselines import rl

    base = rl.read_hyperparams(algo, "ThermalFOPDTHeater-v0")
    policy_kwargs = dict(base.get("policy_kwargs", {}))
    out = {}
    for key, value in variant.items():
        if key == "log_std_init":
            policy_kwargs[key] = value
        else:
            out[key] = value
    if policy_kwargs:
        out["policy_kwargs"] = policy_kwargs
    return out


def _one(name: str, variant: dict, seed: int, root: str) -> dict:
    from baselines import rl

    algo = rl.AGENTS[name][0]
    recipe = rl.recipe(name, seed, BUDGET_EPISODES, overrides=_overrides(algo, variant))
    label = ",".join(f"{k}={v:g}" for k, v in variant.items())
    info = rl.train(recipe, Path(root) / label)
    return {"agent": name, "variant": label, "seed": seed, "cost_600": info["curve"][-1][1],
            "train_seconds": round(info["train_seconds"], 1), "env_steps_per_s": round(info["env_steps_per_s"])}


def _variants(grid: dict) -> list[dict]:
    return [dict(zip(grid, values, strict=True)) for values in itertools.product(*grid.values())]


def _best_log_std(rows: list[dict], agent: str) -> float:
    """The initial log-std of ``agent``'s best stage-1 variant (median over tuning seeds)."""
    scores = {}
    for r in rows:
        if r["agent"] == agent and int(r["stage"]) == 1:
            scores.setdefault(r["variant"], []).append(float(r["cost_600"]))
    best = min(scores, key=lambda v: np.median(scores[v]))
    return float(dict(part.split("=") for part in best.split(","))["log_std_init"])


def _tasks(stage: int, previous: list[dict]) -> list[tuple[str, dict, int]]:
    from baselines import rl

    tasks = []
    for algo in ("sac", "ppo"):  # the long trainings first, so that they do not finish last
        grid = STAGES[stage].get(algo)
        if grid is None:
            continue
        for name in (n for n, (a, _) in rl.AGENTS.items() if a == algo):
            variants = _variants(grid)
            if stage > 1:
                variants = [{**v, "log_std_init": _best_log_std(previous, name)} for v in variants]
            tasks += [(name, v, s) for v in variants for s in TUNING_SEEDS[algo]]
    return tasks


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stage", type=int, choices=tuple(STAGES), default=1)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default="/tmp/rl-search", help="where the searched agents are saved (not committed)")
    parser.add_argument("--csv", default=str(Path("results") / "rl" / "search.csv"))
    args = parser.parse_args(argv)
    path = Path(args.csv)
    previous = list(csv.DictReader(path.open())) if args.stage > 1 else []
    tasks = _tasks(args.stage, previous)
    rows = []
    start = time.perf_counter()
    with ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(_one, name, variant, seed, args.out) for name, variant, seed in tasks]
        for future in as_completed(futures):
            rows.append({"stage": args.stage, **future.result()})
            print(rows[-1], flush=True)
    print(f"{len(rows)} trainings in {time.perf_counter() - start:.0f} s")
    rows = [r for r in previous if int(r["stage"]) != args.stage] + rows
    rows.sort(key=lambda r: (r["agent"], int(r["stage"]), r["variant"], int(r["seed"])))
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print("\n| agent | stage | variant | nominal cost at 600 episodes, per tuning seed | median |\n|---|---|---|---|---|")
    for (agent, stage, variant), group in itertools.groupby(rows, key=lambda r: (r["agent"], r["stage"], r["variant"])):
        costs = [float(r["cost_600"]) for r in group]
        print(f"| {agent} | {stage} | {variant} | {' / '.join(f'{c:,.0f}' for c in costs)} | {np.median(costs):,.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
