"""The leaderboard's results as the report reads them: the records and one table, built once.

:class:`Results` holds the run records and ``runs`` (``tables.runs_table``: one row per run and
mode, the content of ``runs.csv``); every report section reads one of these, and the views that
the table cannot hold (an optimiser's history, an agent's training curve, a controller's costs
on each test scenario) come from its methods, gathered once.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .kinds.optimizer import OptimizerKind
from .kinds.rl import RLKind
from .records import RunRecord, spec_hash
from .tables import runs_table

__all__ = ["Results"]


@dataclass(frozen=True, eq=False)
class Results:
    """Run records and their table."""

    records: tuple[RunRecord, ...]
    runs: pd.DataFrame

    @classmethod
    def of(cls, records: Sequence[RunRecord]) -> Results:
        """The results of ``records``, with their table built once."""
        records = tuple(records)
        return cls(records, runs_table(records))

    def successful(self, kind: str | None = None, track: str | None = None) -> list[RunRecord]:
        """The successful records, of one kind and one track if given, by (label, seed)."""
        chosen = [r for r in self.records if r.ok and kind in (None, r.spec.kind) and track in (None, r.spec.track)]
        return sorted(chosen, key=lambda r: (r.spec.label, r.spec.seed))

    @functools.cache  # noqa: B019 (the instance is immutable and lives as long as one report)
    def histories(self, track: str) -> dict[str, np.ndarray]:
        """The best-so-far histories of the successful optimiser runs of ``track``, by controller (seed order)."""
        out: dict[str, list] = {}
        for rec in self.successful(OptimizerKind.name, track):
            out.setdefault(rec.spec.label, []).append(rec.history)
        return {label: np.array(h, dtype=float) for label, h in out.items()}

    @functools.cache  # noqa: B019
    def trainings(self) -> dict[tuple[str, int], RunRecord]:
        """The successful RL record of each (agent, seed) with the largest budget: its training's
        whole curve (the snapshots of one training are several runs)."""
        out: dict[tuple[str, int], RunRecord] = {}
        for rec in self.records:
            if rec.spec.kind == RLKind.name and rec.ok:
                key = (rec.spec.name, rec.spec.seed)
                if key not in out or rec.spec.budget > out[key].spec.budget:
                    out[key] = rec
        return out

    def test_costs(self) -> dict[str, list[float]]:
        """Each robust-scored run's cost on every test scenario, by ``config_hash``."""
        return {spec_hash(r.spec): r.robust["test_costs"] for r in self.records if r.robust}
