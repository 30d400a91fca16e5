"""The leaderboard end to end: outputs, resume, failures, determinism across jobs, Dask."""

import json

import numpy as np
import pandas as pd
import pytest

import optimizers
import thermal_env
from leaderboard import runner, stats, tables, targets
from leaderboard.cli import main
from thermal_env import GAIN_NAMES, METRIC_NAMES, MODES

from ..plugin_example import CentreThenRandom

TINY = ["--seeds", "2", "--budget", "40", "--optimizers", "pso,lmpso", "--quiet"]
#: Leaves out the long-budget ranking, the best-known searches, the robust track and the references.
MAIN_ONLY = ["--long-budget", "0", "--best-known-budget", "0", "--robust-seeds", "0", "--no-references"]
#: The tiny leaderboard's long-budget, best-known and robust-track runs (the references are
#: tested on their own: each plays 216 episodes at Python speed).
TINY_LONG = ["--long-budget", "80", "--long-seeds", "2", "--best-known-budget", "100", "--robust-seeds", "1",
             "--no-references"]


def written_files(out):
    """Every file the report wrote (not the store, the PPO agents or timing.json), as bytes."""
    return {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file() and p.name != "timing.json"}


def test_tiny_leaderboard_writes_every_output(tmp_path):
    out = tmp_path / "lb"
    # PPO rows: tests/test_ppo.py (its agents' episodes run at Python speed)
    assert main(["leaderboard", "--out", str(out), *TINY, *TINY_LONG, "--no-rl", "--jobs", "1"]) == 0
    for name in ("runs.csv", "leaderboard.csv", "leaderboard.md", "convergence_median.csv", "convergence.png",
                 "final_costs.png", "step_nominal.png", "disturbance.png", "composite.png", "beta_sensitivity.png",
                 "best_known.csv", "runtime_ecdf.png", "robust.csv", "robust_test_costs.png", "robust_worst_case.png",
                 "cost_vs_ms.png"):
        assert (out / name).is_file(), name
    every_run = pd.read_csv(out / "runs.csv")
    tracks = every_run.drop_duplicates("config_hash")["track"].value_counts().to_dict()
    assert tracks == {"main": 2 * 2 + 6, "beta": 3 * 2, "long": 2 * 2, "best_known": 2 * len(MODES), "robust": 2}
    scored = every_run[every_run["kind"].isin(["optimizer", "baseline"]) & every_run["track"].isin(["main", "robust"])]
    assert scored[["robust_test_mean", "robust_test_cvar20", "ms", "delay_margin_s"]].notna().all().all()
    assert (scored["robust_test_cvar20"] >= scored["robust_test_mean"]).all()
    assert every_run.loc[every_run["track"] == "long", "budget"].eq(80).all()
    assert every_run.loc[every_run["track"] == "best_known", "budget"].eq(100).all()
    known = pd.read_csv(out / "best_known.csv").set_index("objective")
    assert list(known.index) == list(MODES)
    for mode in MODES:  # the lowest cost of any gain set in that mode
        gain_sets = every_run[(every_run["mode"] == mode) & every_run["kind"].isin(["optimizer", "baseline"])]
        assert known.loc[mode, "best_known_cost"] == gain_sets["cost"].min()
    runtimes = pd.read_csv(out / "runtimes.csv")  # the ERT tables can be recomputed from it
    pso = runtimes[(runtimes["controller"] == "pso") & (runtimes["track"] == "long") & (runtimes["target_factor"] == 1.5)]
    ert, hits = targets.expected_running_time(pso["runtime"].to_numpy(), pso["budget"].to_numpy())
    assert len(pso) == 2 and (pso["budget"] == 80).all()
    ert_cell = f"{tables.fmt(ert) if np.isfinite(ert) else 'inf'} ({hits}/2)"
    runs = every_run[every_run["track"].isin(["main", "beta"])]
    for column in ("controller", "kind", "seed", "mode", "budget", "versions", "config_hash", "status",
                   *METRIC_NAMES, *(f"gain_{g}" for g in GAIN_NAMES)):
        assert column in runs.columns, column
    assert "wall_time_s" not in runs.columns  # timing is in timing.json: committed files do not change on a rerun
    assert json.loads((out / "timing.json").read_text())["runs"] == len(every_run) // len(MODES)
    controllers = set(runs["controller"])
    assert {"pso", "lmpso", "lmpso[stable,beta=1.0]", "lmpso[stable,beta=1.5]", "lmpso[stable,beta=2.0]",
            "ziegler_nichols", "cohen_coon", "simc", "amigo",
            "itae_setpoint", "empirical_fuzzy"} == controllers
    assert len(runs) == (5 * 2 + 6) * len(MODES)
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
    for mode in MODES:
        rows = board[board["mode"] == mode]
        assert np.allclose(rows["regret_pct"], (rows["cost_median"] / known.loc[mode, "best_known_cost"] - 1) * 100)
        assert (rows.loc[rows["kind"].isin(["optimizer", "baseline"]), "regret_pct"] >= 0).all()
    md = (out / "leaderboard.md").read_text()
    for text in ("What the paper claims", "Mode `disturbance`", "p vs LMPSO (Wilcoxon, Holm)", "verdict (ROPE 1 %)",
                 "regret %", "## Best-known costs", "## Robust track: held-out plants", "## Stability margins",
                 "Robustness on held-out plants", "lmpso (robust-tuned)", "pso (nominal-tuned)",
                 "## Ranking at the paper's budget and at 10x", "## Fixed-target view",
                 "cost at 80 (n=2)", "ERT to 1.02x", ert_cell,
                 "Friedman", "Table 3",
                 "E: LMPSO", "![convergence](convergence.png)", "beta = 1.5"):
        assert text in md, text


