"""Print the saved DAgger clones' numbers (docs/baselines.md, "Cloned bounds"): per clone and seed,
the nominal cost over the DAgger iterations, the cost and ITAE / floor in every mode, the
training's wall and CPU time, the expert's cost in the agent's env and how often its label clipped.

    python benchmarks/clone_bounds.py [--root results/rl] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default=str(Path("results") / "rl"), help="clone directory (default: results/rl)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of lines")
    args = parser.parse_args(argv)
    from baselines import clone, rl
    from thermal_env import MODES, physical_floor

    floors = {mode: physical_floor(mode)["itae"] for mode in MODES}
    rows = []
    for name in clone.CLONES:
        for seed in clone.SEEDS:
            r = clone.recipe(name, seed)
            if not (clone.clone_dir(r, args.root) / "policy.pth").is_file():
                continue
            agent = clone.load(r, root=args.root)
            metrics = rl.evaluate_agent_many(agent, MODES)
            info = agent.info
            rows.append({"clone": name, "seed": seed, "current": clone.is_cached(r, args.root),
                         "curve": [round(p["itae_over_floor"], 4) for p in info["curve"]],
                         "cost": {m: x["cost"] for m, x in zip(MODES, metrics, strict=True)},
                         "itae_over_floor": {m: x["itae"] / floors[m] for m, x in zip(MODES, metrics, strict=True)},
                         "train_seconds": info["train_seconds"], "cpu_seconds": info.get("cpu_seconds", float("nan")),
                         "expert_cost": info["expert_cost"], "clip_fraction": info["clip_fraction"]})
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    for row in rows:
        modes = ", ".join(f"{m} {row['cost'][m]:,.0f} ({row['itae_over_floor'][m]:.3f}x)" for m in MODES)
        print(f"{row['clone']} seed {row['seed']}{'' if row['current'] else ' (stale key)'}: "
              f"ITAE/floor by iteration {row['curve']}; {modes}; {row['train_seconds']:.0f} s wall, "
              f"{row['cpu_seconds']:.0f} s CPU; expert {row['expert_cost']:,.0f}; clipped {row['clip_fraction']}")
    for name, (expert, _) in clone.CLONES.items():
        cells = [f"{m} {c:,.0f} ({x:.3f}x)" for m, (c, x) in _expert_in_env(name, floors).items()]
        print(f"{name}'s expert ({expert}) in the agent's env: {', '.join(cells)}")
    for name in clone.CLONES:
        of = [row for row in rows if row["clone"] == name]
        if of:
            nominal = np.array([row["itae_over_floor"]["nominal"] for row in of])
            print(f"{name}: nominal ITAE / floor median {np.median(nominal):.3f} [{nominal.min():.3f}, {nominal.max():.3f}] "
                  f"over {len(of)} seeds; CPU s median {np.median([row['cpu_seconds'] for row in of]):.0f}")
    return 0


def _expert_in_env(name: str, floors: dict[str, float]) -> dict[str, tuple[float, float]]:
    """The clone's expert driving the agent's env itself (at the env's decisions: the MPC moving once
    per decision, the fuzzy expert clipped to the agent's box): its cost and ITAE / floor in every mode."""
    from baselines import clone
    from thermal_env import evaluate_policy

    r = clone.recipe(name)
    expert = clone.make_expert(r) if r.expert == "fuzzy" else None
    out = {}
    for mode in floors:
        if expert is None:  # the clone's own MPC expert (one lane): fresh for each episode
            mpc = clone.make_expert(dataclasses.replace(r, lanes=1))
            policy = mpc.policies[0]
        else:
            policy = lambda obs: expert.label(np.asarray(obs)[None])[0]  # noqa: E731
        metrics = evaluate_policy(policy, mode, config=r.env_config)
        out[mode] = (metrics["cost"], metrics["itae"] / floors[mode])
    return out


if __name__ == "__main__":
    sys.exit(main())
