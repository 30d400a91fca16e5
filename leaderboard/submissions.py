"""Submissions: an outside optimiser's runs in ``submissions/<name>/``, and their merge into the leaderboard.

``thermal-bench submit`` (``leaderboard.cli_submit``) runs an optimiser through the leaderboard's
own plan, runner, store and run kind (``kinds.submitted``) and writes, with :func:`write_submission`:

* ``submission.json``: the record: the optimiser (target, name, the digest of its code), the
  benchmark version (``thermal_env.VERSION`` and ``archive.PROBLEM_REVISION``), the evaluator digest
  (:func:`evaluator_digest`), the package's and the libraries' versions, the machine, the plan (each
  track's seeds, budget and objective) and every run's spec, key and ``config_hash``;
* ``runs.csv``: one row per run and mode, the columns of the leaderboard's ``runs.csv``
  (``tables.runs_table``: gains, every metric, margins, robust-track scores), kind ``submitted``;
* ``histories.csv``: each run's best-so-far cost at every evaluation that improved it, and at its
  last (the history is the step function through these points: :func:`load_submission` rebuilds it);
* ``store/``: the run store the command resumes from (not committed: ``submissions/.gitignore``).

The leaderboard merges every folder of ``submissions/`` (:func:`merge`): each accepted submission
is compared with LMPSO, unpaired (a submitted optimiser shares no randomness with LMPSO:
``tables.coupled``), on every mode of the main track, the long track's objective and the robust
track's test mean, Holm-corrected over those comparisons alone (the family ``submitted``,
``docs/leaderboard.md``): a new submission moves no committed p-value. A submission made under
another benchmark version, with other evaluation code (evaluator digest) or another plan (seeds,
budgets) is refused, with the reason printed and listed; the rest of the leaderboard is written as always.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import platform
import re
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

import thermal_env
from thermal_env import MODES, VERSION
from thermal_env.provenance import import_closure, module_digests

from . import stats
from .archive import PROBLEM_REVISION
from .keys import NOT_IN_KEYS, environment_versions
from .kinds import PROJECT_PACKAGES
from .kinds import get as get_kind
from .records import RunRecord, RunSpec, spec_hash
from .tables import COMPARISON_COLUMNS, cell, comparison_row, coupled, fmt, markdown_table, p_text, runs_table

__all__ = ["SUBMISSION_FILE", "RUNS_FILE", "HISTORIES_FILE", "FORMAT_VERSION", "NAME_PATTERN", "Submission",
           "submission_name", "submission_specs", "benchmark_version", "evaluator_digest", "submitted_code",
           "machine", "write_submission", "load_submission", "read_exact_csv", "refusal", "plan_mismatch", "merge", "Merged",
           "REFERENCE", "FAMILY"]

SUBMISSION_FILE, RUNS_FILE, HISTORIES_FILE = "submission.json", "runs.csv", "histories.csv"
#: The layout of a submission folder; raise it when the files change meaning.
FORMAT_VERSION = 1
#: A safe folder name: letters, digits, ``.``, ``_``, ``-``, starting with a letter or digit, at most 64.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
#: What a submission is compared with, and the run kind its rows are marked with.
REFERENCE, FAMILY = "lmpso", "submitted"
#: The tracks a submission runs, as the leaderboard defines them (``plan.build_specs``).
SUBMITTED_TRACKS = ("main", "long", "robust")


def submission_name(cls: type) -> str:
    """The folder name of optimiser class ``cls``: its ``name`` attribute, checked.

    Raises
    ------
    ValueError
        If ``name`` is not a safe folder name (:data:`NAME_PATTERN`), is the base class's
        ``"base"``, or is a built-in optimiser's name (its rows would read as the built-in's).
    """
    from optimizers import registry

    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name) or name in (".", ".."):
        raise ValueError(f"the optimiser's name attribute must be a folder name of 1 to 64 letters, digits, '.', '_' "
                         f"or '-', starting with a letter or digit; {cls.__name__}.name is {name!r}")
    if name == "base":
        raise ValueError(f"{cls.__name__} keeps optimizers.Optimizer's name 'base': give it a name of its own")
    builtin = {*registry._BUILTIN, *registry._EXTRAS}
    if name in builtin:
        raise ValueError(f"{cls.__name__}.name {name!r} is a built-in optimiser's name ({sorted(builtin)}): choose another")
    return name


def submission_specs(target: str, name: str, plan: list[RunSpec]) -> list[RunSpec]:
    """The leaderboard's runs of one optimiser (``plan``: every spec of one built-in optimiser on
    the submitted tracks) as runs of the submitted ``target``, labelled ``name``."""
    specs = [replace(spec, kind=FAMILY, name=target, label=name) for spec in plan if spec.track in SUBMITTED_TRACKS]
    if not specs:
        raise ValueError("the plan holds no run of the main, long or robust track")
    return specs


def benchmark_version() -> dict:
    """What a submission's numbers mean: the scenario's version and the problems' revision within it."""
    return {"benchmark": VERSION, "problem_revision": PROBLEM_REVISION}


