"""``thermal-bench verify``: re-run a sample of a submission's runs and check that they reproduce.

A run is re-run from its recorded spec through the leaderboard's own runner (``runner.run_all``,
into a temporary store), and its row of ``runs.csv`` (gains, every metric, margins, robust-track
scores, convergence measures) and its history are compared with the recorded ones: to the bit
when this machine is of the recorded kind (OS, architecture, CPU model, Python and library
versions all as recorded), within :data:`RELATIVE_TOLERANCE` otherwise. Before any run, the
benchmark version, the evaluator digest and the submitted code's digest must be the recorded ones.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .keys import environment_versions
from .records import RunSpec, spec_hash
from .submissions import Submission, load_submission, machine, refusal, submitted_code
from .tables import runs_table

__all__ = ["Verification", "RELATIVE_TOLERANCE", "choose_runs", "machine_differences", "verify", "compare_run"]

#: The relative difference allowed between a re-run and its record on another kind of machine.
RELATIVE_TOLERANCE = 1e-9
#: runs.csv's columns that identify a run or describe its environment: not compared.
_NOT_COMPARED = ("seed", "budget")


@dataclass(frozen=True)
class Verification:
    """What :func:`verify` found: the runs re-run, the exactness used, and the runs that differ."""

    name: str
    checked: tuple[str, ...]  # descriptions of the re-run runs
    exact: bool  # to the bit (same kind of machine), else within RELATIVE_TOLERANCE
    machine_note: str
    differing: tuple[tuple[str, str], ...]  # (run, what differs)

    @property
    def ok(self) -> bool:
        return not self.differing


def choose_runs(specs: list[RunSpec], sample: int | None, seed: int = 0) -> list[int]:
    """The indices of the runs to re-run: ``sample`` of them drawn without replacement by a
    generator seeded with ``seed`` (all with ``sample=None``), in record order.

    Raises
    ------
    ValueError
        If ``sample`` is not an integer >= 1 or ``seed`` is negative.
    """
    if sample is None:
        return list(range(len(specs)))
    if isinstance(sample, bool) or not isinstance(sample, int) or sample < 1:
        raise ValueError(f"--sample must be an integer >= 1, got {sample!r}")
    if seed < 0:
        raise ValueError(f"--seed must be >= 0, got {seed}")
    chosen = np.random.default_rng(seed).choice(len(specs), size=min(sample, len(specs)), replace=False)
    return sorted(int(i) for i in chosen)


def machine_differences(record: dict) -> list[str]:
    """How this machine differs from the recorded one (OS, architecture, CPU, Python, libraries)."""
    here = {**machine(), **environment_versions()}
    there = {**record.get("machine", {}), **record.get("libraries", {})}
    return [f"{k} {there.get(k, 'not recorded')} here {v}" for k, v in here.items() if there.get(k) != v]


def _same(recorded: np.ndarray, rerun: np.ndarray, exact: bool) -> np.ndarray:
    recorded, rerun = np.asarray(recorded, dtype=float), np.asarray(rerun, dtype=float)
    both_nan = np.isnan(recorded) & np.isnan(rerun)
    if exact:
        return both_nan | (recorded == rerun)
    with np.errstate(invalid="ignore"):
        close = np.abs(recorded - rerun) <= RELATIVE_TOLERANCE * np.maximum(np.abs(recorded), np.abs(rerun))
    return both_nan | (recorded == rerun) | close


def compare_run(recorded: pd.DataFrame, rerun: pd.DataFrame, history: np.ndarray, rerun_history: np.ndarray,
                exact: bool) -> str:
    """What differs between a run's recorded rows (one per mode) and history and its re-run's ("" if nothing)."""
    recorded = recorded.sort_values("mode").reset_index(drop=True)
    rerun = rerun.sort_values("mode").reset_index(drop=True)
    columns = [c for c in rerun.columns if c not in _NOT_COMPARED and pd.api.types.is_numeric_dtype(rerun[c])]
    missing = [c for c in columns if c not in recorded.columns]
    if missing:
        return f"runs.csv has no column {', '.join(missing)}"
    diffs = []
    for column in columns:
        same = _same(recorded[column].to_numpy(), rerun[column].to_numpy(), exact)
        if not same.all():
            i = int(np.flatnonzero(~same)[0])
            diffs.append(f"{column} ({recorded.loc[i, 'mode']}) recorded {float(recorded.loc[i, column])!r}, "
                         f"re-run {float(rerun.loc[i, column])!r}")
    if history.shape != rerun_history.shape:
        diffs.append(f"history of {history.size} evaluations recorded, {rerun_history.size} re-run")
    elif not _same(history, rerun_history, exact).all():
        i = int(np.flatnonzero(~_same(history, rerun_history, exact))[0])
        diffs.append(f"history at evaluation {i + 1} recorded {float(history[i])!r}, re-run {float(rerun_history[i])!r}")
    return "; ".join(diffs)


def _describe(spec: RunSpec) -> str:
    return f"{spec.track} track seed {spec.seed} (config_hash {spec_hash(spec)})"


def _preflight(submission: Submission) -> str | None:
    """Why the submission cannot be verified with this code (None: it can)."""
    from .kinds.submitted import load_optimizer

    reason = refusal(submission)
    if reason:
        return reason
    code = submitted_code(load_optimizer(submission.record["target"]))
    recorded = submission.record["code"]["digest"]
    if code["digest"] != recorded:
        return f"the submitted code here is not the recorded code (digest {recorded}, here {code['digest']})"
    return None


def verify(directory: Path, *, sample: int | None = 5, seed: int = 0, jobs: int = 1, progress: bool = False
           ) -> Verification:
    """Re-run ``sample`` runs (all with None) of the submission in ``directory`` and compare them with its record.

    Raises
    ------
    ValueError
        If the folder is not a readable submission, the submitted code cannot be imported, or the
        submission was made under another benchmark version, evaluator or submitted code.
    leaderboard.runner.Interrupted
        On Ctrl-C.
    """
    from .runner import run_all
    from .store import RunStore

    submission = load_submission(directory)
    reason = _preflight(submission)
    if reason:
        raise ValueError(f"{directory}: cannot be verified here: {reason}")
    specs = submission.specs()
    chosen = [specs[i] for i in choose_runs(specs, sample, seed)]
    differences = machine_differences(submission.record)
    exact = not differences
    note = ("the same kind of machine as recorded (OS, architecture, CPU, Python, libraries): checked to the bit"
            if exact else f"another kind of machine ({'; '.join(differences)}): checked within "
                          f"{RELATIVE_TOLERANCE:g} relative")
    with tempfile.TemporaryDirectory(prefix="thermal-verify-") as tmp:
        outcome = run_all(chosen, RunStore(Path(tmp) / "store"), jobs=jobs, progress=progress)
    recorded = submission.runs
    differing = []
    for spec, record in zip(chosen, outcome.records, strict=True):
        key = spec_hash(spec)
        if not record.ok:
            differing.append((_describe(spec), f"the re-run failed: {record.error}"))
            continue
        what = compare_run(recorded[recorded["config_hash"] == key], runs_table([record]),
                           submission.histories[key], np.asarray(record.history, dtype=float), exact)
        if what:
            differing.append((_describe(spec), what))
    return Verification(submission.name, tuple(_describe(s) for s in chosen), exact, note, tuple(differing))
