"""``FuzzyPIDPolicy``: the fuzzy engine as a policy for ``ThermalFOPDT-v0``."""

from __future__ import annotations

import numba
import numpy as np

from .fuzzy import fuzzy_table, lookup
from .gains import DEFAULT_GAINS, GainSet, as_gain_array

__all__ = ["FuzzyPIDPolicy"]


@numba.njit(cache=True, error_model="numpy")
def _phi(table, e_n, ec_n, out):
    p, i, d = lookup(table, e_n, ec_n)
    out[0] = p
    out[1] = i
    out[2] = d


class FuzzyPIDPolicy:
    """The action the fuzzy engine of a gain set would send, computed from an observation.

    ``policy(obs)`` reads ``obs[0]`` (e, degC) and ``obs[1]`` (ec, degC/s), applies the
    input scalings Ke and Kec and returns F as a float32 array: exactly what the kernel
    computes inside ``evaluate``. Run in ``ThermalFOPDT-v0`` (``action_type="gains"``,
    ``gains`` = the same set), it reproduces ``evaluate(gains, mode)`` to the last bit.

    Parameters
    ----------
    gains : GainSet, mapping or array of 8 numbers, optional
        Defaults to ``DEFAULT_GAINS``.
    """

    def __init__(self, gains=None) -> None:
        self.gains = GainSet.from_array(as_gain_array(DEFAULT_GAINS if gains is None else gains))
        self._table = fuzzy_table()
        self._out = np.empty(3)

    def __call__(self, obs) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        _phi(self._table, self.gains.ke * float(obs[0]), self.gains.kec * float(obs[1]), self._out)
        return self._out.astype(np.float32)

    def __repr__(self) -> str:
        return f"FuzzyPIDPolicy({self.gains!r})"
