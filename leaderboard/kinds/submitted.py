"""Submitted runs: an outside optimiser (``MODULE:CLASS`` or a plug-in's name) run as the
leaderboard runs its own (``thermal-bench submit``, ``docs/submissions.md``).

A submitted run is an :class:`~.optimizer.OptimizerKind` run in every respect (the same objective,
evaluation, margins and robust-track scores, the same store and key) except where its class comes
from: ``RunSpec.name`` is ``package.module:Class``, imported here, or a name of
``optimizers.available()``. Its kind, ``submitted``, marks its rows wherever they are shown.

:meth:`SubmittedKind.evaluator_modules` are the benchmark's modules a run executes without the
submitted code: their digest (``leaderboard.submissions.evaluator_digest``) can be computed where
the submitted code is not installed, so that the leaderboard can refuse a submission made with
other evaluation code.
"""

from __future__ import annotations

import importlib
import re

from .optimizer import _ANALYSED_TRACKS, OptimizerKind

__all__ = ["SubmittedKind", "load_optimizer", "TARGET_PATTERN"]

#: ``package.module:Class``: dotted Python names on both sides of one colon.
TARGET_PATTERN = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*")


def load_optimizer(target: str) -> type:
    """The optimiser class ``target`` names: ``package.module:Class`` or an ``optimizers.available()`` name.

    Raises
    ------
    ValueError
        If ``target`` is neither, its module cannot be imported, it has no such class, or the
        class is not a subclass of ``optimizers.Optimizer``.
    """
    import optimizers

    if not isinstance(target, str) or ":" not in target:
        try:
            return optimizers.get(target)
        except ValueError:
            raise ValueError(f"{target!r} is neither MODULE:CLASS (e.g. my_package.my_module:MyOptimizer) nor an "
                             f"installed optimiser; available: {optimizers.available()}") from None
    if not TARGET_PATTERN.fullmatch(target):
        raise ValueError(f"{target!r} is not MODULE:CLASS (dotted Python names, one colon: my_package.my_module:MyES)")
    module_name, class_name = target.split(":")
    try:
        module = importlib.import_module(module_name)
    except Exception as err:  # an ImportError, or whatever the module raises at import
        raise ValueError(f"cannot import module {module_name!r} of {target!r} ({type(err).__name__}: {err}); "
                         "run from the directory that holds it, or install its package") from None
    cls = getattr(module, class_name, None)
    if cls is None:
        raise ValueError(f"module {module_name!r} has no attribute {class_name!r}")
    if not (isinstance(cls, type) and issubclass(cls, optimizers.Optimizer)):
        raise ValueError(f"{target!r} is not a subclass of optimizers.Optimizer (the ask/tell interface of "
                         "optimizers/base.py)")
    return cls


class SubmittedKind(OptimizerKind):
    """An outside optimiser over the search box: an optimiser run whose class ``RunSpec.name`` names."""

    name = "submitted"
    order = 4

    @staticmethod
    def optimizer_class(spec):
        return load_optimizer(spec.name)

    def evaluator_modules(self, spec) -> tuple[str, ...]:
        """The benchmark's entry modules of ``spec``'s run: this kind (and through it the
        optimiser kind and the evaluator), the interface the submission runs on, the margins and
        the robust-track scores where the run computes them. The submitted class's module aside."""
        modules = [type(self).__module__, "optimizers.base"]
        if spec.track in _ANALYSED_TRACKS:
            modules.append("leaderboard.kinds.analysis")
        if spec.objective == "robust" or (spec.track in _ANALYSED_TRACKS and spec.robust_scores):
            modules.append("leaderboard.robust")
        return tuple(modules)

    def entry_modules(self, spec) -> tuple[str, ...]:
        return (*self.evaluator_modules(spec), self.optimizer_class(spec).__module__)

    def describe(self, spec) -> str:
        return f"{spec.label} {spec.track} track seed {spec.seed}"
