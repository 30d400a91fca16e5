"""``thermal-bench``: the command line of thermal-fopdt-bench."""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import sys
from pathlib import Path

import thermal_env
from thermal_env import GAIN_NAMES, MODES, GainSet
from thermal_env.gains import as_gain_array

_PROG = "thermal-bench"
#: Modules that add a subcommand of their own: each has ``add_command(subparsers)``, which adds
#: its parser and sets ``func`` (``args -> exit code``). They import their optional extras lazily,
#: so that ``thermal-bench --help`` works without them.
_COMMAND_MODULES: tuple[str, ...] = ("leaderboard.cli_identify", "leaderboard.cli_lab", "hil.cli", "leaderboard.cli_submit",
                                     "leaderboard.cli_clone")


def _parse_gains(text: str | None) -> GainSet:
    if text is None:
        return thermal_env.DEFAULT_GAINS
    path = Path(text)
    if path.suffix == ".json" or path.is_file():
        if not path.is_file():
            raise ValueError(f"--gains: no such JSON file {text!r}")
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as err:
            raise ValueError(f"--gains: {text} is not valid JSON ({err})") from None
        if isinstance(data, dict) and "gains" in data:
            data = data["gains"]
        try:
            return GainSet.from_array(as_gain_array(data))
        except (TypeError, ValueError) as err:
            raise ValueError(f"--gains: {text}: {err}") from None
    numbers = [part for part in text.replace(",", " ").split() if part]
    try:
        values = [float(part) for part in numbers]
    except ValueError:
        raise ValueError(f"--gains must be 8 numbers ({', '.join(GAIN_NAMES)}) or a JSON file, got {text!r}") from None
    if len(values) != 8:
        raise ValueError(f"--gains must be 8 numbers ({', '.join(GAIN_NAMES)}), got {len(values)}")
    try:
        return GainSet.from_array(values)
    except ValueError as err:
        raise ValueError(f"--gains: {err}") from None


def _modes(mode: str) -> tuple[str, ...]:
    return MODES if mode == "all" else (mode,)


def _process(args: argparse.Namespace):
    """The process of ``--scenario FILE`` (a :class:`thermal_env.Scenario`), or None without it."""
    if getattr(args, "scenario", None) is None:
        return None
    try:
        return thermal_env.load_scenario(Path(args.scenario))
    except (OSError, ValueError) as err:
        raise ValueError(f"--scenario: {err}") from None


def _filter_option(args: argparse.Namespace) -> float:
    value = args.derivative_filter
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"--derivative-filter must be a number of seconds >= 0, got {value!r}")
    return value


def _add_process_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", metavar="FILE",
                        help="a process file (TOML, docs/benchmark.md 'Process files') instead of the modes")
    parser.add_argument("--derivative-filter", type=float, default=0.0, metavar="S",
                        help="time constant (s) of the first-order filter on the error rate (default 0: off)")


def _format_table(rows: dict[str, dict[str, float]]) -> str:
    modes = list(rows)
    names = list(dict.fromkeys(name for metrics in rows.values() for name in metrics))
    width = max(len(name) for name in names)
    lines = [f"{'metric':<{width}}  " + "  ".join(f"{m:>14}" for m in modes)]
    for name in names:
        cells = []
        for m in modes:
            value = rows[m].get(name)
            cells.append(f"{'-':>14}" if value is None else f"{value:>14.6g}")
        lines.append(f"{name:<{width}}  " + "  ".join(cells))
    return "\n".join(lines)


def _json_safe(value):
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    return value


def cmd_evaluate(args: argparse.Namespace) -> int:
    gains = _parse_gains(args.gains)
    process, tf = _process(args), _filter_option(args)
    if process is not None and args.mode != "all":
        raise ValueError("--mode and --scenario exclude each other: give one process")
    modes = (process,) if process is not None else _modes(args.mode)
    rows = {_mode_label(mode): thermal_env.evaluate(gains, mode, derivative_filter_s=tf) for mode in modes}
    if args.json:
        print(json.dumps(_json_safe({"gains": gains.as_dict(), "metrics": rows}), indent=2))
    else:
        print("gains: " + ", ".join(f"{k}={v:.6g}" for k, v in gains.as_dict().items()))
        print(_format_table(rows))
    return 0