def test_rerun_rewrites_every_file_byte_for_byte_and_resumes_after_interruption(tmp_path, monkeypatch, capsys):
    args = [*TINY, *MAIN_ONLY, "--no-rl", "--no-baselines", "--jobs", "1"]
    reference = tmp_path / "reference"
    assert main(["leaderboard", "--out", str(reference), *args]) == 0

    calls = []
    interrupt = [True]
    real = runner.execute_run

    def interrupted(spec, key=None, rl_dir=None, progress=False):
        calls.append(spec.key())
        if len(calls) == 3 and interrupt[0]:
            interrupt[0] = False
            raise KeyboardInterrupt  # the user presses Ctrl-C during the third run
        return real(spec, key, rl_dir, progress)

    monkeypatch.setattr(runner, "execute_run", interrupted)
    out = tmp_path / "resumed"
    assert main(["leaderboard", "--out", str(out), *args]) == 130
    assert f"interrupted: 2 of 10 runs saved in {out / 'store'}; rerun the same command to resume" in capsys.readouterr().err
    assert len(list((out / "store").glob("*.json"))) == 2
    calls.clear()
    assert main(["leaderboard", "--out", str(out), *args]) == 0
    assert len(calls) == 10 - 2  # the two stored runs were not run again
    assert written_files(out) == written_files(reference)
    first = written_files(reference)
    assert main(["leaderboard", "--out", str(reference), *args]) == 0  # a full rerun is served from the store
    assert written_files(reference) == first


class Broken(CentreThenRandom):
    name = "broken"

    def _ask(self):
        raise RuntimeError("this optimiser always fails")


def test_failed_runs_are_recorded_the_rest_goes_on_and_the_exit_code_is_1(tmp_path, capsys):
    optimizers.register("broken", Broken)
    try:
        out = tmp_path / "lb"
        assert main(["leaderboard", "--out", str(out), "--seeds", "2", "--budget", "40", "--optimizers", "pso,broken",
                     *MAIN_ONLY, "--no-rl", "--no-baselines", "--jobs", "1", "--quiet"]) == 1
    finally:
        optimizers.registry._REGISTERED.clear()
    err = capsys.readouterr().err
    assert "2 runs failed" in err and "broken seed 1: RuntimeError: this optimiser always fails" in err
    runs = pd.read_csv(out / "runs.csv")
    broken = runs[runs["controller"] == "broken"]
    assert (broken["status"] == "failed").all() and broken["error"].str.contains("always fails").all()
    assert (runs.loc[runs["controller"] == "pso", "status"] == "ok").all()
    md = (out / "leaderboard.md").read_text()
    assert "broken (2 failed)" in md and "## Failed runs" in md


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


