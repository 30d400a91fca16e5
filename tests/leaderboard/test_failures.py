"""Failed runs are recorded and the rest goes on; a corrupt store file is moved aside and run again."""

import pandas as pd

import optimizers
from leaderboard.cli import main

from ..plugin_example import CentreThenRandom
from .options import MAIN_ONLY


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
