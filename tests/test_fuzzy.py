"""F against SPEC section 3, scikit-fuzzy, and the kernel's table."""

import numpy as np
import pytest

from thermal_env.fuzzy import RULES, SET_NAMES, TABLE_MAX_ERROR, fuzzy_infer, fuzzy_table, lookup


def test_known_values_of_spec():
    # SPEC's values are the continuous centroids (8/9); the 601-point grid gives 0.89.
    # Both agree within SPEC's 2e-3 tolerance on any implementation of F.
    np.testing.assert_allclose(fuzzy_infer(0.0, 0.0), [0.0, 0.0, -1 / 3], atol=2e-3)
    np.testing.assert_allclose(fuzzy_infer(3.0, 3.0), [-0.8889, 0.8889, 0.8889], atol=2e-3)
    np.testing.assert_allclose(fuzzy_infer(-3.0, -3.0), [0.8889, -0.8889, 0.3333], atol=2e-3)


def test_discrete_centroid_of_half_triangle_by_hand():
    # PB/PB fires NB for dKp alone: the half triangle on [-3, -2], sampled every 0.01.
    # sum((x + 3) mu) / sum(mu) = 16.665 / 50.5 = 0.33, so the centroid is -2.67 and F = -0.89.
    assert fuzzy_infer(3.0, 3.0)[0] == pytest.approx(-0.89, abs=1e-12)


def test_inputs_are_clipped():
    np.testing.assert_array_equal(fuzzy_infer(7.0, -9.0), fuzzy_infer(3.0, -3.0))


def test_broadcast_shape():
    assert fuzzy_infer(np.zeros((4, 1)), np.zeros(5)).shape == (4, 5, 3)
    assert fuzzy_infer(0.5, 0.25).shape == (3,)


def test_rule_table_rows_read_as_in_spec():
    assert [SET_NAMES[i] for i in RULES[0, 0]] == "PB PB PM PM PS ZO ZO".split()
    assert [SET_NAMES[i] for i in RULES[2, 6]] == "PB PM PM PM PS PS PB".split()


def _skfuzzy_system():
    skfuzzy = pytest.importorskip("skfuzzy")
    from skfuzzy import control as ctrl

    universe = np.round(np.linspace(-3.0, 3.0, 601), 10)
    e = ctrl.Antecedent(universe, "e")
    ec = ctrl.Antecedent(universe, "ec")
    outputs = [ctrl.Consequent(universe, name, defuzzify_method="centroid") for name in ("dkp", "dki", "dkd")]
    for var in (e, ec, *outputs):
        for c, name in zip(range(-3, 4), SET_NAMES, strict=True):
            var[name] = skfuzzy.trimf(universe, [c - 1, c, c + 1])
    rules = []
    for o, out in enumerate(outputs):
        for i, e_name in enumerate(SET_NAMES):
            for j, ec_name in enumerate(SET_NAMES):
                rules.append(ctrl.Rule(e[e_name] & ec[ec_name], out[SET_NAMES[RULES[o, i, j]]]))
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


def test_against_scikit_fuzzy():
    sim = _skfuzzy_system()
    rng = np.random.default_rng(1)
    e_n = rng.uniform(-4.0, 4.0, 500)
    ec_n = rng.uniform(-4.0, 4.0, 500)
    ours = fuzzy_infer(e_n, ec_n)
    worst = 0.0
    for k in range(e_n.size):
        # scikit-fuzzy gives zero membership outside its universe; SPEC clips inputs.
        sim.input["e"] = float(np.clip(e_n[k], -3, 3))
        sim.input["ec"] = float(np.clip(ec_n[k], -3, 3))
        sim.compute()
        theirs = np.array([sim.output[name] for name in ("dkp", "dki", "dkd")]) / 3.0
        worst = max(worst, np.abs(theirs - ours[k]).max())
    assert worst <= 5e-3


def test_table_agrees_with_definition():
    rng = np.random.default_rng(2)
    e_n = np.concatenate([rng.uniform(-3.5, 3.5, 20000), rng.uniform(2.8, 3.0, 2000), rng.uniform(-3.0, -2.8, 2000)])
    ec_n = np.concatenate([rng.uniform(-3.5, 3.5, 20000), rng.uniform(-3.0, -2.8, 2000), rng.uniform(2.8, 3.0, 2000)])
    exact = fuzzy_infer(e_n, ec_n)
    table = fuzzy_table()
    approx = np.array([lookup(table, a, b) for a, b in zip(e_n, ec_n, strict=True)])
    assert np.abs(approx - exact).max() <= TABLE_MAX_ERROR


def test_table_is_exact_at_nodes():
    table = fuzzy_table()
    for e_n, ec_n in [(-3.0, -3.0), (0.0, 0.0), (1.03125, -2.5), (3.0, 3.0)]:
        np.testing.assert_allclose(lookup(table, e_n, ec_n), fuzzy_infer(e_n, ec_n), atol=1e-12)