def cmd_train_rl(args: argparse.Namespace) -> int:
    import time

    from baselines import rl

    agents = [a.strip() for a in args.agents.split(",") if a.strip()] if args.agents else list(rl.AGENTS)
    unknown = sorted(set(agents) - set(rl.AGENTS))
    if unknown:
        raise ValueError(f"--agents: unknown agents {unknown}; valid: {sorted(rl.AGENTS)}")
    if args.jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
    recipes = [rl.tiny(a, s) if args.tiny else rl.recipe(a, s) for a in agents for s in _seed_list(args.seeds)]
    root = Path(args.out)
    why = ["--retrain" if args.retrain else rl.why_not_cached(r, root) for r in recipes]
    todo = [r for r, reason in zip(recipes, why, strict=True) if reason]
    reused = [r for r, reason in zip(recipes, why, strict=True) if not reason]
    if reused:
        print(f"reusing {len(reused)} saved agents in {root}: " + ", ".join(f"{r.name} seed {r.seed}" for r in reused),
              file=sys.stderr)
    for r, reason in zip(recipes, why, strict=True):
        if reason:
            print(f"{'would train' if args.dry_run else 'training'} {r.name} seed {r.seed}: {reason}", file=sys.stderr)
    if args.dry_run:
        return 0
    start = time.perf_counter()
    if todo:
        print(f"training {len(todo)} agents, {args.jobs} at a time", file=sys.stderr)
        try:
            rl.train_many(todo, root, jobs=args.jobs)
        except KeyboardInterrupt:
            saved = sum(rl.is_cached(r, root) for r in recipes)
            print(f"interrupted: {saved} of {len(recipes)} agents saved in {root} (an agent in training is dropped); "
                  "rerun the same command to train the rest", file=sys.stderr)
            return 130
    report = {}
    for r in recipes:
        info = json.loads((rl.agent_dir(r, root) / "training.json").read_text())
        # the curve holds each snapshot's nominal cost (a reloaded snapshot gives the same bits: tests/baselines/test_rl.py)
        costs = {int(e): c for e, c in info["curve"] if int(e) in rl.snapshot_budgets(r)}
        report[f"{r.name} seed {r.seed}"] = {"trained_now": any(r is t for t in todo), "train_seconds": info["train_seconds"],
                                            "env_steps_per_s": info["env_steps_per_s"], "nominal_cost": costs}
    if args.json:
        print(json.dumps(_json_safe(report), indent=2))
    else:
        for name, entry in report.items():
            costs = ", ".join(f"{b} episodes: {c:,.0f}" for b, c in entry["nominal_cost"].items())
            how = "trained now" if entry["trained_now"] else "saved, trained earlier"
            print(f"{name} ({how}): {entry['train_seconds']:.0f} s, {entry['env_steps_per_s']:,.0f} env steps/s; "
                  f"nominal cost {costs}")
    print(f"{len(todo)} trained in {time.perf_counter() - start:.0f} s, {len(reused)} reused", file=sys.stderr)
    return 0


def _rl_agents() -> list[str]:
    from baselines.rl import AGENTS

    return list(AGENTS)


def _seed_list(text: str, name: str = "--seeds") -> list[int]:
    """``30`` (seeds 0..29) or an explicit list ``0,3,7``; ``name`` is the argument's, for errors."""
    try:
        if "," in text:
            seeds = [int(part) for part in text.split(",") if part.strip()]
        else:
            seeds = list(range(int(text)))
    except ValueError:
        raise ValueError(f"{name} must be a count (30) or a comma-separated list (0,3,7), got {text!r}") from None
    if not seeds or min(seeds) < 0:
        raise ValueError(f"{name} must give at least one non-negative seed, got {text!r}")
    return seeds


def _mode_label(mode) -> str:
    return mode if isinstance(mode, str) else mode.name