def evaluator_digest(specs: list[RunSpec]) -> tuple[str, dict[str, str]]:
    """The digest of the benchmark code the runs of ``specs`` execute, and each module's digest.

    The modules are the import closure (``thermal_env.provenance.import_closure``, as the run key
    takes it) of each run's :meth:`~leaderboard.kinds.submitted.SubmittedKind.evaluator_modules`
    within the project's packages; the submitted code is not in it, so the digest is computed
    without it. Docstrings and comments do not count (``module_digests``).
    """
    kind = get_kind(FAMILY)
    modules: set[str] = set()
    for spec in specs:
        modules.update(import_closure(kind.evaluator_modules(spec), PROJECT_PACKAGES, NOT_IN_KEYS))
    digests = module_digests(modules)
    return hashlib.sha256(json.dumps(digests, sort_keys=True).encode()).hexdigest()[:12], digests


def submitted_code(cls: type) -> dict:
    """The digest of the submitted class's code: its module and what it imports of its own package.

    Returns ``{"module": ..., "modules": {module: digest}, "digest": ...}`` (12 hex digits each).
    """
    module = cls.__module__
    closure = import_closure((module,), (module.split(".")[0],), NOT_IN_KEYS)
    digests = module_digests(closure)
    return {"module": module, "modules": digests,
            "digest": hashlib.sha256(json.dumps(digests, sort_keys=True).encode()).hexdigest()[:12]}


def machine() -> dict:
    """The kind of machine a run is made on: OS, architecture, CPU model, Python."""
    return {"system": platform.system(), "machine": platform.machine(), "cpu": _cpu_model(),
            "python": platform.python_version()}


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _plan_of(specs: list[RunSpec]) -> dict:
    plan = {}
    for track in SUBMITTED_TRACKS:
        runs = [s for s in specs if s.track == track]
        if runs:
            plan[track] = {"seeds": sorted({s.seed for s in runs}), "budget": runs[0].budget,
                           "objective": runs[0].objective, "robust_scores": runs[0].robust_scores}
    return plan


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f"{path.name}.tmp{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_submission(directory: Path, target: str, cls: type, records: list[RunRecord]) -> dict[str, Path]:
    """Write ``submission.json``, ``runs.csv`` and ``histories.csv`` of ``records`` into ``directory``.

    Every file is a function of the records, the code and the machine (no clock): an unchanged
    submission rewrites them byte for byte.

    Raises
    ------
    ValueError
        If a record failed or is not a submitted run.
    """
    bad = [r for r in records if not r.ok or r.spec.kind != FAMILY]
    if bad:
        raise ValueError(f"records: {len(bad)} failed or not submitted runs (first: {bad[0].spec.label} "
                         f"{bad[0].spec.track} seed {bad[0].spec.seed}: {bad[0].error or bad[0].spec.kind})")
    records = sorted(records, key=lambda r: (SUBMITTED_TRACKS.index(r.spec.track), r.spec.seed))
    specs = [r.spec for r in records]
    digest, modules = evaluator_digest(specs)
    record = {
        "format": FORMAT_VERSION, "name": specs[0].label, "target": target, "code": submitted_code(cls),
        **benchmark_version(), "evaluator": {"digest": digest, "modules": modules},
        "package_version": thermal_env.__version__, "libraries": environment_versions(),
        "kind_libraries": records[0].provenance.get("libraries", {}), "machine": machine(),
        "plan": _plan_of(specs),
        "runs": [{"spec": r.spec.as_dict(), "key": r.key, "config_hash": spec_hash(r.spec)} for r in records],
    }
    directory = Path(directory)
    files = {"record": directory / SUBMISSION_FILE, "runs": directory / RUNS_FILE,
             "histories": directory / HISTORIES_FILE}
    _atomic_write(files["runs"], runs_table(records).to_csv(index=False))
    _atomic_write(files["histories"], _histories_csv(records))
    _atomic_write(files["record"], json.dumps(record, indent=1, sort_keys=True, allow_nan=False) + "\n")
    return files


