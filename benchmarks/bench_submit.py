"""How long ``thermal-bench submit`` takes for the worked example, track by track. Prints numbers;
asserts nothing.

Run from the repository's root: ``python benchmarks/bench_submit.py [--jobs 2] [--target MODULE:CLASS]``.
The standard plan (main 30 x 600, long 6 x 6 000, robust 10 x 600 evaluations) is submitted into
a fresh temporary folder; then printed: the wall time, the CPU time of this process and its
workers, the load average (the machine may be shared), and each track's summed run time (each
run's own wall time, from the store: the share each track takes).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from leaderboard.cli import main


def _cpu_s() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def run(target: str, jobs: int) -> None:
    with tempfile.TemporaryDirectory(prefix="bench-submit-") as tmp:
        start_wall, start_cpu, load = time.perf_counter(), _cpu_s(), os.getloadavg()[0]
        code = main(["submit", target, "--out", tmp, "--jobs", str(jobs), "--quiet"])
        wall, cpu = time.perf_counter() - start_wall, _cpu_s() - start_cpu
        per_track, runs = defaultdict(float), defaultdict(int)
        for path in Path(tmp).glob("*/store/*.json"):
            record = json.loads(path.read_text())
            per_track[record["spec"]["track"]] += record["wall_time_s"]
            runs[record["spec"]["track"]] += 1
    print(f"exit {code}; wall {wall:.1f} s on --jobs {jobs}; CPU {cpu:.1f} s; load average at the start {load:.1f} "
          f"on {os.cpu_count()} cores")
    total = sum(per_track.values())
    for track, seconds in sorted(per_track.items()):
        print(f"  {track:>7}: {runs[track]:>3} runs, {seconds:7.1f} s of run time ({100 * seconds / total:.0f} %)")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target", default="examples.submission_example.one_plus_one_es:OnePlusOneES")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    run(args.target, args.jobs)
