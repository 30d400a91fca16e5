"""How the leaderboard's machinery grows with the number of runs (issue: reliability). Prints
numbers; asserts nothing.

Run: ``python benchmarks/bench_leaderboard.py [--seeds 30,300,3000] [--jobs 2]``. For each
number of seeds, a leaderboard of ``pso`` and ``random`` with a budget of 40 evaluations (no
baselines, references, RL agents or beta runs), in a fresh temporary directory:

* ``run``: every run computed and stored (``run_all`` on ``--jobs`` processes);
* ``load``: the same leaderboard again, every run served from the store;
* ``report``: ``write_report`` (tables, statistics, figures) on all the records.

Each phase is also given per run: flat columns mean linear growth.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from leaderboard import report
from leaderboard.plan import build_specs
from leaderboard.runner import run_all
from leaderboard.store import RunStore


def measure(seeds: int, jobs: int, root: Path) -> dict[str, float]:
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="30,300,3000", help="comma-separated numbers of seeds")
    parser.add_argument("--jobs", type=int, default=2, help="local processes for the runs (default: 2)")
    args = parser.parse_args()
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
