r"""The fuzzy inference F(e_n, ec_n) -> (phi_p, phi_i, phi_d) of SPEC section 3.

Two implementations of one definition:

* :func:`fuzzy_infer` is the definition itself: seven triangular sets on
  [-3, 3] (centres -3 ... 3, feet one unit either side), Mamdani inference
  (AND = min, implication = min, aggregation = max) and the discrete centroid
  :math:`\sum_x x\,\mu(x) / \sum_x \mu(x)` over the 601-point grid
  ``x = -3, -2.99, ..., 3``, divided by 3.
* :func:`fuzzy_table` tabulates the centroid's numerator and denominator on a
  mesh of step 0.025, and :func:`lookup` interpolates both linearly on a
  triangulation whose edges follow the lines where F has kinks, then divides.
  This is what the closed-loop kernel runs at every sample; its deviation from
  the definition stays below ``TABLE_MAX_ERROR`` (the test suite checks it on
  random inputs; the worst seen is 4.3e-4, against the 2e-3 that SPEC allows).

Why this table. Inside a unit cell of the input plane only two sets of each
input fire, and the order of their four degrees ``(1 - fx, fx, 1 - fz, fz)``
changes only on the cell's two diagonals and two mid-lines. On each of the eight
triangles these lines cut, every rule strength and clip level is linear in the
inputs, and the numerator and denominator of the centroid are smooth, nearly
quadratic functions of the levels. Interpolating them (not their ratio, which is
steep where the aggregated area is small) on a mesh aligned with those lines
makes the error second order in the step. A plain bilinear table of F itself
needs a 100x finer mesh for the same accuracy.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = [
    "SET_NAMES",
    "RULES",
    "OUTPUT_GRID",
    "TABLE_NODES_PER_UNIT",
    "TABLE_MAX_ERROR",
    "fuzzy_infer",
    "fuzzy_table",
    "lookup",
]

SET_NAMES: tuple[str, ...] = ("NB", "NM", "NS", "ZO", "PS", "PM", "PB")

_RULE_TEXT = {
    "dkp": """
        PB PB PM PM PS ZO ZO
        PB PB PM PS PS ZO NS
        PM PM PM PS ZO NS NS
        PM PM PS ZO NS NM NM
        PS PS ZO NS NS NM NM
        PS ZO NS NM NM NM NB
        ZO ZO NM NM NM NB NB""",
    "dki": """
        NB NB NM NM NS ZO ZO
        NB NB NM NS NS ZO ZO
        NB NM NS NS ZO PS PS
        NM NM NS ZO PS PM PM
        NM NS ZO PS PS PM PB
        ZO ZO PS PS PM PB PB
        ZO ZO PS PM PM PB PB""",
    "dkd": """
        PS NS NB NB NB NM PS
        PS NS NB NM NM NS ZO
        ZO NS NM NM NS NS ZO
        ZO NS NS NS NS NS ZO
        ZO ZO ZO ZO ZO ZO ZO
        PB NS PS PS PS PS PB
        PB PM PM PM PS PS PB""",
}


def _parse_rules(text: str) -> np.ndarray:
    rows = [line.split() for line in text.strip().splitlines()]
    return np.array([[SET_NAMES.index(name) for name in row] for row in rows], dtype=np.int64)


#: Rule consequents, shape (3, 7, 7): output (dKp, dKi, dKd), row = e set, column = ec set,
#: each entry the index of the output set in ``SET_NAMES`` (SPEC section 3).
RULES = np.stack([_parse_rules(_RULE_TEXT[key]) for key in ("dkp", "dki", "dkd")])
RULES.setflags(write=False)

#: The 601-point defuzzification grid of SPEC section 3.
OUTPUT_GRID = np.linspace(-3.0, 3.0, 601)
OUTPUT_GRID.setflags(write=False)

#: Mesh nodes per unit of input (step 0.025): 241 x 241 nodes on [-3, 3]^2.
TABLE_NODES_PER_UNIT = 40
#: Bound on ``abs(lookup - fuzzy_infer)`` that the test suite enforces.
TABLE_MAX_ERROR = 1e-3


@numba.njit(cache=True, error_model="numpy")
def _centroid_parts(e_n, ec_n, rules, grid, out):
    """Write (numerator, denominator) of the three centroids at one input into ``out[0:6]``."""
    e_n = min(max(e_n, -3.0), 3.0)
    ec_n = min(max(ec_n, -3.0), 3.0)
    mu_e = np.empty(7)
    mu_ec = np.empty(7)
    for s in range(7):
        mu_e[s] = max(0.0, 1.0 - abs(e_n - (s - 3.0)))
        mu_ec[s] = max(0.0, 1.0 - abs(ec_n - (s - 3.0)))
    levels = np.empty(7)
    active = np.empty(7, dtype=np.int64)
    for o in range(3):
        levels[:] = 0.0
        for i in range(7):
            if mu_e[i] > 0.0:
                for j in range(7):
                    strength = min(mu_e[i], mu_ec[j])
                    c = rules[o, i, j]
                    if strength > levels[c]:
                        levels[c] = strength
        n_active = 0
        for s in range(7):
            if levels[s] > 0.0:
                active[n_active] = s
                n_active += 1
        num = 0.0
        den = 0.0
        for g in range(grid.size):
            x = grid[g]
            mu = 0.0
            for a in range(n_active):
                s = active[a]
                clipped = min(levels[s], max(0.0, 1.0 - abs(x - (s - 3.0))))
                if clipped > mu:
                    mu = clipped
            num += x * mu
            den += mu
        out[2 * o] = num
        out[2 * o + 1] = den


@numba.njit(cache=True, error_model="numpy")
def _parts_many(e_n, ec_n, rules, grid):
    out = np.empty((e_n.size, 6))
    for k in range(e_n.size):
        _centroid_parts(e_n[k], ec_n[k], rules, grid, out[k])
    return out


def fuzzy_infer(e_n, ec_n) -> np.ndarray:
    r"""Evaluate the fuzzy inference F of SPEC section 3 exactly.

    Parameters
    ----------
    e_n, ec_n : array_like
        Normalised error and error rate (already multiplied by Ke and Kec).
        They broadcast against each other; values outside [-3, 3] are clipped.

    Returns
    -------
    ndarray
        Shape ``broadcast(e_n, ec_n).shape + (3,)``: :math:`(\varphi_p, \varphi_i,
        \varphi_d) \in [-1, 1]^3`, each :math:`\frac13 \sum_x x\,\mu(x) / \sum_x \mu(x)`
        over ``OUTPUT_GRID``, with :math:`\mu(x) = \max_o \min(L_o, \mu_o(x))` and
        :math:`L_o` the largest firing strength :math:`\min(\mu_i(e_n), \mu_j(ec_n))`
        among the rules whose consequent is set *o*.

    Examples
    --------
    >>> fuzzy_infer(0.0, 0.0).round(4)
    array([ 0.    ,  0.    , -0.3333])
    >>> fuzzy_infer([3.0, -3.0], [3.0, -3.0]).round(4)
    array([[-0.89,  0.89,  0.89],
           [ 0.89, -0.89,  0.3333]])
    """
    e_arr, ec_arr = np.broadcast_arrays(np.asarray(e_n, dtype=float), np.asarray(ec_n, dtype=float))
    parts = _parts_many(np.ascontiguousarray(e_arr).ravel(), np.ascontiguousarray(ec_arr).ravel(), RULES, OUTPUT_GRID)
    phi = parts[:, 0::2] / parts[:, 1::2] / 3.0
    return phi.reshape(e_arr.shape + (3,))


_TABLE: list[np.ndarray] = []
_N_NODES = 6 * TABLE_NODES_PER_UNIT + 1


def fuzzy_table() -> np.ndarray:
    """The centroid parts tabulated for :func:`lookup`, computed once per process (~0.3 s).

    Returns a read-only array of shape ``(241, 241, 8)`` indexed ``[i_e, i_ec, c]``, at the
    nodes ``-3 + i / 40``: ``c = o`` (0, 1, 2) holds a third of output *o*'s centroid
    numerator and ``c = 4 + o`` its denominator (3 and 7 are padding, so that one node
    fills one 64-byte cache line and the kernel's arithmetic vectorises).
    """
    if not _TABLE:
        nodes = np.linspace(-3.0, 3.0, _N_NODES)
        grid_e, grid_ec = np.meshgrid(nodes, nodes, indexing="ij")
        parts = _parts_many(grid_e.ravel(), grid_ec.ravel(), RULES, OUTPUT_GRID)
        table = np.ones((nodes.size * nodes.size, 8))
        table[:, 0:3] = parts[:, 0::2] / 3.0
        table[:, 4:7] = parts[:, 1::2]
        table = table.reshape(nodes.size, nodes.size, 8)
        table.setflags(write=False)
        _TABLE.append(table)
    return _TABLE[0]


@numba.njit(cache=True, inline="always", error_model="numpy")
def lookup(table, e_n, ec_n):
    """F at one input from :func:`fuzzy_table`; returns the tuple ``(phi_p, phi_i, phi_d)``.

    Inputs are clipped to [-3, 3]. Each mesh cell is split into two triangles along
    the diagonal that the kink lines of its quadrant of the unit cell follow, and the
    numerator and denominator are interpolated linearly on the triangle that holds
    the input (barycentric weights ``w00, w10, w01, w11``, one of them zero).
    """
    x = (min(max(e_n, -3.0), 3.0) + 3.0) * TABLE_NODES_PER_UNIT
    z = (min(max(ec_n, -3.0), 3.0) + 3.0) * TABLE_NODES_PER_UNIT
    i = min(int(x), _N_NODES - 2)
    j = min(int(z), _N_NODES - 2)
    fx = x - i
    fz = z - j
    # Parity of the half-unit strip of each input: equal parities put the cell in a quadrant
    # whose kink runs along fx == fz, different ones along fx + fz == 1. (At x = 240 the
    # strip index is off by one, but there fx = 1 and both triangulations agree.)
    per_half = 2.0 / TABLE_NODES_PER_UNIT
    slash = (int(x * per_half) & 1) == (int(z * per_half) & 1)
    # Branch-free barycentric weights of the triangle that holds (fx, fz); the trajectory
    # crosses triangles often, and mispredicted branches cost more than a few selects.
    w11 = min(fx, fz) if slash else max(fx + fz - 1.0, 0.0)
    w00 = 1.0 - max(fx, fz) if slash else max(1.0 - fx - fz, 0.0)
    w10 = fx - w11
    w01 = fz - w11
    # Scalar indexing only: a row view (table[i, j]) would cost a reference count per call.
    i1 = i + 1
    j1 = j + 1
    num_p = w00 * table[i, j, 0] + w10 * table[i1, j, 0] + w01 * table[i, j1, 0] + w11 * table[i1, j1, 0]
    num_i = w00 * table[i, j, 1] + w10 * table[i1, j, 1] + w01 * table[i, j1, 1] + w11 * table[i1, j1, 1]
    num_d = w00 * table[i, j, 2] + w10 * table[i1, j, 2] + w01 * table[i, j1, 2] + w11 * table[i1, j1, 2]
    den_p = w00 * table[i, j, 4] + w10 * table[i1, j, 4] + w01 * table[i, j1, 4] + w11 * table[i1, j1, 4]
    den_i = w00 * table[i, j, 5] + w10 * table[i1, j, 5] + w01 * table[i, j1, 5] + w11 * table[i1, j1, 5]
    den_d = w00 * table[i, j, 6] + w10 * table[i1, j, 6] + w01 * table[i, j1, 6] + w11 * table[i1, j1, 6]
    # One division instead of three: divisions are the slowest instructions here.
    den_pi = den_p * den_i
    inv = 1.0 / (den_pi * den_d)
    return num_p * den_i * den_d * inv, num_i * den_p * den_d * inv, num_d * den_pi * inv