def _histories_csv(records: list[RunRecord]) -> str:
    lines = ["config_hash,evaluation,best_cost"]
    for rec in records:
        history, key, best = rec.history, spec_hash(rec.spec), math.inf
        for evaluation, cost in enumerate(history, start=1):
            if cost < best or evaluation in (1, len(history)):
                lines.append(f"{key},{evaluation},{float(cost)!r}")
                best = min(best, cost)
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class Submission:
    """A submission folder as read back: its record, its runs' table and histories, by ``config_hash``."""

    directory: Path
    record: dict
    runs: pd.DataFrame
    histories: dict[str, np.ndarray]

    @property
    def name(self) -> str:
        return self.record["name"]

    def specs(self) -> list[RunSpec]:
        return [RunSpec.from_dict(run["spec"]) for run in self.record["runs"]]


def load_submission(directory: Path) -> Submission:
    """Read a submission folder.

    Raises
    ------
    ValueError
        If a file is missing or unreadable, or the folder is not the submission its record names.
    """
    directory = Path(directory)
    try:
        record = json.loads((directory / SUBMISSION_FILE).read_text())
        runs = read_exact_csv(directory / RUNS_FILE)
        points = read_exact_csv(directory / HISTORIES_FILE)
    except (OSError, ValueError) as err:  # json.JSONDecodeError and pandas' parser errors are ValueErrors
        raise ValueError(f"{directory}: not a readable submission ({type(err).__name__}: {err})") from None
    missing = [k for k in ("format", "name", "runs", "plan", "evaluator", "benchmark") if k not in record]
    if missing:
        raise ValueError(f"{directory / SUBMISSION_FILE}: not a submission record (missing {missing})")
    if record["format"] != FORMAT_VERSION:
        raise ValueError(f"{directory / SUBMISSION_FILE}: format {record['format']}, this code reads {FORMAT_VERSION}")
    if record["name"] != directory.name:
        raise ValueError(f"{directory}: the record is of submission {record['name']!r}, the folder is {directory.name!r}")
    budgets = {run["config_hash"]: run["spec"]["budget"] for run in record["runs"]}
    histories = {key: _history(group, budgets.get(key, 0)) for key, group in points.groupby("config_hash")}
    absent = sorted(set(budgets) - set(histories))
    if absent or set(runs["config_hash"]) != set(budgets):
        raise ValueError(f"{directory}: runs.csv and histories.csv do not hold the record's runs (no history: {absent})")
    return Submission(directory, record, runs, histories)


def read_exact_csv(path: Path) -> pd.DataFrame:
    """A CSV whose floats read back bit for bit (pandas 3 parses round-trip by default; pandas 2
    only when asked, an option pandas 3 deprecates)."""
    exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
    return pd.read_csv(path, **exact)


