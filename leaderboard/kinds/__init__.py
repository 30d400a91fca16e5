"""Run kinds: what each kind of leaderboard run computes, what its key covers, how it is shown.

Built in: ``optimizer`` (:class:`~.optimizer.OptimizerKind`), ``baseline``, ``reference``,
``rl`` and ``clone``. A third-party package adds a kind through the entry-point group
``thermal_fopdt_bench.run_kinds``:

.. code-block:: toml

    [project.entry-points."thermal_fopdt_bench.run_kinds"]
    my_kind = "my_package.my_module:MyKind"

where ``MyKind`` subclasses :class:`RunKind` with ``name = "my_kind"``; a ``RunSpec`` whose
``kind`` is ``"my_kind"`` is then performed, keyed and shown by it.
"""

from __future__ import annotations

import functools
from importlib.metadata import entry_points

from .base import PROJECT_PACKAGES, RESPONSE_MODES, RunContext, RunKind
from .baseline import BaselineKind
from .clone import CloneKind
from .optimizer import OBJECTIVES, OptimizerKind, objective_function, objective_scenarios
from .reference import ReferenceKind
from .rl import RLKind
from .submitted import SubmittedKind

__all__ = ["RunKind", "RunContext", "get", "available", "ENTRY_POINT_GROUP", "OBJECTIVES", "objective_function",
           "objective_scenarios", "PROJECT_PACKAGES", "RESPONSE_MODES", "gain_set_kinds", "LEARNED_KINDS"]

ENTRY_POINT_GROUP = "thermal_fopdt_bench.run_kinds"

#: The kinds whose controllers are learned policies, shown together in the RL section: the agents
#: and their DAgger clones (the bound on the agents' policy class).
LEARNED_KINDS: tuple[str, ...] = (RLKind.name, CloneKind.name)

_BUILTIN: dict[str, RunKind] = {kind.name: kind for kind in (OptimizerKind(), BaselineKind(), ReferenceKind(), RLKind(),
                                                   SubmittedKind(), CloneKind())}


@functools.cache  # once per process: scanning the installed distributions takes milliseconds
def _table() -> dict[str, RunKind]:
    table = dict(_BUILTIN)
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in table:
            continue
        cls = ep.load()
        if not (isinstance(cls, type) and issubclass(cls, RunKind)):
            raise ValueError(f"entry point {ep.name!r} ({ep.value}) is not a subclass of leaderboard.kinds.RunKind")
        table[ep.name] = cls()
    return table


def available() -> list[str]:
    """The names of every run kind, in table order."""
    return sorted(_table(), key=lambda name: (_table()[name].order, name))


def get(name: str) -> RunKind:
    """The run kind called ``name``."""
    table = _table()
    if name not in table:
        raise ValueError(f"unknown run kind {name!r}; available: {available()}")
    return table[name]


def gain_set_kinds() -> tuple[str, ...]:
    """The kinds whose controllers are gain sets (``RunKind.gain_set``), for filters of ``runs.csv``."""
    return tuple(name for name in available() if get(name).gain_set)
