"""Names to optimiser classes: built-ins, optional extras, and third-party plug-ins.

A third-party package registers an optimiser through the entry-point group
``thermal_fopdt_bench.optimizers``: in its ``pyproject.toml``

.. code-block:: toml

    [project.entry-points."thermal_fopdt_bench.optimizers"]
    my_pso = "my_package.my_module:MyPSO"

where ``MyPSO`` subclasses :class:`optimizers.Optimizer` (implementing ``_ask`` and ``_tell``).
After ``pip install my_package``, ``optimizers.get("my_pso")`` returns it and the leaderboard
runs it like any other (entry points are read once per process: install, then start Python).
"""

from __future__ import annotations

import functools
import importlib.util
from importlib.metadata import entry_points

from .base import Optimizer
from .ipso import IPSO
from .lmpso import LMPSO
from .pso import PSO, ConstrictionPSO
from .references import CMAES, DifferentialEvolution, NGOpt, PySwarmsGlobalBest, RandomSearch

__all__ = ["ENTRY_POINT_GROUP", "available", "get", "register"]

ENTRY_POINT_GROUP = "thermal_fopdt_bench.optimizers"

_BUILTIN: dict[str, type[Optimizer]] = {cls.name: cls for cls in (PSO, IPSO, LMPSO, ConstrictionPSO, RandomSearch, CMAES,
                                                                   DifferentialEvolution)}
#: Extras that register only when their library is installed: name -> (class, module to look for).
_EXTRAS: dict[str, tuple[type[Optimizer], str]] = {"ngopt": (NGOpt, "nevergrad"), "pyswarms": (PySwarmsGlobalBest, "pyswarms")}
_REGISTERED: dict[str, type[Optimizer]] = {}


@functools.cache  # scanning every installed distribution takes ~8 ms: once per process
def _entry_points() -> tuple:
    return tuple(entry_points(group=ENTRY_POINT_GROUP))


@functools.cache  # find_spec searches sys.path: ~1 ms, and the leaderboard's keys ask ~2 000 times
def _installed(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


def register(name: str, cls: type[Optimizer]) -> None:
    """Register ``cls`` under ``name`` for this process (plug-ins use entry points instead)."""
    if not (isinstance(cls, type) and issubclass(cls, Optimizer)):
        raise ValueError(f"an optimiser must be a subclass of optimizers.Optimizer, got {cls!r}")
    _REGISTERED[name] = cls


def _table() -> dict[str, type[Optimizer]]:
    table = dict(_BUILTIN)
    for name, (cls, module) in _EXTRAS.items():
        if _installed(module):
            table[name] = cls
    for ep in _entry_points():
        if ep.name not in table:
            table[ep.name] = ep  # loaded lazily by get()
    table.update(_REGISTERED)
    return table


def available() -> list[str]:
    """Names of every optimiser that :func:`get` can return here, built-ins first."""
    names = list(_table())
    return [n for n in _BUILTIN] + sorted(n for n in names if n not in _BUILTIN)


def get(name: str) -> type[Optimizer]:
    """The optimiser class registered as ``name``; call it as ``cls(bounds, seed=..., **options)``."""
    table = _table()
    if name not in table:
        raise ValueError(f"unknown optimiser {name!r}; available: {available()}")
    entry = table[name]
    if isinstance(entry, type):
        return entry
    cls = entry.load()
    if not (isinstance(cls, type) and issubclass(cls, Optimizer)):
        raise ValueError(f"entry point {name!r} ({entry.value}) is not a subclass of optimizers.Optimizer")
    return cls