def _history(points: pd.DataFrame, budget: int) -> np.ndarray:
    """The best-so-far history through ``points`` (evaluation, best cost at an improvement)."""
    evaluations = points["evaluation"].to_numpy(dtype=int)
    costs = points["best_cost"].to_numpy(dtype=float)
    history = np.empty(max(budget, int(evaluations.max())))
    ends = [*evaluations[1:] - 1, history.size]
    for start, end, cost in zip(evaluations - 1, ends, costs, strict=True):
        history[start:end] = cost
    return history


def refusal(submission: Submission, config: dict | None = None) -> str | None:
    """Why the leaderboard refuses ``submission`` (None: it is accepted).

    Refused: another benchmark version or problem revision, evaluation code whose digest is not
    this code's (computed from the recorded runs), no main-track runs, or, given the leaderboard's
    ``config`` (its header's: ``seeds``, ``budget``, ``long_seeds``, ...), another plan
    (:func:`plan_mismatch`).
    """
    record = submission.record
    ours = benchmark_version()
    for field in ("benchmark", "problem_revision"):
        if record.get(field) != ours[field]:
            return f"made under {field.replace('_', ' ')} {record.get(field)!r}, this benchmark is {ours[field]!r}"
    try:
        digest, modules = evaluator_digest(submission.specs())
    except (ValueError, TypeError, KeyError) as err:
        return f"its runs cannot be read as this code's runs ({type(err).__name__}: {err})"
    recorded = record["evaluator"]
    if recorded.get("digest") != digest:
        old = recorded.get("modules", {})
        changed = sorted(m for m in set(old) | set(modules) if old.get(m) != modules.get(m))
        return (f"made with other evaluation code (evaluator digest {recorded.get('digest')}, this code's {digest}; "
                f"differing modules: {', '.join(changed) or 'none listed'})")
    if "main" not in record["plan"]:
        return "it has no main-track runs"
    return plan_mismatch(record["plan"], config) if config else None


#: Each submitted track's seed count and budget in a leaderboard's config (None: 10x the main budget).
_CONFIG_KEYS = {"main": ("seeds", "budget"), "long": ("long_seeds", "long_budget"), "robust": ("robust_seeds", None)}


def plan_mismatch(plan: dict, config: dict) -> str | None:
    """How a submission's ``plan`` differs from the leaderboard's ``config`` (None: it does not).

    A track's seed count and budget must be the leaderboard's, for each track the leaderboard
    runs (a track it leaves out, with 0 seeds or budget, is not compared and not checked); the
    robust track's budget is the main one's.
    """
    for track, (seeds_key, budget_key) in _CONFIG_KEYS.items():
        seeds = config.get(seeds_key)
        budget = config.get(budget_key) if budget_key else config.get("budget")
        if not seeds or not budget:
            continue
        ran = plan.get(track)
        if ran is None:
            return f"it has no {track}-track runs, this leaderboard has {seeds} seeds of {budget} evaluations"
        if len(ran["seeds"]) != seeds or ran["budget"] != budget:
            return (f"made with {len(ran['seeds'])} {track}-track seeds of {ran['budget']} evaluations, this "
                    f"leaderboard's are {seeds} of {budget}")
    return None


@dataclass(frozen=True)
class Merged:
    """The submissions the leaderboard found: one comparison row per (submission, track, mode)
    (``table``, the content of ``submissions.csv``) and the refused folders with their reasons."""

    table: pd.DataFrame
    refused: tuple[tuple[str, str], ...]

    def __bool__(self) -> bool:
        return bool(len(self.table) or self.refused)


