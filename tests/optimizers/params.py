"""The optimisers to parametrise over: every one, nevergrad's NGOpt in the slow tier.

NGOpt spends about 21 ms of its own per batch (docs/optimizers.md), so that its runs here, at
the budgets the tests need (600 evaluations and more, see test_a_single_batch_budget), take about
ten seconds together: the run ``python -m pytest -m "not slow"`` leaves them out.
"""

import pytest


def every_optimiser(names):
    """``names`` for ``pytest.mark.parametrize``, with NGOpt marked slow (same test ids)."""
    return [pytest.param(name, marks=pytest.mark.slow) if name == "ngopt" else name for name in names]
