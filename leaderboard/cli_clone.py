"""``thermal-bench train-clone``: train (or reuse) the DAgger clones of ``baselines.clone`` ahead of a leaderboard."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_command(subparsers: argparse._SubParsersAction) -> None:
    """Add ``train-clone`` to the ``thermal-bench`` subcommands."""
    parser = subparsers.add_parser(
        "train-clone", help="train (or reuse) the DAgger clones of baselines.clone; needs the 'rl' extra",
        description="Train the agents' policy class by DAgger to imitate the MPC (heater) and the best-known tuned "
                    "fuzzy PID (gains interfaces), on the agents' observation and env (docs/baselines.md, "
                    "'Cloned bounds'); a clone saved for its current key is reused.")
    parser.add_argument("--clones", help="comma-separated subset (default: all): clone_mpc_heater, "
                                         "clone_fuzzy_gains_residual, clone_fuzzy_gains_wide")
    parser.add_argument("--seeds", default="5", help="seeds: a count (default 5: seeds 0-4) or a list like 0,3")
    parser.add_argument("--jobs", type=int, default=1, help="clones trained at a time, one core each (default: 1)")
    parser.add_argument("--tiny", action="store_true", help="a few seconds of training per clone, for smoke tests")
    parser.add_argument("--out", default=str(Path("results") / "rl"), help="clone directory (default: results/rl)")
    parser.add_argument("--retrain", action="store_true", help="train even if the clone is saved for its key")
    parser.add_argument("--json", action="store_true", help="print JSON instead of lines")
    parser.add_argument("--dry-run", action="store_true", help="say which clones would be reused or trained, and why")
    parser.set_defaults(func=cmd_train_clone)


def _seeds(text: str) -> list[int]:
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--seeds must be a count or a comma-separated list of integers >= 0, got {text!r}") from None
    if len(values) == 1 and "," not in text:
        if values[0] < 1:
            raise ValueError(f"--seeds must be a count >= 1 or a list of seeds, got {text!r}")
        return list(range(values[0]))
    if not values or min(values) < 0:
        raise ValueError(f"--seeds must list integers >= 0, got {text!r}")
    return values


def cmd_train_clone(args: argparse.Namespace) -> int:
    from baselines import clone

    names = [n.strip() for n in args.clones.split(",")] if args.clones else list(clone.CLONES)
    unknown = [n for n in names if n not in clone.CLONES]
    if unknown:
        raise ValueError(f"--clones: unknown {unknown}; available: {', '.join(clone.CLONES)}")
    if args.jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
    make = clone.tiny if args.tiny else clone.recipe
    recipes = [make(name, seed) for name in names for seed in _seeds(args.seeds)]
    root = Path(args.out)
    # recipes hold a dict (policy_kwargs): keyed by position, not hashed
    reasons = [("--retrain" if args.retrain else clone.why_not_cached(r, root)) for r in recipes]
    todo = [r for r, why in zip(recipes, reasons, strict=True) if why]
    if args.dry_run:
        rows = [{"clone": r.name, "seed": r.seed, "action": "train" if why else "reuse", "why": why}
                for r, why in zip(recipes, reasons, strict=True)]
        if args.json:
            print(json.dumps(rows, indent=2))
        else:
            for row in rows:
                print(f"{row['clone']} seed {row['seed']}: {row['action']}" + (f" ({row['why']})" if row["why"] else ""))
            print(f"{len(recipes) - len(todo)} of {len(recipes)} clones reused, {len(todo)} to train")
        return 0
    try:
        infos = clone.train_many(todo, root, jobs=args.jobs, progress=not args.json and args.jobs <= 1)
    except KeyboardInterrupt:
        print("thermal-bench train-clone: interrupted; the clones finished so far are saved", flush=True)
        return 130
    trained = {(r.name, r.seed): info for r, info in zip(todo, infos, strict=True)}
    rows = []
    for r in recipes:
        info = trained.get((r.name, r.seed)) or json.loads((clone.clone_dir(r, root) / "training.json").read_text())
        last = info["curve"][-1]
        rows.append({"clone": r.name, "seed": r.seed, "trained": (r.name, r.seed) in trained,
                     "train_seconds": info["train_seconds"],
                     "nominal_cost": last["cost"], "itae_over_floor": last["itae_over_floor"],
                     "expert_cost": info["expert_cost"], "clip_fraction": info["clip_fraction"]})
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for row in rows:
            print(f"{row['clone']} seed {row['seed']}: {'trained' if row['trained'] else 'reused'} "
                  f"({row['train_seconds']:.0f} s), nominal cost {row['nominal_cost']:,.0f} "
                  f"({row['itae_over_floor']:.3f}x the ITAE floor; expert {row['expert_cost']:,.0f})")
    return 0
