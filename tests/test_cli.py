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
    with pytest.raises(SystemExit):
        main(["evaluate", "--gains", gains])
    assert message in capsys.readouterr().err


def test_json_file_with_unknown_key(tmp_path, capsys):
    path = tmp_path / "g.json"
    path.write_text(json.dumps({"kp0": 1, "ki0": 0, "kd0": 0, "kz": 3}))
    with pytest.raises(SystemExit):
        main(["evaluate", "--gains", str(path)])
    assert "unknown keys ['kz']" in capsys.readouterr().err
    path.write_text(json.dumps([1, 0.01, 10, 0, 0, 0, 0, 0]))
    assert main(["evaluate", "--gains", str(path), "--mode", "nominal"]) == 0
