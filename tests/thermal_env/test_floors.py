"""Physical floors (SPEC section 6): their values, and that no gain set beats them."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from thermal_env import GainSet, evaluate, physical_floor, simulate

LOWER, UPPER = GainSet.bounds()


def test_floor_values_match_spec():
    nominal = physical_floor("nominal")
    composite = physical_floor("composite")
    assert nominal["itae"] == pytest.approx(148_587, abs=1)
    assert composite["itae"] == pytest.approx(212_244, abs=1)
    # SPEC gives the continuous-time instants; our floors are the first 0.1 s sample after them.
    assert nominal["settling_time_s"] == pytest.approx(77.5)
    assert composite["settling_time_s"] == pytest.approx(97.7)
    t98 = 30 + 120 * np.log(300 / 202)
    assert nominal["settling_time_s"] - 0.1 < t98 <= nominal["settling_time_s"]
    dist = physical_floor("disturbance")
    continuous = 1.5 * (20 / 1.5) * (1 - np.exp(-30 / 120))
    assert continuous == pytest.approx(4.42, abs=5e-3)
    assert dist["peak_deviation"] == pytest.approx(1.5 * (20 / 1.5) * (1 - np.exp(-30.1 / 120)), rel=1e-12)


@settings(max_examples=60, deadline=None)
@given(gains=st.tuples(*[st.floats(float(lo), float(hi)) for lo, hi in zip(LOWER, UPPER, strict=True)]),
       mode=st.sampled_from(["nominal", "composite", "disturbance", "drift"]))
def test_no_gain_set_in_the_box_beats_the_floor(gains, mode):
    metrics = evaluate(np.array(gains), mode)
    floor = physical_floor(mode)
    assert metrics["itae"] >= floor["itae"]
    assert metrics["settling_time_s"] >= floor["settling_time_s"]


def test_settled_controller_cannot_beat_the_disturbance_floor():
    gains = GainSet(kp0=1.33, ki0=0.0111, kd0=0.0)  # SIMC PI, tau_c = tau: settled long before 400 s
    traj = simulate(gains, "disturbance")
    before = (traj.t >= 350) & (traj.t < 400)
    assert np.abs(traj.e[before]).max() < 0.05  # at steady state when the load drops
    assert traj.metrics["peak_deviation"] >= physical_floor("disturbance")["peak_deviation"] - 0.05
