"""How the leaderboard's machinery grows with the number of runs (issue: reliability). Prints
numbers; asserts nothing.

Run: ``python benchmarks/bench_leaderboard.py [--seeds 30,300,3000] [--jobs 2]``. For each
number of seeds, a leaderboard of ``pso`` and ``random`` with a budget of 40 evaluations (no
baselines, references, RL agents or beta runs), in a fresh temporary directory:

* ``run``: every run computed and stored (``run_all`` on ``--jobs`` processes);
* ``load``: the same leaderboard again, every run served from the store;
* ``report``: ``write_report`` (tables, statistics, figures) on all the records.

Each phase is also given per run: flat columns mean linear growth.

``python benchmarks/bench_leaderboard.py --phases [--out results] [--repeat 3]``: the default
``thermal-bench leaderboard --quiet`` served from the store in ``--out`` (every run stored, or it
computes them), each time in a fresh process, with the wall time of each phase: the imports, the
plan, the runs' keys, reading the store, and the report's sections (the statistics, the figures,
the page, the archive). It writes ``--out`` as the command does; prints the best total of the
repeats and each repeat's phases, and the process's CPU time.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def measure(seeds: int, jobs: int, root: Path) -> dict[str, float]:
    # imported here: --phases times the imports in a fresh process
    from leaderboard import report
    from leaderboard.plan import build_specs
    from leaderboard.runner import run_all
    from leaderboard.store import RunStore

    specs = build_specs(seeds=list(range(seeds)), budget=40, optimizer_names=["pso", "random"],
                        include_baselines=False, include_rl=False, include_beta=False,
                        include_references=False)
    store = RunStore(root / "store")
    start = time.perf_counter()
    run_all(specs, store, jobs=jobs, progress=False)
    run_s = time.perf_counter() - start
    start = time.perf_counter()
    outcome = run_all(specs, store, jobs=jobs, progress=False)
    load_s = time.perf_counter() - start
    assert outcome.reused == len(specs)
    start = time.perf_counter()
    report.write_report(outcome.records, root, {"seeds": seeds, "budget": 40, "objective": "nominal"})
    report_s = time.perf_counter() - start
    return {"runs": len(specs), "run_s": run_s, "load_s": load_s, "report_s": report_s}


#: The functions timed by ``--phases`` (module, attribute): where a rerun served by the store spends its time.
PHASES = (("leaderboard.cli", "_leaderboard_plan"), ("leaderboard.records", "RunSpec.key"),
          ("leaderboard.store", "RunStore.load"), ("leaderboard.runner", "run_all"),
          ("leaderboard.results", "runs_table"), ("leaderboard.report", "write_archive"),
          ("leaderboard.report", "comparisons"), ("leaderboard.report", "mode_table"),
          ("leaderboard.report", "_figures"), ("leaderboard.report", "_cd_figure"),
          ("leaderboard.report", "_budget_views"), ("leaderboard.report", "_robust_views"),
          ("leaderboard.rl_report", "rl_figures"), ("leaderboard.rl_report", "rl_section"),
          ("leaderboard.report", "_markdown"), ("leaderboard.html_report", "write_html"),
          ("leaderboard.report", "write_report"))


def _phases_child(out: str) -> None:
    """Run the leaderboard with :data:`PHASES` timed; print one JSON line of seconds."""
    import functools
    import importlib
    import resource

    start = time.perf_counter()
    from leaderboard import cli

    seconds = {"imports": time.perf_counter() - start}

    def timed(owner, attribute: str, label: str) -> None:
        func = getattr(owner, attribute)

        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            begin = time.perf_counter()
            try:
                return func(*args, **kwargs)
            finally:
                seconds[label] = seconds.get(label, 0.0) + time.perf_counter() - begin

        setattr(owner, attribute, wrapper)

    for module, name in PHASES:
        owner = importlib.import_module(module)
        *path, attribute = name.split(".")
        for part in path:
            owner = getattr(owner, part)
        timed(owner, attribute, f"{module.rpartition('.')[2]}.{name}")
    code = cli.main(["leaderboard", "--quiet", "--out", out])
    usage = resource.getrusage(resource.RUSAGE_SELF)
    seconds.update(total=time.perf_counter() - start, cpu=usage.ru_utime + usage.ru_stime, exit=code)
    print(json.dumps(seconds))


def measure_phases(out: str, repeat: int) -> None:
    """Print the phases of ``repeat`` fresh-process runs of the leaderboard served from ``out``'s store."""
    runs = []
    for _ in range(repeat):
        done = subprocess.run([sys.executable, __file__, "--phases-child", out], capture_output=True, text=True,
                              check=True)
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    print(f"thermal-bench leaderboard --quiet --out {out}, {repeat} fresh processes: best total "
          f"{min(r['total'] for r in runs):.2f} s (CPU {min(r['cpu'] for r in runs):.2f} s)")
    names = [n for n in runs[0] if n not in ("total", "cpu", "exit")]
    print(f"{'phase (s; nested phases overlap)':<36}" + "".join(f"{f'run {i + 1}':>9}" for i in range(repeat)))
    for name in [*names, "total", "cpu"]:
        print(f"{name:<36}" + "".join(f"{r.get(name, float('nan')):>9.2f}" for r in runs))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="30,300,3000", help="comma-separated numbers of seeds")
    parser.add_argument("--jobs", type=int, default=2, help="local processes for the runs (default: 2)")
    parser.add_argument("--phases", action="store_true",
                        help="time the phases of the default leaderboard served from the store in --out")
    parser.add_argument("--out", default="results", help="with --phases: the output directory (default: results)")
    parser.add_argument("--repeat", type=int, default=3, help="with --phases: fresh processes to time (default: 3)")
    parser.add_argument("--phases-child", metavar="OUT", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.phases_child:
        _phases_child(args.phases_child)
        return
    if args.phases:
        if args.repeat < 1:
            raise SystemExit(f"--repeat must be >= 1, got {args.repeat}")
        measure_phases(args.out, args.repeat)
        return
    print(f"leaderboard machinery: pso + random, budget 40, --jobs {args.jobs}")
    print(f"{'seeds':>6} {'runs':>6} {'run s':>8} {'load s':>8} {'report s':>9} "
          f"{'run ms/run':>11} {'load ms/run':>12} {'report ms/run':>14}")
    for seeds in (int(s) for s in args.seeds.split(",")):
        with tempfile.TemporaryDirectory() as tmp:
            m = measure(seeds, args.jobs, Path(tmp))
        n = m["runs"]
        print(f"{seeds:>6} {n:>6} {m['run_s']:>8.2f} {m['load_s']:>8.2f} {m['report_s']:>9.2f} "
              f"{1e3 * m['run_s'] / n:>11.2f} {1e3 * m['load_s'] / n:>12.2f} {1e3 * m['report_s'] / n:>14.2f}",
              flush=True)


if __name__ == "__main__":
    main()