def merge(directory: Path | None, every_run: pd.DataFrame, config: dict) -> Merged:
    """Every submission folder in ``directory``, compared with LMPSO in ``every_run`` (the leaderboard's runs).

    A refused or unreadable folder is printed on stderr with its reason and listed in
    :attr:`Merged.refused`; the others give :func:`comparisons`' rows.
    """
    frames, refused = [], []
    folders = sorted(p for p in Path(directory).iterdir() if p.is_dir()) if directory and Path(directory).is_dir() else []
    for folder in folders:
        try:
            submission = load_submission(folder)
            reason = refusal(submission, config)
            if not reason:
                frames.append(comparisons(submission, every_run))
        except ValueError as err:
            reason = str(err)
        except (KeyError, TypeError, AttributeError) as err:  # a record or runs.csv of another layout
            reason = f"{folder}: not a readable submission ({type(err).__name__}: {err})"
        if reason:
            print(f"submission {folder.name} refused: {reason}", file=sys.stderr)
            refused.append((folder.name, reason))
    columns = ["submission", "track", "mode", "n", "median", "q1", "q3", "reference_median", *COMPARISON_COLUMNS]
    table = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=columns)
    return Merged(table[columns], tuple(refused))


def _values(runs: pd.DataFrame, track: str, mode: str, column: str) -> pd.Series:
    rows = runs[(runs["track"] == track) & (runs["mode"] == mode) & (runs["status"] == "ok")]
    return rows.set_index("seed")[column].astype(float)


def _comparands(submission: Submission) -> list[tuple[str, str, str]]:
    """(track, mode, column) of the family: each mode of the main track, the long track's
    objective, the robust track's test mean."""
    plan = submission.record["plan"]
    out = [("main", mode, "cost") for mode in MODES]
    if "long" in plan:
        out.append(("long", plan["long"]["objective"], "cost"))
    if "robust" in plan:
        out.append(("robust", MODES[0], "robust_test_mean"))
    return out


def comparisons(submission: Submission, every_run: pd.DataFrame) -> pd.DataFrame:
    """The family of ``submission``: it against LMPSO's runs of the same track, Holm over its rows.

    Unpaired or paired by the leaderboard's rule (``tables.coupled``: a submitted optimiser is
    never LMPSO, so unpaired: Mann-Whitney U, Hodges-Lehmann shift).
    """
    ours = submission.runs
    reference = every_run[(every_run["kind"] == "optimizer") & (every_run["controller"] == REFERENCE)]
    rows = []
    for track, mode, column in _comparands(submission):
        values = _values(ours, track, mode, column)
        ref = _values(reference, track, mode, column)
        med, q1, q3 = stats.summarise(values.to_numpy())
        row = {"submission": submission.name, "track": track, "mode": "test mean" if column != "cost" else mode,
               "n": int(values.notna().sum()), "median": med, "q1": q1, "q3": q3,
               "reference_median": stats.summarise(ref.to_numpy())[0] if len(ref) else math.nan}
        if len(ref):
            identity = {"kind": FAMILY, "name": submission.record["target"], "objective": mode, "track": track}
            lmpso = {"kind": "optimizer", "name": REFERENCE, "objective": mode, "track": track}
            row.update(comparison_row(stats.compare(values, ref, paired=coupled(identity, lmpso))))
        rows.append(row)
    table = pd.DataFrame(rows)
    for column in COMPARISON_COLUMNS:
        if column not in table:
            table[column] = "" if column in ("test", "verdict") else math.nan
    p = table["p_vs_ref"].astype(float)
    adjusted = stats.holm({i: v for i, v in enumerate(p)})
    table["p_vs_ref_holm"] = [adjusted[i] for i in range(len(table))]
    return table