def cmd_tune(args: argparse.Namespace) -> int:
    import optimizers

    from .kinds import objective_function

    if args.budget < 1:
        raise ValueError(f"--budget must be >= 1, got {args.budget}")
    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    if not (math.isfinite(args.noise_std) and args.noise_std >= 0.0):
        raise ValueError(f"--noise-std must be a number of degC >= 0, got {args.noise_std!r}")
    process, tf = _process(args), _filter_option(args)
    if process is not None and args.objective != "nominal":
        raise ValueError("--objective and --scenario exclude each other: the process is the objective")
    objective = process if process is not None else args.objective
    opt = optimizers.get(args.optimizer)(GainSet.bounds(process), seed=args.seed)
    if args.budget < opt.popsize:
        raise ValueError(f"--budget must be at least one batch ({opt.popsize} evaluations), got {args.budget}")
    function = objective_function(objective, derivative_filter_s=tf, noise_std_c=args.noise_std, noise_seed=args.seed)
    result = opt.minimize(function, args.budget)
    gains = GainSet.from_array(result.x)
    modes = (process,) if process is not None else MODES
    rows = {_mode_label(mode): thermal_env.evaluate(gains, mode, derivative_filter_s=tf) for mode in modes}
    label = _mode_label(objective)
    if args.json:
        extra = {"process": thermal_env.dump_scenario(process)} if process is not None else {}
        print(json.dumps(_json_safe({"optimizer": args.optimizer, "seed": args.seed, "objective": label,
                                     "budget": args.budget, "fun": result.fun, "gains": gains.as_dict(),
                                     "derivative_filter_s": tf, "noise_std_c": args.noise_std,
                                     "metrics": rows, "info": result.info, **extra}), indent=2))
    else:
        noisy = f" with {args.noise_std:g} degC sensor noise" if args.noise_std > 0 else ""
        print(f"{args.optimizer}, seed {args.seed}, {args.budget} evaluations of the {label} cost{noisy}: "
              f"best {result.fun:.6g}")
        print("gains: " + ", ".join(f"{k}={v:.6g}" for k, v in gains.as_dict().items()))
        print(_format_table(rows))
    return 0


def cmd_optimizers(args: argparse.Namespace) -> int:
    import optimizers

    names = optimizers.available()
    width = max(len(name) for name in names)
    for name in names:
        doc = (optimizers.get(name).__doc__ or "").strip().splitlines()
        print(f"{name:<{width}}  {doc[0] if doc else ''}")
    return 0


def cmd_leaderboard(args: argparse.Namespace) -> int:
    import time

    from . import report
    from .kinds.rl import RLKind
    from .store import ensure_writable

    start = time.perf_counter()
    if args.scenario is not None:
        return _process_leaderboard(args, start)
    specs, config = _leaderboard_plan(args)
    out, rl_dir = output_dirs(args)
    if args.dry_run:  # reads the store, writes nothing
        from .dry_run import print_plan

        print_plan(specs, out / "store", rl_dir)
        return 0
    ensure_writable(out, "--out")
    if any(spec.kind == RLKind.name for spec in specs):
        ensure_writable(rl_dir, "--rl-dir")
    jobs = args.jobs or (os.cpu_count() or 1)
    outcome = _run_specs(specs, out, rl_dir, jobs, args)
    if isinstance(outcome, int):
        return outcome
    files = report.write_report(outcome.records, out, config, submissions=_submissions_dir(args))
    wall = time.perf_counter() - start
    _write_timing(out / "timing.json", outcome, wall, jobs)
    print(f"{len(outcome.records)} runs ({outcome.reused} from the store, {len(outcome.failed)} failed) "
          f"-> {files['leaderboard']} in {wall:.1f} s")
    if outcome.failed:
        print(f"{len(outcome.failed)} runs failed (rerun the same command to try them again):", file=sys.stderr)
        for record in outcome.failed:
            print(f"  {record.spec.run_kind.describe(record.spec)}: {record.error}", file=sys.stderr)
        return 1
    return 0


def _run_specs(specs, out: Path, rl_dir: Path, jobs: int, args: argparse.Namespace):
    """Run ``specs`` through the store in ``out``: the runner's outcome, or the exit code of an
    interrupted or failed run (its message printed)."""
    from .runner import Interrupted, RunnerError, run_all
    from .store import RunStore

    try:
        outcome = run_all(specs, RunStore(out / "store"), jobs=jobs, dask_scheduler=args.dask_scheduler,
                          rl_dir=str(rl_dir), progress=not args.quiet)
    except Interrupted as stop:
        print(stop, file=sys.stderr)
        return 130
    except RunnerError as err:
        print(f"{_PROG} leaderboard: error: {err}", file=sys.stderr)
        return 1
    for path in outcome.corrupt:
        print(f"warning: unreadable store file moved aside to {path}; its run was run again", file=sys.stderr)
    return outcome


