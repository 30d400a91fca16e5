"""The Smith predictor and the MPC against known results on the nominal plant."""

import math

import numpy as np
import pytest

from baselines.model_based import HeaterPolicy, LinearMPC, MPCSettings, SmithPredictor, reference_policy
from thermal_env import NOMINAL_PLANT, evaluate_policy, physical_floor, simulate_policy
from thermal_env.spec import SAMPLE_TIME_S


def test_smith_predictor_on_the_nominal_plant_is_the_delay_free_pi_loop_delayed():
    # With the model exact and the heater unsaturated (set-point 20: u starts at Kc 20 = 160), the
    # predictor's feedback is the delay-free model's output: u is the delay-free loop's, y its delayed.
    setpoint, n = 20.0, 6000
    p = NOMINAL_PLANT
    a = math.exp(-SAMPLE_TIME_S / p.time_constant_s)
    b = p.gain * (1 - a)
    d = round(p.dead_time_s / SAMPLE_TIME_S)
    smith = SmithPredictor(setpoint=setpoint)
    y, u_sp, y_sp = 0.0, [], []
    for k in range(n):
        y_sp.append(y)
        u_sp.append(smith(y))
        y = a * y + b * (u_sp[k - d] if k >= d else 0.0)
    # the delay-free loop with the same PI, by hand
    y0, integral, u0, y0s = 0.0, 0.0, [], []
    for _ in range(n):
        y0s.append(y0)
        e = setpoint - y0
        integral += e * SAMPLE_TIME_S
        u0.append(smith.kc * e + smith.ki * integral)
        y0 = a * y0 + b * u0[-1]
    assert 0.0 < min(u_sp) and max(u_sp) < 200.0  # never saturated
    np.testing.assert_allclose(u_sp, u0, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(y_sp[d:], y0s[: n - d], rtol=1e-12, atol=1e-12)
    assert smith.kc == pytest.approx(p.time_constant_s / (p.gain * 10.0)) and smith.ti_s == min(p.time_constant_s, 40.0)


def test_mpc_on_the_nominal_plant_comes_within_five_percent_of_the_floor_without_overshoot():
    policy, interval = reference_policy("mpc")
    trajectory = simulate_policy(policy, "nominal", action_type="heater", control_interval_s=interval)
    metrics = trajectory.metrics
    assert metrics["itae"] <= 1.05 * physical_floor("nominal")["itae"]
    assert metrics["overshoot_pct"] < 1.0
    assert trajectory.u.min() >= 0.0 and trajectory.u.max() <= 200.0
    assert np.isclose(trajectory.u[:10], 200.0).all()  # full heat first: the limits are active


def test_mpc_is_offset_free_under_the_load_loss():
    policy, interval = reference_policy("mpc")
    trajectory = simulate_policy(policy, "disturbance", action_type="heater", control_interval_s=interval)
    assert abs(trajectory.e[-1]) < 0.05


def test_the_mpcs_first_move_solves_the_unconstrained_least_squares_problem():
    settings = MPCSettings(prediction_steps=40, control_moves=8, move_weight=0.3)
    mpc = LinearMPC(settings=settings, output_limits=(-1e7, 1e7))
    for _ in range(5):  # some history in the model and the dead-time line
        mpc(3.0)
    mpc._observe(3.0)
    z0 = mpc._predicted_after_delay()
    free = mpc._free * z0 + mpc._load_gain * mpc._d - mpc.setpoint
    e1 = np.zeros(settings.control_moves)
    e1[0] = mpc._u_prev
    lhs = mpc._G.T @ mpc._G + settings.move_weight * mpc._D.T @ mpc._D
    expected = np.linalg.solve(lhs, -(mpc._G.T @ free) + settings.move_weight * mpc._D.T @ e1)
    assert mpc._move() == pytest.approx(expected[0], rel=1e-6)


def test_heater_policy_maps_the_command_to_the_action_box():
    class Constant:
        def reset(self):
            pass

        def __call__(self, y):
            return 150.0

    action = HeaterPolicy(Constant())(np.array([10.0, 0, 0, 0, 0], dtype=np.float32))
    assert action.dtype == np.float32 and action[0] == pytest.approx(0.5)
    assert evaluate_policy(HeaterPolicy(Constant()), "nominal", action_type="heater")["isu"] > 0


@pytest.mark.parametrize("build, message", [
    (lambda: SmithPredictor(tau_c_s=0.0), "tau_c_s must be a finite number > 0"),
    (lambda: LinearMPC(settings=MPCSettings(control_moves=0)), "control_moves"),
    (lambda: LinearMPC(settings=MPCSettings(observer_pole=1.0)), "observer_pole must be in"),
    (lambda: reference_policy("lqr"), "reference must be one of"),
])
def test_bad_settings_name_the_parameter(build, message):
    with pytest.raises(ValueError, match=message):
        build()


def test_a_reference_run_records_every_mode_the_robust_scores_and_its_responses(monkeypatch):
    from leaderboard import robust, runner
    from thermal_env import MODES, scenario_family

    small = tuple(scenario_family("perturbed", 2, 5))
    monkeypatch.setattr(robust, "training_set", lambda: small[:1])
    monkeypatch.setattr(robust, "test_set", lambda: small)
    record = runner.execute_run(runner.RunSpec("reference", "smith_predictor", "smith_predictor", robust_scores=True))
    assert record.ok, record.error
    policy, interval = reference_policy("smith_predictor")
    assert record.metrics["composite"] == evaluate_policy(policy, "composite", action_type="heater",
                                                          control_interval_s=interval)
    assert set(record.metrics) == set(MODES) and len(record.robust["test_costs"]) == 2
    assert record.robust["test_worst"] == max(record.robust["test_costs"])
    assert len(record.trajectories["nominal"]["y"]) == 10_000


def _mpc_state(mpc: LinearMPC) -> tuple:
    return mpc._y_model, mpc._d, tuple(mpc._sent), mpc._u_prev


@pytest.mark.parametrize("interval_s", [1.0, 100.0])  # a 30-interval dead-time pipeline, and none (30 s rounds to 0)
def test_an_mpc_told_its_own_move_is_unchanged_to_the_bit(interval_s):
    settings = MPCSettings(interval_s=interval_s, prediction_steps=40, control_moves=10)
    told, untold = LinearMPC(settings=settings), LinearMPC(settings=settings)
    plant_y = 0.0
    for _ in range(60):
        u = told(plant_y)
        assert untold(plant_y) == u
        told.applied(u)
        assert _mpc_state(told) == _mpc_state(untold)
        plant_y += 0.02 * (1.5 * u - plant_y)


def test_an_mpc_told_the_applied_inputs_tracks_the_plant_they_drive():
    """Another controller's inputs drive the nominal plant: told them, the MPC's model predicts the
    measurement (no innovation, no disturbance estimate); untold, it believes a load is acting."""
    rng = np.random.default_rng(0)
    a = math.exp(-1.0 / NOMINAL_PLANT.time_constant_s)
    b = NOMINAL_PLANT.gain * (1.0 - a)
    told, untold = LinearMPC(), LinearMPC()
    pipeline, y = [0.0] * 30, 0.0
    for _ in range(300):
        told(y), untold(y)
        u = float(rng.uniform(0.0, 200.0))
        told.applied(u)
        pipeline.append(u)
        y = a * y + b * pipeline.pop(0)
    assert abs(told._d) < 1e-9 and abs(told._y_model - y) < 1e-9 * max(1.0, abs(y))
    assert abs(untold._d) > 1.0


def test_the_heater_policy_tells_its_controller_the_action_mapped_as_the_env_maps_it():
    class Recorder:
        def applied(self, u):
            self.u = u

    policy = HeaterPolicy(Recorder(), heater_limits=(0.0, 200.0))
    policy.applied(np.array([0.5]))
    assert policy.controller.u == 150.0
    policy.applied(np.array([1.5]))  # clipped to the box, as the env clips it
    assert policy.controller.u == 200.0
