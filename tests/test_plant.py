"""The plant against the closed-form FOPDT step response and python-control."""

import numpy as np
import pytest

from thermal_env.floors import open_loop_response
from thermal_env.spec import COMPOSITE_PLANT, N_SAMPLES, NOMINAL_PLANT, SAMPLE_TIME_S, mode_profile


@pytest.mark.parametrize("mode, plant", [("nominal", NOMINAL_PLANT), ("composite", COMPOSITE_PLANT)])
def test_step_response_equals_closed_form(mode, plant):
    u0 = 50.0
    t = np.arange(N_SAMPLES) * SAMPLE_TIME_S
    rise = 1 - np.exp(-(t - plant.dead_time_s) / plant.time_constant_s)
    expected = np.where(t >= plant.dead_time_s, plant.gain * u0 * rise, 0.0)
    np.testing.assert_allclose(open_loop_response(mode, u0), expected, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("plant, mode", [(NOMINAL_PLANT, "nominal"), (COMPOSITE_PLANT, "composite")])
def test_zoh_coefficients_match_python_control(plant, mode):
    control = pytest.importorskip("control")
    discrete = control.sample_system(control.tf([plant.gain], [plant.time_constant_s, 1.0]), SAMPLE_TIME_S, method="zoh")
    num = np.atleast_1d(np.squeeze(discrete.num[0][0]))
    den = np.atleast_1d(np.squeeze(discrete.den[0][0]))
    p = mode_profile(mode)
    assert p.a[0] == pytest.approx(-den[-1] / den[0], rel=1e-12)
    assert p.b[0] == pytest.approx(num[-1] / den[0], rel=1e-9)
    assert p.delay_samples == 300


def test_drift_coefficients_follow_spec():
    p = mode_profile("drift")
    t = np.arange(N_SAMPLES) * SAMPLE_TIME_S
    a = np.exp(-SAMPLE_TIME_S / (120.0 + 30.0 * t / 1000.0))
    np.testing.assert_allclose(p.a, a, rtol=1e-15)
    np.testing.assert_allclose(p.b, (1.5 - 0.15 * t / 1000.0) * (1 - a), rtol=1e-15)


def test_disturbance_is_twenty_percent_load_loss_from_400_s():
    w = mode_profile("disturbance").w
    assert np.all(w[:4000] == 0.0)
    np.testing.assert_allclose(w[4000:], -0.2 * 100.0 / 1.5)


def test_unknown_mode_is_rejected():
    with pytest.raises(ValueError, match="mode must be one of"):
        mode_profile("hot")