def test_stats_helpers():
    from leaderboard import stats

    adjusted = stats.holm({"a": 0.01, "b": 0.04, "c": 0.03})
    assert adjusted == pytest.approx({"a": 0.03, "b": 0.06, "c": 0.06})
    assert stats.summarise(np.array([1.0, 2.0, np.inf]))[0] == 2.0
    assert stats.summarise(np.array([1.0, np.inf, np.inf]))[0] == np.inf


def test_robust_objective_is_the_mean_over_the_training_scenarios():
    from leaderboard import robust
    from thermal_env import DEFAULT_GAINS, evaluate

    X = np.stack([DEFAULT_GAINS.to_array(), np.array([2.0, 0.02, 20.0, 0.1, 5.0, 1.0, 0.01, 10.0])])
    values = runner.objective_function("robust")(X)
    for row, value in zip(X, values, strict=True):
        expected = np.mean([evaluate(row, scenario)["cost"] for scenario in robust.training_set()])
        assert value == pytest.approx(expected, rel=1e-12)
        assert robust.gain_set_scores(row)["train_mean"] == pytest.approx(value, rel=1e-12)


def test_tune_with_the_robust_objective(capsys):
    import json

    from leaderboard import robust
    from thermal_env import evaluate

    assert main(["tune", "--optimizer", "random", "--objective", "robust", "--budget", "20", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    gains = list(out["gains"].values())
    mean = np.mean([evaluate(gains, scenario)["cost"] for scenario in robust.training_set()])
    assert out["objective"] == "robust" and out["fun"] == pytest.approx(mean, rel=1e-12)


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


def test_a_corrupt_store_file_is_reported_and_run_again(tmp_path, capsys):
    args = ["leaderboard", "--out", str(tmp_path), "--seeds", "2", "--budget", "20", "--optimizers", "pso", *MAIN_ONLY,
            "--no-rl", "--no-baselines", "--no-beta", "--quiet", "--jobs", "1"]
    assert main(args) == 0
    before = (tmp_path / "runs.csv").read_bytes()
    stored = sorted((tmp_path / "store").glob("*.json"))
    stored[0].write_text(stored[0].read_text()[:100])  # truncated, as by a full disk
    stored[1].write_text('{"key": "another run"}')  # valid JSON, but not this run's record
    capsys.readouterr()
    assert main(args) == 0
    out, err = capsys.readouterr()
    assert "0 from the store" in out
    assert err.count("unreadable store file moved aside") == 2
    assert (tmp_path / "runs.csv").read_bytes() == before
    assert len(list((tmp_path / "store").glob("*.corrupt"))) == 2


def test_the_run_key_sees_a_code_change_of_a_plug_in_optimiser(tmp_path, monkeypatch):
    import importlib
    import sys

    from leaderboard.store import RunStore
    from thermal_env import provenance

    source = tmp_path / "my_optimiser.py"
    body = '''"""A plug-in optimiser."""
import numpy as np
from optimizers import Optimizer


class Shrinking(Optimizer):
    name = "shrinking"

    def _ask(self):
        return self.lower + SCALE * self.width * self.rng.random((self.popsize, self.dim))

    def _tell(self, X, F):
        pass
'''
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sys, "dont_write_bytecode", True)  # no stale .pyc for a file rewritten within a second
    specs = [runner.RunSpec("optimizer", "shrinking", "shrinking", seed, 40) for seed in (0, 1)]
    store = RunStore(tmp_path / "store")

    def run(text: str):
        source.write_text(text)
        provenance._code_digest.cache_clear()  # a new process would see the file afresh
        module = importlib.reload(importlib.import_module("my_optimiser"))
        optimizers.register("shrinking", module.Shrinking)
        return runner.run_all(specs, store, progress=False)

    try:
        first = run(body + "\nSCALE = 0.5\n")
        assert first.reused == 0
        documented = body.replace("A plug-in optimiser.", "A plug-in optimiser, documented.")
        assert run(documented + "\nSCALE = 0.5  # a comment\n").reused == 2  # comments and docstrings do not count
        changed = run(body + "\nSCALE = 0.25\n")
        assert changed.reused == 0  # recomputed, not served from the store
        assert [r["history"][-1] for r in changed.records] != [r["history"][-1] for r in first.records]
    finally:
        optimizers.registry._REGISTERED.clear()
        provenance._code_digest.cache_clear()


def test_the_run_key_holds_every_library_of_the_table():
    from thermal_env.provenance import LIBRARIES

    spec = runner.RunSpec("optimizer", "pso", "pso", 0, 40)
    record = runner.execute_run(spec)
    assert set(record["versions"]) == set(LIBRARIES) >= {"numpy", "numba", "scipy", "cma", "gymnasium", "nevergrad",
                                                          "pyswarms", "stable-baselines3", "torch"}
    assert record["key"] == spec.key() and len(record["code"]) == 12


def test_a_run_told_one_worker_evaluates_on_one_core(monkeypatch):
    from thermal_env import lanes

    seen = []
    real = lanes.run_batch
    monkeypatch.setattr(lanes, "run_batch", lambda *args: (seen.append(args[-1]), real(*args))[1])
    runner.execute_run(runner.RunSpec("optimizer", "pso", "pso", 0, 40), workers=1)
    assert seen and set(seen) == {1}
    monkeypatch.delenv("THERMAL_ENV_WORKERS", raising=False)
    assert runner.remote_workers() == 1  # what the pool and Dask paths pass to each run
    monkeypatch.setenv("THERMAL_ENV_WORKERS", "2")
    assert runner.remote_workers() == 2


def test_common_random_numbers_seed_s_gives_the_swarms_one_initial_population():
    bounds = thermal_env.GainSet.bounds()
    for seed in (0, 7):
        first = {name: optimizers.get(name)(bounds, seed=seed).ask() for name in ("pso", "ipso", "lmpso", "random")}
        assert all(np.array_equal(x, first["pso"]) for x in first.values())
        beta2 = optimizers.get("lmpso")(bounds, seed=seed, beta=2.0).ask()
        assert np.array_equal(beta2, first["pso"])
        de = optimizers.get("de")(bounds, seed=seed).ask()
        assert not np.array_equal(de, first["pso"])  # its own population, documented


def test_paired_comparison_effect_sizes_and_verdicts():
    rng = np.random.default_rng(0)
    reference = pd.Series(rng.normal(1000.0, 50.0, 30))
    better = reference - 30.0 + rng.normal(0.0, 5.0, 30)  # 3 % cheaper on every seed
    c = stats.paired_comparison(better, reference)
    assert c.n == 30 and c.p_value < 1e-5 and c.verdict == "better"
    assert c.median_diff_ci[0] < c.median_diff < c.median_diff_ci[1] < 0 and c.p_better == 1.0
    same = reference * (1 + rng.uniform(-0.001, 0.001, 30))  # within 0.1 %: practically equivalent
    assert stats.paired_comparison(same, reference).verdict == "equivalent"
    assert stats.paired_comparison(reference, reference).p_value == 1.0
    again = stats.paired_comparison(better, reference)
    assert again == c  # bootstrap and posterior samples are seeded
    # pairing by seed: a shuffled index changes nothing
    shuffled = better.sample(frac=1.0, random_state=1)
    assert stats.paired_comparison(shuffled, reference) == c


def test_the_family_is_holm_corrected_across_modes(tmp_path):
    assert main(["leaderboard", "--out", str(tmp_path), "--seeds", "6", "--budget", "40", "--optimizers", "pso,random,lmpso",
                 *MAIN_ONLY, "--no-rl", "--no-baselines", "--no-beta", "--quiet", "--jobs", "1"]) == 0
    board = pd.read_csv(tmp_path / "leaderboard.csv")
    rows = board[board["controller"] != "lmpso"]
    assert len(rows) == 2 * len(MODES)
    expected = stats.holm(dict(enumerate(rows["p_vs_ref"])))
    assert np.allclose(rows["p_vs_ref_holm"], [expected[i] for i in range(len(rows))])
    assert (tmp_path / "critical_difference.png").is_file()


def _claim_runs(lmpso_settling, ipso_settling):
    rows = [{"controller": name, "seed": seed, "mode": "nominal", "status": "ok", "kind": "optimizer",
             "settling_time_s": value, "itae": value, "cost": value}
            for name, values in (("lmpso", lmpso_settling), ("ipso", ipso_settling)) for seed, value in enumerate(values)]
    return pd.DataFrame(rows)


def test_claims_are_worded_by_one_rule():
    from leaderboard.claims import Claim, evaluate_claims

    faster = Claim("faster", "settling_time_s", "nominal", "lmpso", "ipso", fraction=0.1)
    impossible = Claim("far faster", "settling_time_s", "nominal", "lmpso", "ipso", fraction=0.75)
    base = np.linspace(200.0, 300.0, 20)
    verdicts = lambda runs: list(evaluate_claims(runs, (faster, impossible))["verdict"])  # noqa: E731
    assert verdicts(_claim_runs(base * 0.8, base)) == ["holds", "impossible here"]  # 0.25 x 250 s < the 77.5 s floor
    assert verdicts(_claim_runs(base * 1.2, base)) == ["contradicted", "impossible here"]
    noise = np.random.default_rng(0).normal(0.0, 1.0, 20)
    table = evaluate_claims(_claim_runs(base + noise, base), (faster,))
    assert list(table["verdict"]) == ["not detectable"]
    assert table["diff_low"].iloc[0] < 0 < table["diff_high"].iloc[0]


def test_paired_comparison_of_signed_metrics():
    # an ITAE degradation (composite minus nominal) may be negative; a zero reference has no ROPE
    rng = np.random.default_rng(3)
    reference = pd.Series(rng.normal(-500.0, 100.0, 12))
    c = stats.paired_comparison(reference - 50.0, reference)
    assert c.verdict == "better" and c.p_value < 0.01
    zero = stats.paired_comparison(pd.Series(rng.normal(0.0, 1.0, 12)), pd.Series(np.zeros(12)))
    assert zero.verdict == "undecided" and np.isnan(zero.posterior[1])


def test_stalls_are_lmpsos_levy_triggers():
    from thermal_env import evaluate_batch

    for seed in range(4):
        opt = optimizers.get("lmpso")(thermal_env.GainSet.bounds(), seed=seed)
        result = opt.minimize(lambda X: evaluate_batch(X, workers=1)["cost"], 600)
        ends = result.history[opt.popsize - 1::opt.popsize]
        last, escape = stats.convergence_measures(result.history, opt.popsize)
        triggers = result.info["levy_triggers"]
        if triggers:
            assert escape == np.mean([ends[t] < ends[t - 1] for t in triggers])
        else:
            assert np.isnan(escape)
        assert result.history[int(last) - 1] == result.fun and result.history[int(last) - 2] > result.fun


def test_the_vectorised_signed_rank_posterior_is_baycomps():
    from baycomp import SignedRankTest

    rng = np.random.default_rng(0)
    for trial in range(12):
        n = int(rng.integers(3, 31))
        a = rng.normal(100, 5, n)
        b = a + rng.normal(rng.uniform(-3, 3), 3, n)
        b[: trial % 3] = a[: trial % 3]  # ties too
        rope = 0.01 * abs(float(np.median(b)))
        expected = SignedRankTest.probs(a, b, rope=rope, nsamples=4000, random_state=trial)
        assert stats.signed_rank_posterior(a, b, rope, 4000, trial) == tuple(map(float, expected))
