"""benchmarks/diagnose_rl.py: its variants are the committed recipe with one thing changed, and rl.train trains them."""

import dataclasses
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="the RL diagnosis needs the [rl] extra")
pytest.importorskip("yaml", reason="the RL diagnosis needs the [rl] extra")

from baselines import rl  # noqa: E402

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "diagnose_rl.py"


def _script():
    spec = importlib.util.spec_from_file_location("_diagnose_rl", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclass looks its module up
    spec.loader.exec_module(module)
    return module


def test_the_recipe_variant_is_the_committed_recipe_on_a_tuning_seed():
    d = _script()
    assert d.variant_recipe({}, 100, 600).as_dict() == rl.recipe("ppo_heater", 100, 600).as_dict()
    assert d.variant_recipe({}, 100, 600, "sac").as_dict() == rl.recipe("sac_heater", 100, 600).as_dict()


def test_a_variant_changes_only_what_it_names():
    d = _script()
    base = rl.recipe("ppo_heater", 101, 600)  # the committed heater recipe: 5 s decisions, the shaped reward
    r = d.variant_recipe({"interval_s": 1.0, "reward": "cost", "norm_obs": False, "log_std_init": -3.0}, 101, 600)
    assert r.env_config == dataclasses.replace(base.env_config, control_interval_s=1.0, reward="cost")
    assert "reward" not in r.env_kwargs() and r.env_config.pipeline_length(30.0) == 30
    assert (r.hyperparams["n_steps"], r.hyperparams["batch_size"]) == (200, 2000)  # 200 s per env, five minibatches
    assert r.hyperparams["policy_kwargs"] == {**base.hyperparams["policy_kwargs"], "log_std_init": -3.0}
    assert r.normalize == {"norm_obs": False, "norm_reward": True}
    rest = {k: v for k, v in r.hyperparams.items() if k not in ("n_steps", "batch_size", "policy_kwargs")}
    assert rest == {k: v for k, v in base.hyperparams.items() if k not in ("n_steps", "batch_size", "policy_kwargs")}
    assert d.variant_recipe({"gradient_steps": -1}, 100, 100, "sac").hyperparams["gradient_steps"] == -1


def test_stage_two_combines_the_levels_that_beat_the_recipe():
    d = _script()
    scores = {"recipe": 30.0, "reward=abs_error": 20.0, "gamma=0.99": 10.0, "gamma=0.95": 40.0, "interval=2s": 50.0,
              "interval=5s": 35.0, "norm_obs=off": 90.0, "norm_reward=off": 31.0, "log_std_init=-1": 25.0,
              "log_std_init=-3": 28.0}
    rows = [{"variant": label, "algo": "ppo", "kind": "curve", "episodes": "600", "seed": str(seed),
             "cost_over_floor": str(score)} for label, score in scores.items() for seed in d.TUNING_SEEDS]
    combos = d._combinations(rows)
    assert combos == {"reward=abs_error+gamma=0.99+log_std_init=-1": {"reward": "abs_error", "gamma": 0.99,
                                                                      "log_std_init": -1.0}}
    rows = [{**row, "cost_over_floor": "40.0"} if row["variant"] == "reward=abs_error" else row for row in rows]
    assert list(d._combinations(rows)) == ["gamma=0.99+log_std_init=-1", "reward=abs_error+gamma=0.99+log_std_init=-1"]


@pytest.mark.slow
def test_rl_train_trains_a_variant_on_its_own_interface(tmp_path):
    d = _script()
    small = rl.tiny("ppo_heater", 100)
    r = d.variant_recipe({"interval_s": 5.0, "reward": "abs_error"}, 100, 50)
    r = dataclasses.replace(r, n_envs=small.n_envs, budget_episodes=8,
                            hyperparams={**small.hyperparams, "n_steps": 50, "batch_size": 100})
    info = rl.train(r, tmp_path)
    assert info["episodes"] == 8  # stopped by its episode count, 200 steps each, not AGENT_ENVS's 1 000
    saved = json.loads((rl.agent_dir(r, tmp_path) / "config.json").read_text())
    assert saved["env_kwargs"]["control_interval_s"] == 5.0 and saved["env_kwargs"]["reward"] == "abs_error"
    agent = rl.load(r, 8, tmp_path)
    assert agent.act(np.zeros(11, dtype=np.float32)).shape == (1,)  # 5 entries and 30 s of 5 s commands


def test_the_table_has_a_row_per_variant_with_both_budgets():
    d = _script()
    rows = []
    for seed, costs in ((100, (150.0, 30.0, 20.0)), (101, (151.0, 50.0, 60.0))):
        common = {"stage": "1", "variant": "recipe", "algo": "ppo", "seed": str(seed), "budget_episodes": "3000"}
        rows += [{**common, "kind": "curve", "episodes": str(e), "cost_over_floor": str(c)}
                 for e, c in zip((0, 600, 3000), costs, strict=True)]
        rows.append({**common, "kind": "training", "episodes": "3000", "cost_over_floor": str(costs[-1]),
                     "train_seconds": "120.0"})
    line = d.table(rows).splitlines()[-1]
    assert line == "| 1 | recipe | 30.0 / 50.0 | 40.0 | 20.0 / 60.0 | 40.0 | 20.0 / 50.0 | 120 (3000), 120 (3000) |"