def _process_leaderboard(args: argparse.Namespace, start: float) -> int:
    """``leaderboard --scenario FILE``: one track on the user's process, its own report."""
    import time

    from .plan import process_specs
    from .process_report import write_process_report
    from .store import ensure_writable

    process = _process(args)
    if args.objective != "nominal" or args.quick:
        raise ValueError("--scenario runs one track on the process: --objective and --quick do not apply")
    if args.budget < 1:
        raise ValueError(f"--budget must be >= 1, got {args.budget}")
    names = [name.strip() for name in args.optimizers.split(",") if name.strip()] if args.optimizers else None
    specs = process_specs(thermal_env.dump_scenario(process), seeds=_seed_list(args.seeds or "10"), budget=args.budget,
                          optimizer_names=names, include_baselines=not args.no_baselines,
                          include_references=not args.no_references)
    out = Path(args.out) if args.out else Path(f"leaderboard-{Path(args.scenario).stem}")
    if args.dry_run:
        from .dry_run import print_plan

        print_plan(specs, out / "store", out / "rl")
        return 0
    ensure_writable(out, "--out")
    outcome = _run_specs(specs, out, out / "rl", args.jobs or (os.cpu_count() or 1), args)
    if isinstance(outcome, int):
        return outcome
    files = write_process_report(outcome.records, out, process)
    print(f"{len(outcome.records)} runs on {process.name!r} ({outcome.reused} from the store, {len(outcome.failed)} "
          f"failed) -> {files['leaderboard']} in {time.perf_counter() - start:.1f} s")
    for record in outcome.failed:
        print(f"  failed: {record.spec.run_kind.describe(record.spec)}: {record.error}", file=sys.stderr)
    return 1 if outcome.failed else 0


def _submissions_dir(args: argparse.Namespace) -> Path | None:
    """``--submissions``, or ``submissions`` for the default output (a test's --out merges none)."""
    return Path(args.submissions) if args.submissions else None if args.out else Path("submissions")


def output_dirs(args: argparse.Namespace) -> tuple[Path, Path]:
    """Where the leaderboard writes, and where it finds (or trains) the RL agents.

    ``--out`` defaults to ``results`` (the committed output), and to ``results/quick`` (ignored
    by git) with ``--quick``. The agents are those committed in ``results/rl`` whatever ``--out``
    is, except with the tiny recipes (``--quick``, ``--rl-tiny``), which get ``OUT/rl``; ``--rl-dir`` wins.
    """
    out = Path(args.out) if args.out else Path("results") / "quick" if args.quick else Path("results")
    if args.rl_dir:
        return out, Path(args.rl_dir)
    return out, out / "rl" if (args.quick or args.rl_tiny) else Path("results") / "rl"


def _leaderboard_plan(args: argparse.Namespace):
    """The runs and the report's config of ``args``, every argument validated before any work."""
    from .plan import build_specs

    seeds = _seed_list("3" if args.quick and args.seeds is None else (args.seeds or "30"))
    if args.budget < 1:
        raise ValueError(f"--budget must be >= 1, got {args.budget}")
    if args.jobs is not None and args.jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
    if args.dask_scheduler is not None and args.jobs is not None:
        raise ValueError("--jobs and --dask-scheduler exclude each other: the cluster decides the parallelism")
    long_seeds = _seed_list(args.long_seeds or ("1" if args.quick else "6"), "--long-seeds")
    robust_seeds = [] if args.robust_seeds == "0" else _seed_list(args.robust_seeds or ("2" if args.quick else "10"),
                                                                  "--robust-seeds")
    long_budget = 10 * args.budget if args.long_budget is None else args.long_budget
    best_known_budget = (3000 if args.quick else 50_000) if args.best_known_budget is None else args.best_known_budget
    for name, value in (("--long-budget", long_budget), ("--best-known-budget", best_known_budget)):
        if value < 0:
            raise ValueError(f"{name} must be >= 0 (0 leaves those runs out), got {value}")
    rl_seeds = _seed_list(args.rl_seeds or ("1" if args.quick else "5"), "--rl-seeds")
    names = [name.strip() for name in args.optimizers.split(",") if name.strip()] if args.optimizers else None
    specs = build_specs(seeds=seeds, budget=args.budget, objective=args.objective, optimizer_names=names,
                        include_baselines=not args.no_baselines, include_rl=not args.no_rl, rl_seeds=rl_seeds,
                        rl_tiny=args.quick or args.rl_tiny, score_references=not args.quick,
                        include_beta=not args.no_beta, long_seeds=long_seeds, long_budget=long_budget,
                        include_elite=not args.no_elite,
                        best_known_budget=best_known_budget, robust_seeds=robust_seeds,
                        include_references=not args.no_references)
    return specs, {"seeds": len(seeds), "budget": args.budget, "objective": args.objective,
                   "long_seeds": len(long_seeds) if long_budget else 0, "long_budget": long_budget,
                   "best_known_budget": best_known_budget, "robust_seeds": len(robust_seeds),
                   "rl_seeds": 0 if args.no_rl else len(rl_seeds)}


