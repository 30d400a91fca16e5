"""thermal-bench tune and leaderboard: their output, bad arguments, and the output directories."""

import pytest

from leaderboard.cli import main
from thermal_env import GAIN_NAMES, MODES


def test_tune_prints_gains_and_metrics(capsys):
    import json

    assert main(["tune", "--optimizer", "pso", "--seed", "0", "--objective", "nominal", "--budget", "40", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["gains"]) == set(GAIN_NAMES) and set(out["metrics"]) == set(MODES)
    assert out["metrics"]["nominal"]["cost"] == pytest.approx(out["fun"], rel=1e-12)


@pytest.mark.parametrize("argv, message", [
    (["tune", "--optimizer", "sa"], "argument --optimizer: invalid choice: 'sa'"),
    (["tune", "--budget", "0"], "--budget must be >= 1"),
    (["tune", "--objective", "hot"], "argument --objective: invalid choice: 'hot'"),
    (["leaderboard", "--seeds", "x"], "--seeds must be"),
    (["leaderboard", "--optimizers", "pso,sa", "--quiet"], "unknown optimisers"),
    (["leaderboard", "--jobs", "0"], "--jobs must be >= 1"),
    (["leaderboard", "--rl-seeds", "x"], "--rl-seeds must be a count"),
    (["leaderboard", "--long-seeds", "-1"], "--long-seeds must give at least one non-negative seed"),
    (["leaderboard", "--out", "pyproject.toml/x"], "--out: cannot write to 'pyproject.toml/x' (Not a directory)"),
    (["leaderboard", "--jobs", "2", "--dask-scheduler", "tcp://127.0.0.1:8786"], "--jobs and --dask-scheduler"),
])
def test_bad_arguments_name_the_argument(capsys, argv, message):
    try:
        code = main(argv)  # a bad value: an error that names the argument, exit code 2
    except SystemExit as exit_info:  # a bad choice: argparse's usage error
        code = exit_info.code
    assert code == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("argv, out, rl_dir", [
    ([], "results", "results/rl"),
    (["--out", "elsewhere"], "elsewhere", "results/rl"),  # the committed agents, not retrained in elsewhere/rl
    (["--quick"], "results/quick", "results/quick/rl"),  # never over the committed results
    (["--quick", "--out", "q"], "q", "q/rl"),
    (["--out", "t", "--rl-tiny"], "t", "t/rl"),
    (["--out", "elsewhere", "--rl-dir", "agents"], "elsewhere", "agents"),
])
def test_output_and_agent_directories(argv, out, rl_dir):
    from pathlib import Path

    from leaderboard.cli import build_parser, output_dirs

    assert output_dirs(build_parser().parse_args(["leaderboard", *argv])) == (Path(out), Path(rl_dir))


def test_quick_output_is_ignored_by_git():
    import shutil
    import subprocess

    if shutil.which("git") is None or subprocess.run(["git", "rev-parse"], capture_output=True).returncode:
        pytest.skip("not a git checkout")
    for path in ("results/quick/leaderboard.md", "results/timing.json", "results/store/x.json",
                 "results/rl/ppo_heater/seed-0.partial-77/policy.pth"):
        assert subprocess.run(["git", "check-ignore", "-q", path]).returncode == 0, path
