"""The paper's scheme B, "empirical fuzzy": a fuzzy PID with hand-chosen scalings.

The paper gives no numbers for it. Ours is ``thermal_env.DEFAULT_GAINS``, chosen by hand, not
by an optimiser: the SIMC PI base gains of the nominal plant (Kp0 = 1.33, Ki0 = 0.0111,
Kd0 = 0), input scalings that map e = 100 degC and ec = 1 degC/s to the edge of the fuzzy
universe (Ke = 0.03, Kec = 3) and output scalings that let the engine move Kp and Ki by about
40 % and Kd within [0, 5] (Kup = 0.5, Kui = 0.004, Kud = 5).
"""

from __future__ import annotations

from thermal_env import DEFAULT_GAINS, GainSet


def empirical_fuzzy() -> GainSet:
    """The hand-tuned fuzzy PID of scheme B (= ``thermal_env.DEFAULT_GAINS``)."""
    return DEFAULT_GAINS