def section(merged: Merged) -> list[str]:
    """The ``Submissions`` section of ``leaderboard.md`` (nothing without submissions)."""
    if not merged:
        return []
    from .tables import verdict_text

    md = ["## Submissions", "", (
        "Outside optimisers submitted with `thermal-bench submit` (`submissions/<name>/`, `docs/submissions.md`), "
        "each scored on the main, long and robust tracks with the standard seeds and budgets and compared with LMPSO "
        "unpaired (Mann-Whitney U, Hodges-Lehmann shift [95 % bootstrap interval], P(a run beats an LMPSO run)): "
        "on each mode's cost (main track), the tuning objective's cost at the long budget, and the robust track's "
        "test mean. Holm over each submission's own comparisons (the family `submitted`): a submission moves no "
        "p-value of the tables above. Rows: `submissions.csv`."), ""]
    headers = ["submission", "track", "mode", "n", "median [q1, q3]", "LMPSO median", "p (Holm)",
               "shift vs LMPSO [95 % CI]", "P(beats it) [95 % CI]", "verdict (ROPE 1 %)"]
    rows = []
    for _, r in merged.table.iterrows():
        tested = np.isfinite(r["diff_vs_ref_median"])
        rows.append([r["submission"], r["track"], r["mode"], str(r["n"]),
                     cell(r["median"], r["q1"], r["q3"], int(r["n"])), fmt(r["reference_median"]), p_text(r["p_vs_ref_holm"]),
                     f"{fmt(r['diff_vs_ref_median'])} [{fmt(r['diff_vs_ref_low'])}, {fmt(r['diff_vs_ref_high'])}]"
                     if tested else "n/a",
                     f"{r['p_beats_ref']:.2f} [{r['p_beats_ref_low']:.2f}, {r['p_beats_ref_high']:.2f}]"
                     if tested else "n/a",
                     verdict_text(r["verdict"], r["posterior_worse"], r["posterior_rope"], r["posterior_better"])
                     if tested else "n/a"])
    if rows:
        md += [markdown_table(headers, rows), ""]
    for name, reason in merged.refused:
        md += [f"- Refused: `{name}`: {reason}."]
    return md + ([""] if merged.refused else [])


def html_table(merged: Merged) -> str:
    """The submissions as a sortable table of the interactive report ("" without submissions)."""
    if not merged:
        return ""
    import html

    from . import html_report as h

    columns = [("submission", ("submission",), lambda r: h.text(r["submission"])),
               ("track", ("track",), lambda r: h.text(r["track"])), ("mode", ("mode",), lambda r: h.text(r["mode"])),
               ("n", ("n",), lambda r: h.integer(r["n"])),
               ("median [q1, q3]", ("median",), lambda r: h.Cell(html.escape(
                   cell(r["median"], r["q1"], r["q3"], int(r["n"]))), float(r["median"]))),
               ("LMPSO median", ("reference_median",), lambda r: h.number(r["reference_median"])),
               ("p (Holm)", ("p_vs_ref_holm",), lambda r: h.p_value(r["p_vs_ref_holm"])),
               ("shift vs LMPSO [95 % CI]", ("diff_vs_ref_median",),
                lambda r: h.interval(r["diff_vs_ref_median"], r["diff_vs_ref_low"], r["diff_vs_ref_high"])),
               ("P(beats it) [95 % CI]", ("p_beats_ref",),
                lambda r: h.interval(r["p_beats_ref"], r["p_beats_ref_low"], r["p_beats_ref_high"])),
               ("verdict", ("verdict",), lambda r: h.verdict(r["verdict"]))]
    parts = [h.frame_table("t-submissions", merged.table, columns, html.escape(
        "Each submission against LMPSO, unpaired (Mann-Whitney U), Holm over its own rows (docs/submissions.md)."))]
    if merged.refused:
        parts.append("<ul>" + "".join(f"<li>Refused: <code>{html.escape(n)}</code>: {html.escape(r)}</li>"
                                      for n, r in merged.refused) + "</ul>")
    return "\n".join(parts)


def write_merged(merged: Merged, out: Path) -> Path | None:
    """``submissions.csv`` in ``out`` (removed when there is no submission); its path, or None."""
    path = Path(out) / "submissions.csv"
    if not len(merged.table):
        path.unlink(missing_ok=True)
        return None
    buffer = io.StringIO()
    merged.table.to_csv(buffer, index=False)
    path.write_text(buffer.getvalue())
    return path
