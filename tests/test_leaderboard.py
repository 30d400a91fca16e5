"""The leaderboard end to end: outputs, resume, failures, determinism across jobs, Dask."""

import numpy as np
import pandas as pd
import pytest

import optimizers
from leaderboard import runner
from leaderboard.cli import main
from thermal_env import GAIN_NAMES, METRIC_NAMES, MODES

from .plugin_example import CentreThenRandom

TINY = ["--seeds", "2", "--budget", "40", "--optimizers", "pso,lmpso", "--quiet"]


def runs_without_time(path):
    return pd.read_csv(path).drop(columns=["wall_time_s"])


def test_tiny_leaderboard_writes_every_output(tmp_path):
    out = tmp_path / "lb"
    assert main(["leaderboard", "--out", str(out), *TINY, "--ppo-timesteps", "2048", "--jobs", "1"]) == 0
    for name in ("runs.csv", "leaderboard.csv", "leaderboard.md", "convergence_median.csv", "convergence.png",
                 "final_costs.png", "step_nominal.png", "disturbance.png", "composite.png", "beta_sensitivity.png"):
        assert (out / name).is_file(), name
    runs = pd.read_csv(out / "runs.csv")
    for column in ("controller", "kind", "seed", "mode", "budget", "wall_time_s", "versions", "config_hash", "status",
                   *METRIC_NAMES, *(f"gain_{g}" for g in GAIN_NAMES)):
        assert column in runs.columns, column
    controllers = set(runs["controller"])
    assert {"pso", "lmpso", "lmpso[beta=1.0]", "lmpso[beta=2.0]", "ziegler_nichols", "cohen_coon", "simc", "amigo",
            "itae_setpoint", "empirical_fuzzy", "ppo_gains", "ppo_heater"} == controllers
    assert len(runs) == (4 * 2 + 6 + 2) * len(MODES)
    assert (runs["status"] == "ok").all()
    assert runs.loc[runs["kind"] == "optimizer", "budget"].eq(40).all()
    board = pd.read_csv(out / "leaderboard.csv")
    for column in ("mode", "rank", "controller", "n", "cost_median", "cost_q1", "cost_q3", "itae_median",
                   "settling_time_s_median", "overshoot_pct_median", "itae_floor_ratio", "settling_floor_ratio",
                   "reference", "p_vs_ref", "p_vs_ref_holm"):
        assert column in board.columns, column
    assert set(board["mode"]) == set(MODES)
    nominal = board[board["mode"] == "nominal"]
    assert list(nominal["rank"]) == list(range(1, len(nominal) + 1))
    assert nominal["cost_median"].is_monotonic_increasing
    assert (board["itae_floor_ratio"] >= 1).all()
    md = (out / "leaderboard.md").read_text()
    for text in ("What the paper claims", "Mode `disturbance`", "p vs LMPSO (Holm)", "Friedman", "Table 3",
                 "E: LMPSO", "![convergence](convergence.png)", "beta = 1.5"):
        assert text in md, text


def test_rerun_reproduces_runs_csv_and_resumes_after_interruption(tmp_path, monkeypatch):
    args = [*TINY, "--no-ppo", "--no-baselines", "--jobs", "1"]
    reference = tmp_path / "reference"
    assert main(["leaderboard", "--out", str(reference), *args]) == 0

    calls = []
    interrupt = [True]
    real = runner.execute_run

    def interrupted(spec, ppo_dir=None):
        calls.append(spec.key())
        if len(calls) == 3 and interrupt[0]:
            interrupt[0] = False
            raise KeyboardInterrupt  # the user presses Ctrl-C during the third run
        return real(spec, ppo_dir)

    monkeypatch.setattr(runner, "execute_run", interrupted)
    out = tmp_path / "resumed"
    with pytest.raises(KeyboardInterrupt):
        main(["leaderboard", "--out", str(out), *args])
    assert len(list((out / "store").glob("*.json"))) == 2
    calls.clear()
    assert main(["leaderboard", "--out", str(out), *args]) == 0
    assert len(calls) == 8 - 2  # the two stored runs were not run again
    pd.testing.assert_frame_equal(runs_without_time(out / "runs.csv"), runs_without_time(reference / "runs.csv"))
    assert main(["leaderboard", "--out", str(reference), *args]) == 0  # a full rerun is served from the store
    pd.testing.assert_frame_equal(runs_without_time(out / "runs.csv"), runs_without_time(reference / "runs.csv"))


class Broken(CentreThenRandom):
    name = "broken"

    def _ask(self):
        raise RuntimeError("this optimiser always fails")


