"""Smoke checks: the benchmark scripts still run (at a tiny size); they print numbers, never timed here."""

import importlib.util
import sys
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def _script(name: str):
    spec = importlib.util.spec_from_file_location(f"_bench_{name}", BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bench_leaderboard_runs_at_a_tiny_size(monkeypatch, capsys):
    bench = _script("bench_leaderboard")
    monkeypatch.setattr(sys, "argv", ["bench_leaderboard.py", "--seeds", "2", "--jobs", "1"])
    bench.main()
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1].split()[:2] == ["2", "4"]  # 2 seeds of pso and random: 4 runs, each computed, reloaded, reported
