"""Fixed-target measures against hand-worked values, the best-known cost, the long tracks' plan."""

import math

import numpy as np
import pandas as pd
import pytest

import optimizers
from leaderboard import plan, targets
from leaderboard.cli import main
from thermal_env import MODES


def test_runtime_is_the_first_evaluation_that_reaches_the_target():
    history = [10.0, 8.0, 8.0, 5.0, 3.0]
    assert targets.runtimes(history, [9.0, 5.0, 10.0, 1.0]).tolist() == [2.0, 4.0, 1.0, math.inf]


def test_expected_running_time_counts_the_failures_full_budgets():
    # COCO's ERT: (2 + 4 evaluations of the successes + 5 of the failure) / 2 successes
    assert targets.expected_running_time([2.0, math.inf, 4.0], [5, 5, 5]) == (5.5, 2)
    assert targets.expected_running_time([math.inf, math.inf], [5, 7]) == (math.inf, 0)
    assert targets.expected_running_time([3.0], [600]) == (3.0, 1)


def test_runtime_ecdf_is_the_share_of_pairs_reached():
    matrix = np.array([[1.0, math.inf], [3.0, 5.0]])
    assert targets.runtime_ecdf(matrix, [0, 1, 3, 4, 5, 10]).tolist() == [0.0, 0.25, 0.5, 0.5, 0.75, 0.75]


def _rows(config_hash, controller, track, objective, costs, kind="optimizer"):
    return [{"config_hash": config_hash, "controller": controller, "kind": kind, "track": track, "objective": objective,
             "seed": 0, "budget": 10, "status": "ok", "mode": mode, "cost": cost,
             **{f"gain_g{i}": float(i) for i in range(2)}} for mode, cost in costs.items()]


def test_best_known_is_the_lowest_cost_of_any_gain_set_and_ties_go_to_the_searches():
    runs = pd.DataFrame(_rows("a", "best_known[de]", "best_known", "nominal", {"nominal": 100.0, "disturbance": 300.0})
                        + _rows("b", "pso", "main", "nominal", {"nominal": 100.0, "disturbance": 200.0})
                        + _rows("c", "simc", "main", "nominal", {"nominal": 150.0, "disturbance": 250.0}, "baseline")
                        + _rows("d", "ppo_heater@600", "main", "nominal", {"nominal": 1.0, "disturbance": 1.0}, "rl"))
    known = targets.best_known(runs, ["nominal", "disturbance"]).set_index("objective")
    assert known.loc["nominal", "controller"] == "best_known[de]"  # the tie
    assert known.loc["disturbance", ["best_known_cost", "controller", "tuned_on"]].tolist() == [200.0, "pso", "nominal"]
    # the search tuned on nominal is not the disturbance objective's own search
    assert "search:best_known[de]" in known.columns and math.isnan(known.loc["disturbance", "search:best_known[de]"])
    assert targets.regret_pct(210.0, 200.0) == pytest.approx(5.0)


def test_the_robust_objective_is_the_training_mean_of_each_run():
    rows = _rows("a", "pso", "robust", "robust", {"nominal": 1.0, "disturbance": 2.0})
    for row in rows:
        row["robust_train_mean"] = 3.0
    runs = pd.DataFrame(rows + [{**r, "robust_train_mean": math.nan, "config_hash": "b"} for r in rows])
    assert targets.objective_costs(runs, "robust")["objective_cost"].tolist() == [3.0]


BOX = (np.zeros(3), np.ones(3))


def test_ipop_cmaes_restarts_with_twice_the_population_and_is_deterministic():
    def sphere(X):
        return ((X - 0.3) ** 2).sum(axis=1)

    runs = [optimizers.get("cmaes")(BOX, seed=4, restarts="ipop").minimize(sphere, 12_000)
            for _ in range(2)]
    info = runs[0].info
    assert info["restarts"] >= 1 and info["final_popsize"] == 20 * 2 ** info["restarts"]
    assert runs[0].fun == runs[1].fun and runs[0].fun < 1e-10
    plain = optimizers.get("cmaes")(BOX, seed=4).minimize(sphere, 2000)
    assert plain.info == {}  # without restarts, pycma's criteria are ignored
    with pytest.raises(ValueError, match="restarts must be None or 'ipop'"):
        optimizers.get("cmaes")(BOX, restarts="bipop")


def test_the_plan_puts_the_long_searches_first_and_covers_every_mode():
    specs = plan.build_specs(seeds=[0, 1], optimizer_names=["pso", "de"], include_baselines=False, include_rl=False,
                             include_beta=False, long_seeds=[0], long_budget=6000, best_known_budget=50_000,
                             objective="robust", robust_seeds=[0, 1, 2])
    assert [(s.kind, s.name) for s in specs[:2]] == [("reference", "smith_predictor"), ("reference", "mpc")]
    specs = specs[2:]
    tracks = [s.track for s in specs]
    assert tracks == ["best_known"] * 10 + ["long"] * 2 + ["robust"] * 6 + ["main"] * 4
    assert [s.objective for s in specs[:10:2]] == ["robust", *MODES]
    assert {s.objective for s in specs if s.track == "robust"} == {"robust"}
    assert {(s.name, s.options) for s in specs[:2]} == {("cmaes", (("restarts", "ipop"),)), ("de", ())}
    assert {s.budget for s in specs if s.track == "long"} == {6000}


@pytest.mark.parametrize("flag", ["--long-budget", "--best-known-budget"])
def test_negative_extra_budgets_are_refused(flag, capsys):
    assert main(["leaderboard", flag, "-1"]) == 2
    assert f"{flag} must be >= 0 (0 leaves those runs out), got -1" in capsys.readouterr().err