def _write_timing(path: Path, outcome, wall_time_s: float, jobs: int) -> None:
    """Wall times: in a file of their own, never committed (they differ on every run)."""
    per_label: dict[str, float] = {}
    for record in outcome.records:
        per_label[record.label] = per_label.get(record.label, 0.0) + float(record.wall_time_s)
    path.write_text(json.dumps({"wall_time_s": wall_time_s, "jobs": jobs, "runs": len(outcome.records),
                                "from_store": outcome.reused, "run_time_s_by_controller": per_label}, indent=2) + "\n")


def build_parser() -> argparse.ArgumentParser:
    import optimizers

    from .kinds import OBJECTIVES

    parser = argparse.ArgumentParser(prog=_PROG, description=__doc__)
    parser.add_argument("--version", action="version", version=f"%(prog)s {thermal_env.__version__} ({thermal_env.VERSION})")
    sub = parser.add_subparsers(dest="command", required=True)
    ev = sub.add_parser("evaluate", help="score a gain set in one or all modes")
    ev.add_argument("--gains", help=f"8 numbers ({' '.join(GAIN_NAMES)}) or a JSON file; default: DEFAULT_GAINS")
    ev.add_argument("--mode", default="all", choices=(*MODES, "all"), help="plant mode to evaluate (default: all)")
    ev.add_argument("--json", action="store_true", help="print JSON instead of a table")
    _add_process_options(ev)
    ev.set_defaults(func=cmd_evaluate)

    tr = sub.add_parser("train-rl", help="train (or reuse) the RL agents of baselines.rl; needs the 'rl' extra")
    tr.add_argument("--agents", help=f"comma-separated subset of the agents (default: all): {', '.join(_rl_agents())}")
    tr.add_argument("--seeds", default="5", help="training seeds: a count (default 5: seeds 0-4) or a list like 0,3")
    tr.add_argument("--jobs", type=int, default=1, help="agents trained at a time, one core each (default: 1)")
    tr.add_argument("--tiny", action="store_true", help="a few seconds of training per agent, for smoke tests")
    tr.add_argument("--out", default=str(Path("results") / "rl"), help="agent directory (default: results/rl)")
    tr.add_argument("--retrain", action="store_true", help="train even if the agent is saved for this recipe and code")
    tr.add_argument("--json", action="store_true", help="print JSON instead of lines")
    tr.add_argument("--dry-run", action="store_true", help="say which agents would be reused or trained, and why; train nothing")
    tr.set_defaults(func=cmd_train_rl)

    tu = sub.add_parser("tune", help="one optimiser run on the benchmark objective; prints the gains and metrics")
    tu.add_argument("--optimizer", default="lmpso", choices=optimizers.available(),
                    help="a registered optimiser, see 'thermal-bench optimizers' (default: lmpso)")
    tu.add_argument("--seed", type=int, default=0, help="the optimiser's seed, >= 0 (default: 0)")
    tu.add_argument("--objective", default="nominal", choices=OBJECTIVES,
                    help="a mode's cost (nominal: the paper's) or robust (mean cost over the robust track's 16 "
                         "training scenarios)")
    tu.add_argument("--budget", type=int, default=600, help="objective evaluations (default: 600, the paper's)")
    tu.add_argument("--json", action="store_true", help="print JSON instead of a table")
    _add_process_options(tu)
    tu.add_argument("--noise-std", type=float, default=0.0, metavar="DEGC",
                    help="tune under Gaussian sensor noise of this standard deviation (the same draw, from --seed, "
                         "for every candidate; default 0)")
    tu.set_defaults(func=cmd_tune)

    op = sub.add_parser("optimizers", help="list the registered optimisers, one line each")
    op.set_defaults(func=cmd_optimizers)

    lb = sub.add_parser("leaderboard", help="rank every optimiser and baseline; writes --out (default: results)")
    lb.add_argument("--out", help="output directory (default: results; results/quick with --quick)")
    lb.add_argument("--seeds", help="number of seeds (default 30; 3 with --quick) or a list like 0,3,7")
    lb.add_argument("--budget", type=int, default=600, help="evaluations per optimiser run (default: 600)")
    lb.add_argument("--objective", default="nominal", choices=OBJECTIVES,
                    help="what the main experiment's optimisers tune for: a mode or robust (default: nominal)")
    lb.add_argument("--long-budget", type=int,
                    help="evaluations of the long-budget ranking runs (default: 10x --budget; 0 leaves them out)")
    lb.add_argument("--long-seeds", help="seeds of the long-budget runs (default 6; 1 with --quick) or a list")
    lb.add_argument("--best-known-budget", type=int,
                    help="evaluations of each best-known search (default 50000; 3000 with --quick; 0 leaves them out)")
    lb.add_argument("--robust-seeds", help="seeds of the robust track's optimiser runs (default 10; 2 with --quick), "
                                           "a list, or 0 to leave them out")
    lb.add_argument("--no-references", action="store_true", help="leave out the Smith predictor and the MPC")
    lb.add_argument("--optimizers", help="comma-separated subset of optimizers.available() (default: all)")
    lb.add_argument("--jobs", type=int, help="local processes (default: all cores)")
    lb.add_argument("--dask-scheduler", help="address of a Dask scheduler, tcp://HOST:PORT (extra 'dask')")
    lb.add_argument("--quick", action="store_true",
                    help="3 seeds, tiny RL agents, no robust-track scores for the tiny agents and the model-based "
                         "references, written to results/quick (not committed): under a minute")
    lb.add_argument("--rl-seeds", help="training seeds of each RL agent (default 5; 1 with --quick) or a list")
    lb.add_argument("--rl-tiny", action="store_true", help="the RL agents' few-second recipes (tests), in OUT/rl")
    lb.add_argument("--rl-dir", help="RL agent directory (default: results/rl, the committed agents, whatever --out is; "
                                     "OUT/rl with --quick or --rl-tiny)")
    lb.add_argument("--no-rl", action="store_true", help="leave out the RL agents")
    lb.add_argument("--no-baselines", action="store_true", help="leave out the tuning rules and empirical fuzzy")
    lb.add_argument("--no-beta", action="store_true", help="leave out the Levy-index sensitivity runs")
    lb.add_argument("--no-elite", action="store_true", help="leave out the elite-pool sensitivity runs")
    lb.add_argument("--quiet", action="store_true", help="no progress bar (for CI logs)")
    lb.add_argument("--submissions", metavar="DIR", help="the folder of submission folders to merge (default: "
                    "submissions without --out; none with it; docs/submissions.md)")
    lb.add_argument("--scenario", metavar="FILE",
                    help="a leaderboard on your own process (a process file): the optimisers in the box scaled to "
                         "it, the tuning rules and the model-based references on its plant, its floors; default "
                         "--out leaderboard-<FILE's stem>, 10 seeds")
    lb.add_argument("--dry-run", action="store_true",
                    help="list which runs the store would serve and which would be computed (and why); run nothing")
    lb.set_defaults(func=cmd_leaderboard)
    for module in _COMMAND_MODULES:
        importlib.import_module(module).add_command(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as err:
        # The message names the argument (the commands prefix it, the library names its parameter);
        # no usage line: it is not a syntax error.
        print(f"{_PROG} {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{_PROG} {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