def test_failed_runs_are_recorded_and_the_rest_goes_on(tmp_path):
    optimizers.register("broken", Broken)
    try:
        out = tmp_path / "lb"
        assert main(["leaderboard", "--out", str(out), "--seeds", "2", "--budget", "40", "--optimizers", "pso,broken",
                     "--no-ppo", "--no-baselines", "--jobs", "1", "--quiet"]) == 0
    finally:
        optimizers.registry._REGISTERED.clear()
    runs = pd.read_csv(out / "runs.csv")
    broken = runs[runs["controller"] == "broken"]
    assert (broken["status"] == "failed").all() and broken["error"].str.contains("always fails").all()
    assert (runs.loc[runs["controller"] == "pso", "status"] == "ok").all()
    md = (out / "leaderboard.md").read_text()
    assert "broken (2 failed)" in md and "## Failed runs" in md


def test_jobs_1_and_2_give_identical_runs(tmp_path):
    args = [*TINY, "--no-ppo", "--no-beta", "--no-baselines"]
    assert main(["leaderboard", "--out", str(tmp_path / "one"), *args, "--jobs", "1"]) == 0
    assert main(["leaderboard", "--out", str(tmp_path / "two"), *args, "--jobs", "2"]) == 0
    pd.testing.assert_frame_equal(runs_without_time(tmp_path / "one" / "runs.csv"),
                                  runs_without_time(tmp_path / "two" / "runs.csv"))


def test_dask_cluster_gives_the_local_results(tmp_path):
    distributed = pytest.importorskip("distributed")
    args = [*TINY, "--no-ppo", "--no-beta", "--no-baselines"]
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        assert main(["leaderboard", "--out", str(tmp_path / "dask"), *args, "--dask-scheduler",
                     cluster.scheduler_address]) == 0
    assert main(["leaderboard", "--out", str(tmp_path / "local"), *args, "--jobs", "1"]) == 0
    pd.testing.assert_frame_equal(runs_without_time(tmp_path / "dask" / "runs.csv"),
                                  runs_without_time(tmp_path / "local" / "runs.csv"))


def test_tune_prints_gains_and_metrics(capsys):
    import json

    assert main(["tune", "--optimizer", "pso", "--seed", "0", "--objective", "nominal", "--budget", "40", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["gains"]) == set(GAIN_NAMES) and set(out["metrics"]) == set(MODES)
    assert out["metrics"]["nominal"]["cost"] == pytest.approx(out["fun"], rel=1e-12)


@pytest.mark.parametrize("argv, message", [
    (["tune", "--optimizer", "sa"], "argument --optimizer: invalid choice: 'sa'"),
    (["tune", "--budget", "0"], "--budget must be >= 1"),
    (["tune", "--objective", "drift"], "argument --objective: invalid choice: 'drift'"),
    (["leaderboard", "--seeds", "x"], "--seeds must be"),
    (["leaderboard", "--optimizers", "pso,sa", "--quiet"], "unknown optimisers"),
    (["leaderboard", "--jobs", "0"], "--jobs must be >= 1"),
])
def test_bad_arguments_name_the_argument(capsys, argv, message):
    try:
        code = main(argv)  # a bad value: an error that names the argument, exit code 2
    except SystemExit as exit_info:  # a bad choice: argparse's usage error
        code = exit_info.code
    assert code == 2
    assert message in capsys.readouterr().err


def test_stats_helpers():
    from leaderboard import stats

    adjusted = stats.holm({"a": 0.01, "b": 0.04, "c": 0.03})
    assert adjusted == pytest.approx({"a": 0.03, "b": 0.06, "c": 0.06})
    assert stats.summarise(np.array([1.0, 2.0, np.inf]))[0] == 2.0
    assert stats.summarise(np.array([1.0, np.inf, np.inf]))[0] == np.inf


def test_robust_objective_is_the_mean_of_three_modes():
    from thermal_env import DEFAULT_GAINS, evaluate

    X = np.stack([DEFAULT_GAINS.to_array(), np.array([2.0, 0.02, 20.0, 0.1, 5.0, 1.0, 0.01, 10.0])])
    robust = runner.objective_function("robust")(X)
    for row, value in zip(X, robust, strict=True):
        expected = np.mean([evaluate(row, mode)["cost"] for mode in ("nominal", "disturbance", "composite")])
        assert value == pytest.approx(expected, rel=1e-12)


def test_tune_with_the_robust_objective(capsys):
    import json

    assert main(["tune", "--optimizer", "random", "--objective", "robust", "--budget", "20", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    metrics = out["metrics"]
    mean = np.mean([metrics[m]["cost"] for m in ("nominal", "disturbance", "composite")])
    assert out["objective"] == "robust" and out["fun"] == pytest.approx(mean, rel=1e-12)
