"""F against SPEC section 3, scikit-fuzzy, and the kernel's table."""

import re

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


# SPEC section 3's rule tables, copied here as text so that a typo in the project's RULES fails
# the comparison with scikit-fuzzy (row: e, column: ec, both NB NM NS ZO PS PM PB).
SPEC_RULE_TEXT = """
    NB: PB PB PM PM PS ZO ZO   NB: NB NB NM NM NS ZO ZO   NB: PS NS NB NB NB NM PS
    NM: PB PB PM PS PS ZO NS   NM: NB NB NM NS NS ZO ZO   NM: PS NS NB NM NM NS ZO
    NS: PM PM PM PS ZO NS NS   NS: NB NM NS NS ZO PS PS   NS: ZO NS NM NM NS NS ZO
    ZO: PM PM PS ZO NS NM NM   ZO: NM NM NS ZO PS PM PM   ZO: ZO NS NS NS NS NS ZO
    PS: PS PS ZO NS NS NM NM   PS: NM NS ZO PS PS PM PB   PS: ZO ZO ZO ZO ZO ZO ZO
    PM: PS ZO NS NM NM NM NB   PM: ZO ZO PS PS PM PB PB   PM: PB NS PS PS PS PS PB
    PB: ZO ZO NM NM NM NB NB   PB: ZO ZO PS PM PM PB PB   PB: PB PM PM PM PS PS PB
"""
SPEC_SETS = ("NB", "NM", "NS", "ZO", "PS", "PM", "PB")


def spec_rules() -> dict[str, dict[tuple[str, str], str]]:
    """{output: {(e set, ec set): consequent}} parsed from SPEC_RULE_TEXT."""
    rules = {"dkp": {}, "dki": {}, "dkd": {}}
    for line in SPEC_RULE_TEXT.strip().splitlines():
        for output, (e_set, consequents) in zip(rules, re.findall(r"(\w\w):((?:\s+\w\w){7})", line), strict=True):
            for ec_set, consequent in zip(SPEC_SETS, consequents.split(), strict=True):
                rules[output][(e_set, ec_set)] = consequent
    return rules


def test_project_rules_are_specs():
    for o, table in enumerate(spec_rules().values()):
        assert [[table[(e, ec)] for ec in SPEC_SETS] for e in SPEC_SETS] == [[SET_NAMES[c] for c in row] for row in RULES[o]]


def _skfuzzy_systems():
    """One scikit-fuzzy system per output (49 rules each: 40 % faster to compute than one of 147)."""
    skfuzzy = pytest.importorskip("skfuzzy")
    from skfuzzy import control as ctrl

    universe = np.round(np.linspace(-3.0, 3.0, 601), 10)
    systems = {}
    for name, table in spec_rules().items():
        e = ctrl.Antecedent(universe, "e")
        ec = ctrl.Antecedent(universe, "ec")
        output = ctrl.Consequent(universe, name, defuzzify_method="centroid")
        for var in (e, ec, output):
            for c, set_name in zip(range(-3, 4), SPEC_SETS, strict=True):
                var[set_name] = skfuzzy.trimf(universe, [c - 1, c, c + 1])
        rules = [ctrl.Rule(e[e_set] & ec[ec_set], output[consequent]) for (e_set, ec_set), consequent in table.items()]
        systems[name] = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))
    return systems


@pytest.mark.slow  # scikit-fuzzy on SPEC's 601-point grid: about 7 s
def test_against_scikit_fuzzy():
    # At the 49 set centres exactly one rule fires, fully: F there is that rule's consequent, so
    # these points test every entry of the three tables. Points on the kink lines (half units),
    # the edges and corners, outside the universe (clipped) and a few at random cover the rest.
    systems = _skfuzzy_systems()
    centres = np.arange(-3.0, 4.0)
    grid_e, grid_ec = (a.ravel() for a in np.meshgrid(centres, centres, indexing="ij"))
    rng = np.random.default_rng(1)
    e_n = np.concatenate([grid_e, [0.5, -1.5, 2.5, 3.0, -3.0, 4.0, -7.0], rng.uniform(-3.0, 3.0, 8)])
    ec_n = np.concatenate([grid_ec, [0.5, 1.5, -2.5, -1.3, 0.2, 4.0, 1.0], rng.uniform(-3.0, 3.0, 8)])
    ours = fuzzy_infer(e_n, ec_n)
    for k in range(e_n.size):
        # scikit-fuzzy gives zero membership outside its universe; SPEC clips inputs.
        theirs = []
        for name in ("dkp", "dki", "dkd"):
            sim = systems[name]
            sim.input["e"] = float(np.clip(e_n[k], -3, 3))
            sim.input["ec"] = float(np.clip(ec_n[k], -3, 3))
            sim.compute()
            theirs.append(sim.output[name] / 3.0)
        np.testing.assert_allclose(ours[k], theirs, atol=5e-3, err_msg=f"at e_n={e_n[k]}, ec_n={ec_n[k]}")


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
