"""Stability margins against a hand-worked case and against python-control on rational loops."""

import math

import control
import numpy as np
import pytest

from baselines import tuning_rules
from thermal_env import DEFAULT_GAINS, NOMINAL_PLANT, PlantParams
from thermal_env.controller import FuzzyPIDController
from thermal_env.margins import linearised_pid, loop_margins, pid_margins


def test_simc_pi_on_the_nominal_plant_matches_the_hand_worked_loop():
    # SIMC with tau_c = theta: Kc K / T = 1 / (2 theta), Ti = T, so L = exp(-theta s) / (2 theta s).
    # |L| = 1 at wc = 1 / (2 theta); phase there -90 deg - 0.5 rad; -180 deg at w = pi / (2 theta).
    gains = tuning_rules.simc()
    m = pid_margins(gains.kp0, gains.ki0, gains.kd0, NOMINAL_PLANT)
    theta = NOMINAL_PLANT.dead_time_s
    pm = 90.0 - math.degrees(0.5)
    assert m.crossover_rad_s == pytest.approx(1 / (2 * theta), rel=1e-9)
    assert m.phase_margin_deg == pytest.approx(pm, rel=1e-9)
    assert m.gain_margin == pytest.approx(math.pi, rel=1e-9)
    assert m.delay_margin_s == pytest.approx(math.radians(pm) * 2 * theta, rel=1e-9)
    assert m.max_sensitivity == pytest.approx(1.59, abs=0.005)  # Skogestad (2003): Ms = 1.59 for tau_c = theta


def _control_margins(num, den):
    sys = control.tf(num, den)
    gm, pm, sm, *_ = control.stability_margins(sys)
    return gm, pm, 1.0 / sm


@pytest.mark.parametrize("kp, ki, kd, order", [(1.0, 0.5, 0.3, 3), (2.0, 0.2, 0.0, 3), (0.6, 0.3, 1.0, 4)])
def test_rational_loops_agree_with_python_control(kp, ki, kd, order):
    # a PID with a filtered derivative (tau_f = 0.1 s) on 1 / (s + 1)^order: no dead time, no Pade
    tf = 0.1
    num = np.polyadd(np.polymul([kp, ki], [tf, 1.0]), [kd, 0.0, 0.0])  # (kp s + ki)(tf s + 1) + kd s^2
    den = np.polymul([1.0, 0.0], [tf, 1.0])
    plant_den = np.poly(-np.ones(order))
    loop_num, loop_den = num, np.polymul(den, plant_den)

    def response(w):
        s = 1j * np.asarray(w, dtype=float)
        return np.polyval(loop_num, s) / np.polyval(loop_den, s)

    ours = loop_margins(response, w=np.geomspace(1e-4, 1e3, 200_000))
    gm, pm, ms = _control_margins(loop_num, loop_den)
    assert ours.gain_margin == pytest.approx(gm, rel=1e-6)
    assert ours.phase_margin_deg == pytest.approx(pm, rel=1e-6)
    assert ours.max_sensitivity == pytest.approx(ms, rel=1e-4)


def test_a_pure_integrator_loop_has_no_gain_crossover_of_the_phase():
    m = pid_margins(0.0, 0.001, 0.0, PlantParams(1.0, 100.0, 0.0))  # L = 0.001 / (s (100 s + 1))
    assert m.gain_margin == math.inf and m.phase_margin_deg > 0


def test_linearised_pid_is_the_fuzzy_gains_at_the_set_point():
    phi = FuzzyPIDController(DEFAULT_GAINS).fuzzy(0.0, 0.0)
    g = DEFAULT_GAINS
    assert linearised_pid(g) == (max(0.0, g.kp0 + g.kup * phi[0]), max(0.0, g.ki0 + g.kui * phi[1]),
                                 max(0.0, g.kd0 + g.kud * phi[2]))
    rule = tuning_rules.ziegler_nichols()
    assert linearised_pid(rule) == (rule.kp0, rule.ki0, rule.kd0)
