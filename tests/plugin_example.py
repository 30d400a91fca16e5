"""A third-party optimiser, as a plug-in package would ship it (see optimizers/registry.py)."""

import numpy as np

from optimizers import Optimizer


class CentreThenRandom(Optimizer):
    """Asks the centre of the box first, then uniform points."""

    name = "centre_then_random"

    def _ask(self):
        if self.nit == 0:
            return np.tile((self.lower + self.upper) / 2, (self.popsize, 1))
        return self.uniform(self.popsize)

    def _tell(self, X, F):
        pass
