"""``thermal-bench submit`` and ``thermal-bench verify``: score an outside optimiser, check a submission.

``submit MODULE:CLASS`` (or a plug-in's name) runs the optimiser on the leaderboard's main, long
and robust tracks with the leaderboard's own plan (``cli._leaderboard_plan``: the standard seeds
and budgets, or those given), runner and store, and writes ``submissions/<name>/``
(``leaderboard.submissions``). ``verify submissions/<name>`` re-runs a seeded sample of its runs
(``leaderboard.verify``). ``docs/submissions.md`` is the checklist.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

__all__ = ["add_command", "cmd_submit", "cmd_verify"]


def add_command(subparsers: argparse._SubParsersAction) -> None:
    """Add ``submit`` and ``verify`` to the ``thermal-bench`` subcommands."""
    sub = subparsers.add_parser(
        "submit", help="score an outside optimiser on the main, long and robust tracks; writes submissions/<name>/",
        description="Run an optimiser (a subclass of optimizers.Optimizer) on the leaderboard's main, long and "
                    "robust tracks with the standard seeds and budgets, through the leaderboard's runner and "
                    "store (an interrupted submit resumes), and write submissions/<name>/ (docs/submissions.md).")
    sub.add_argument("target", help="MODULE:CLASS (imported from the current directory or an installed package) or "
                                    "an installed optimiser plug-in's name")
    sub.add_argument("--out", default="submissions", help="the folder of submissions (default: submissions)")
    sub.add_argument("--seeds", help="main-track seeds: a count or a list (default: the leaderboard's, 30)")
    sub.add_argument("--budget", type=int, default=600, help="evaluations per run (default: the leaderboard's, 600)")
    sub.add_argument("--long-seeds", help="long-track seeds (default: the leaderboard's, 6)")
    sub.add_argument("--long-budget", type=int, help="long-track evaluations (default: 10x --budget; 0: no long track)")
    sub.add_argument("--robust-seeds", help="robust-track seeds (default: the leaderboard's, 10; 0: no robust track)")
    sub.add_argument("--jobs", type=int, help="local processes (default: all cores)")
    sub.add_argument("--quiet", action="store_true", help="no progress bar")
    sub.set_defaults(func=cmd_submit)

    ver = subparsers.add_parser(
        "verify", help="re-run a sample of a submission's runs and check that they reproduce",
        description="Re-run a seeded sample of a submission's runs and compare them with its record: to the bit on "
                    "the recorded kind of machine, within 1e-9 relative elsewhere. Exit 0 when every run "
                    "reproduces, 1 naming the runs that do not.")
    ver.add_argument("directory", help="the submission's folder, submissions/<name>")
    group = ver.add_mutually_exclusive_group()
    group.add_argument("--sample", type=int, default=5, metavar="N", help="runs to re-run (default: 5)")
    group.add_argument("--all", action="store_true", help="re-run every run")
    ver.add_argument("--seed", type=int, default=0, help="seed of the sample's choice (default: 0)")
    ver.add_argument("--jobs", type=int, default=1, help="local processes (default: 1)")
    ver.add_argument("--quiet", action="store_true", help="no progress bar")
    ver.set_defaults(func=cmd_verify)


def _importable_here() -> None:
    # as `python -m` does: MODULE:CLASS may name a module of the current directory; spawned
    # worker processes inherit sys.path
    here = os.getcwd()
    if here not in sys.path:
        sys.path.insert(0, here)


def _plan(args: argparse.Namespace) -> list:
    """The leaderboard's own specs of one optimiser on the main, long and robust tracks."""
    from .cli import _leaderboard_plan

    plan_args = argparse.Namespace(
        quick=False, seeds=args.seeds, budget=args.budget, jobs=args.jobs, dask_scheduler=None,
        long_seeds=args.long_seeds, long_budget=args.long_budget, robust_seeds=args.robust_seeds,
        best_known_budget=0, rl_seeds=None, optimizers="lmpso", objective="nominal", no_baselines=True, no_rl=True,
        rl_tiny=False, no_beta=True, no_elite=True, no_references=True)
    specs, _ = _leaderboard_plan(plan_args)
    return specs


def cmd_submit(args: argparse.Namespace) -> int:
    from .cli import _run_specs
    from .kinds.submitted import load_optimizer
    from .store import ensure_writable
    from .submissions import submission_name, submission_specs, write_submission

    start = time.perf_counter()
    _importable_here()
    cls = load_optimizer(args.target)
    name = submission_name(cls)
    specs = submission_specs(args.target, name, _plan(args))
    out = Path(args.out) / name
    ensure_writable(out, "--out")
    jobs = args.jobs or (os.cpu_count() or 1)
    args.dask_scheduler = None
    outcome = _run_specs(specs, out, out / "rl", jobs, args)
    if isinstance(outcome, int):
        return outcome
    if outcome.failed:
        print(f"{len(outcome.failed)} of {len(specs)} runs failed (rerun the same command to try them again; "
              f"no record written):", file=sys.stderr)
        for record in outcome.failed:
            print(f"  {record.spec.run_kind.describe(record.spec)}: {record.error}", file=sys.stderr)
        return 1
    files = write_submission(out, args.target, cls, outcome.records)
    print(f"{len(specs)} runs of {name} ({outcome.reused} from the store) -> {files['record'].parent}/ in "
          f"{time.perf_counter() - start:.1f} s; check it with: thermal-bench verify {files['record'].parent}")
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    from .runner import Interrupted
    from .verify import verify

    if args.jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
    _importable_here()
    try:
        result = verify(Path(args.directory), sample=None if args.all else args.sample, seed=args.seed,
                        jobs=args.jobs, progress=not args.quiet)
    except Interrupted as stop:
        print(f"thermal-bench verify: interrupted ({stop.saved} of {stop.total} re-runs done; nothing is written)",
              file=sys.stderr)
        return 130
    print(f"{result.name}: re-ran {len(result.checked)} run(s) on {result.machine_note}")
    if result.ok:
        print(f"all {len(result.checked)} reproduce: " + ", ".join(result.checked))
        return 0
    print(f"{len(result.differing)} of {len(result.checked)} runs do not reproduce:", file=sys.stderr)
    for run, what in result.differing:
        print(f"  {run}: {what}", file=sys.stderr)
    return 1
