"""The metrics of SPEC section 5 against python-control and hand-worked values."""

import numpy as np
import pytest

from thermal_env import GainSet, evaluate, simulate
from thermal_env.spec import N_SAMPLES, SAMPLE_TIME_S

SETTLED = GainSet(kp0=1.2, ki0=0.008, kd0=15.0)  # a plain PID that settles well inside the horizon


def test_zero_controller_by_hand():
    # u = 0: y stays 0 and e = 100 at every sample, so ITAE = sum(0.1 k * 100 * 0.1) = sum(k).
    m = evaluate(np.zeros(8))
    assert m["itae"] == pytest.approx(N_SAMPLES * (N_SAMPLES - 1) / 2, rel=1e-12)
    assert m["iae"] == pytest.approx(100.0 * 0.1 * N_SAMPLES, rel=1e-12)
    assert m["ise"] == pytest.approx(100.0**2 * 0.1 * N_SAMPLES, rel=1e-12)
    assert m["isu"] == 0.0
    assert m["cost"] == m["itae"]
    assert m["overshoot_pct"] == 0.0
    assert m["settling_time_s"] == np.inf
    assert m["rise_time_s"] == np.inf


def test_integrals_match_trajectory():
    traj = simulate(SETTLED)
    m = traj.metrics
    assert m["itae"] == pytest.approx(np.sum(traj.t * np.abs(traj.e) * SAMPLE_TIME_S), rel=1e-12)
    assert m["ise"] == pytest.approx(np.sum(traj.e**2 * SAMPLE_TIME_S), rel=1e-12)
    assert m["isu"] == pytest.approx(np.sum(traj.u**2 * SAMPLE_TIME_S), rel=1e-12)
    assert m["cost"] == pytest.approx(m["itae"] + 1e-3 * m["isu"], rel=1e-15)


@pytest.mark.parametrize("gains", [SETTLED, GainSet(0.8, 0.006, 10.0, 0.03, 3.0, 0.5, 0.004, 5.0), GainSet(2.0, 0.02, 30.0)])
@pytest.mark.parametrize("mode", ["nominal", "composite"])
def test_step_metrics_match_python_control(gains, mode):
    control = pytest.importorskip("control")
    traj = simulate(gains, mode)
    info = control.step_info(traj.y, T=traj.t, yfinal=100.0, SettlingTimeThreshold=0.02, RiseTimeLimits=(0.1, 0.9))
    m = traj.metrics
    assert np.isfinite(m["settling_time_s"])
    assert m["settling_time_s"] == pytest.approx(info["SettlingTime"], abs=1e-9)
    assert m["rise_time_s"] == pytest.approx(info["RiseTime"], abs=1e-9)
    assert m["overshoot_pct"] == pytest.approx(info["Overshoot"], abs=1e-9)


def test_disturbance_metrics_by_definition():
    traj = simulate(SETTLED, "disturbance")
    m = traj.metrics
    after = traj.t >= 400.0
    assert m["peak_deviation"] == pytest.approx(np.abs(traj.e[after]).max(), rel=1e-15)
    out = np.nonzero(np.abs(traj.e[after]) > 2.0)[0]
    assert m["recovery_time_s"] == pytest.approx(traj.t[after][out[-1] + 1] - 400.0, abs=1e-9)
    before = ~after
    out = np.nonzero(np.abs(traj.e[before]) > 2.0)[0]
    assert m["settling_time_s"] == pytest.approx(traj.t[out[-1] + 1], abs=1e-9)
    assert m["overshoot_pct"] == pytest.approx(max(0.0, (traj.y[before].max() - 100.0)), abs=1e-12)


def test_metric_keys_per_mode():
    assert "peak_deviation" in evaluate(SETTLED, "disturbance")
    for mode in ("nominal", "composite", "drift"):
        assert "peak_deviation" not in evaluate(SETTLED, mode)
