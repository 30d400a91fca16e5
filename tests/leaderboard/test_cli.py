"""thermal-bench evaluate."""

import json

import pytest

from leaderboard.cli import main
from thermal_env import DEFAULT_GAINS, evaluate


def test_evaluate_json_matches_api(capsys, tmp_path):
    assert main(["evaluate", "--mode", "nominal", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["metrics"]["nominal"]["cost"] == pytest.approx(evaluate(DEFAULT_GAINS)["cost"], rel=1e-15)
    path = tmp_path / "g.json"
    path.write_text(json.dumps({"gains": DEFAULT_GAINS.as_dict()}))
    assert main(["evaluate", "--gains", str(path), "--mode", "composite", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["metrics"]["composite"]["itae"] == pytest.approx(evaluate(DEFAULT_GAINS, "composite")["itae"])


def test_evaluate_table_lists_every_mode(capsys):
    assert main(["evaluate", "--gains", "1 0.01 10 0 0 0 0 0"]) == 0
    out = capsys.readouterr().out
    for word in ("nominal", "disturbance", "composite", "drift", "settling_time_s"):
        assert word in out


@pytest.mark.parametrize("gains, message", [("1 2", "--gains must be 8 numbers"), ("1 0 0 0 0 0 0 -1", "kud must be"),
                                            ("missing.json", "no such JSON file")])
def test_bad_gains_name_the_argument(capsys, gains, message):
    assert main(["evaluate", "--gains", gains]) == 2
    err = capsys.readouterr().err
    assert message in err and "--gains" in err and "usage:" not in err


def test_json_file_errors_name_the_file_and_the_key(tmp_path, capsys):
    path = tmp_path / "g.json"
    path.write_text(json.dumps({"kp0": 1, "ki0": 0, "kd0": 0, "kz": 3}))
    assert main(["evaluate", "--gains", str(path)]) == 2
    assert "unknown keys ['kz']" in capsys.readouterr().err
    path.write_text(json.dumps({"gains": {"kp0": 1, "ki0": 0.01}}))
    assert main(["evaluate", "--gains", str(path)]) == 2
    assert f"--gains: {path}: gains is missing the keys ['kd0', 'ke', 'kec', 'kup', 'kui', 'kud']" in capsys.readouterr().err
    path.write_text("{not json")
    assert main(["evaluate", "--gains", str(path)]) == 2
    assert f"--gains: {path} is not valid JSON" in capsys.readouterr().err
    path.write_text(json.dumps([1, 0.01, 10, 0, 0, 0, 0, 0]))
    assert main(["evaluate", "--gains", str(path), "--mode", "nominal"]) == 0


def test_version_and_optimizer_listing(capsys):
    import optimizers
    import thermal_env

    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0 and thermal_env.__version__ in capsys.readouterr().out
    assert main(["optimizers"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == optimizers.available() and all(len(line.split()) > 1 for line in lines)


def test_tune_takes_objective_not_mode(capsys):
    assert main(["tune", "--optimizer", "random", "--objective", "nominal", "--budget", "20", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["objective"] == "nominal"
    with pytest.raises(SystemExit):
        main(["tune", "--mode", "nominal"])
    with pytest.raises(SystemExit):
        main(["tune", "--objective", "hot"])  # not an objective: argparse lists the choices
    assert "invalid choice" in capsys.readouterr().err
    assert main(["tune", "--optimizer", "pso", "--budget", "5"]) == 2
    assert "--budget must be at least one batch" in capsys.readouterr().err


def test_every_flag_has_help():
    from leaderboard.cli import build_parser

    parser = build_parser()
    subparsers = next(a for a in parser._actions if a.choices and isinstance(a.choices, dict)).choices
    for name, sub in subparsers.items():
        for action in sub._actions:
            assert action.help, f"{name} {action.option_strings} has no help text"


def test_ctrl_c_in_any_command_exits_130_without_a_traceback(monkeypatch, capsys):
    import thermal_env

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(thermal_env, "evaluate", interrupted)
    assert main(["evaluate", "--mode", "nominal"]) == 130
    assert capsys.readouterr().err == "thermal-bench evaluate: interrupted\n"
