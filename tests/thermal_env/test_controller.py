"""FuzzyPIDController against evaluate, against simple-pid, and evaluate_policy against evaluate."""

import numpy as np
import pytest

from thermal_env import (
    DEFAULT_GAINS,
    MODES,
    ClosedLoop,
    FuzzyPIDController,
    FuzzyPIDPolicy,
    GainSet,
    PlantParams,
    Scenario,
    evaluate,
    evaluate_policy,
    simulate,
    simulate_policy,
)
from thermal_env.spec import N_SAMPLES

TUNED = GainSet(2.8, 0.02, 29.9, 0.05, 4.0, 1.0, 0.01, 10.0)


def drive(controller: FuzzyPIDController, mode) -> dict[str, float]:
    """The benchmark plant, sample by sample, with the heater command from ``controller``."""
    plant = ClosedLoop(mode, source="heater")
    for _ in range(N_SAMPLES):
        plant.advance(1, controller(plant.y))
    return plant.metrics()


@pytest.mark.parametrize("mode", [*MODES, Scenario(PlantParams(1.2, 90.0, 17.25), load_step=-8.0, load_time_s=450.0)])
@pytest.mark.parametrize("gains", [DEFAULT_GAINS, TUNED])
def test_controller_driving_the_plant_reproduces_evaluate(gains, mode):
    got = drive(FuzzyPIDController(gains), mode)
    want = evaluate(gains, mode)
    assert got.keys() == want.keys()
    for name, value in want.items():
        assert got[name] == pytest.approx(value, rel=1e-9), name


def test_exact_engine_agrees_with_the_table_within_its_error_bound():
    table, exact = FuzzyPIDController(DEFAULT_GAINS), FuzzyPIDController(DEFAULT_GAINS, engine="exact")
    for e_n, ec_n in [(0.0, 0.0), (1.3, -0.7), (-2.9, 2.2), (3.0, 3.0), (0.51, 0.49)]:
        np.testing.assert_allclose(table.fuzzy(e_n, ec_n), exact.fuzzy(e_n, ec_n), atol=1e-3)
    assert table(95.0) == pytest.approx(exact(95.0), rel=1e-3)


def test_with_zero_scalings_it_is_the_pid_of_simple_pid():
    simple_pid = pytest.importorskip("simple_pid")
    kp, ki, kd = 1.1, 0.012, 6.0
    ours = FuzzyPIDController(GainSet(kp, ki, kd), sample_time_s=0.5, output_limits=(-1e9, 1e9), setpoint=70.0)
    theirs = simple_pid.PID(kp, ki, kd, setpoint=70.0, sample_time=None, output_limits=(None, None))
    rng = np.random.default_rng(3)
    measurements = 70.0 + np.cumsum(rng.normal(0.0, 0.5, 400)) - 20.0
    for y in measurements:
        u_ours = ours(y)
        u_theirs = theirs(y, dt=0.5)
        assert abs(u_ours) < 1e9  # never saturated: anti-windup never acts
        assert u_ours == pytest.approx(u_theirs, rel=1e-9, abs=1e-9)
    assert (ours.kp, ours.ki, ours.kd) == (kp, ki, kd)  # the fuzzy corrections are scaled by zero


def test_anti_windup_holds_the_integral_while_saturated():
    controller = FuzzyPIDController(GainSet(1.0, 0.1, 0.0), output_limits=(0.0, 10.0))
    for _ in range(50):
        assert controller(0.0) == 10.0  # e = 100: saturated and pushing on
    assert controller.integral == 0.0
    controller.reset()
    assert controller.integral == 0.0 and controller.last_output is None


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"sample_time_s": 0.0}, "sample_time_s must be a finite number > 0"),
        ({"output_limits": (5.0, 5.0)}, "output_limits must be"),
        ({"setpoint": np.nan}, "setpoint must be a finite number"),
        ({"engine": "fast"}, "engine must be one of"),
        ({"gains": [1, 2]}, r"shape \(8,\)"),
    ],
)
def test_bad_arguments_name_the_parameter(kwargs, message):
    with pytest.raises(ValueError, match=message):
        FuzzyPIDController(**kwargs)


@pytest.mark.parametrize("mode", MODES)
def test_evaluate_policy_reproduces_evaluate_for_the_fuzzy_policy(mode):
    for gains in (DEFAULT_GAINS, TUNED):
        assert evaluate_policy(FuzzyPIDPolicy(gains), mode, gains=gains) == evaluate(gains, mode)


def test_evaluate_policy_takes_plain_callables_and_calls_reset():
    class Bang:
        resets = 0

        def reset(self):
            self.resets += 1

        def __call__(self, obs):
            return np.array([1.0 if obs[0] > 0 else -1.0], dtype=np.float32)

    bang = Bang()
    metrics = evaluate_policy(bang, "composite", action_type="heater", control_interval_s=1.0)
    assert bang.resets == 1 and np.isfinite(metrics["cost"]) and "peak_deviation" not in metrics
    with pytest.raises(ValueError, match="policy must be callable"):
        evaluate_policy(42)


def test_simulate_policy_records_what_simulate_records():
    traj = simulate_policy(FuzzyPIDPolicy(TUNED), "disturbance", gains=TUNED)
    reference = simulate(TUNED, "disturbance")
    for name in ("t", "y", "u", "e", "kp", "ki", "kd"):
        assert np.array_equal(getattr(traj, name), getattr(reference, name)), name
    assert traj.metrics == reference.metrics

    def heater(obs):
        return np.array([0.2], dtype=np.float32)  # 120 heater units, held

    traj = simulate_policy(heater, "nominal", action_type="heater", control_interval_s=1.0)
    assert np.allclose(traj.u, 120.0) and traj.metrics == evaluate_policy(heater, "nominal", action_type="heater",
                                                                           control_interval_s=1.0)
