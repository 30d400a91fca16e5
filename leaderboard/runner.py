"""Scheduling the leaderboard's runs: in this process, in local processes, or on a Dask cluster.

A run is a :class:`~leaderboard.records.RunSpec`; its kind (``leaderboard.kinds``) performs it
and says what its key covers. This module only decides where and when runs execute:
:func:`run_all` skips what the :class:`~leaderboard.store.RunStore` holds and saves each
finished run at once, so an interrupted leaderboard loses nothing.

Runs execute in this process (``jobs=1``; each run's evaluations then use every core), in
local processes, or on a Dask cluster (one core per run: the processes or the worker's threads
are the parallelism); each run depends only on its spec, so the three give the same records.
Faults:

* a local worker process that dies (killed, out of memory) breaks the pool: the runs it lost
  are run again in a new pool, up to :data:`MAX_POOL_RESTARTS` times, then :class:`RunnerError`;
* a Dask worker that dies: the scheduler runs its tasks elsewhere; a task that has killed
  ``distributed.scheduler.allowed-failures`` workers ends the leaderboard with :class:`RunnerError`;
* a Dask worker whose code or libraries differ from this machine's: its records are failed runs;
* Ctrl-C: worker processes are stopped at once and :class:`Interrupted` says what is saved.

A run whose kind says it must execute here (``RunKind.runs_here``: an RL agent still to train,
or any RL run with Dask, whose workers may not hold the agent files) runs in this process
after the others, with its announcement and progress shown.
"""

from __future__ import annotations

import functools
import os
import signal
import sys
import time
import traceback
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, replace
from multiprocessing import get_context
from pathlib import Path

from .keys import environment_versions, provenance
from .kinds import RunContext
from .records import RunRecord, RunSpec
from .store import RunStore

__all__ = ["execute_run", "run_all", "Outcome", "RunnerError", "Interrupted", "MAX_POOL_RESTARTS", "context_for"]

#: How often a broken local process pool is replaced before the leaderboard gives up.
MAX_POOL_RESTARTS = 3


class RunnerError(RuntimeError):
    """The runs cannot go on (worker processes keep dying, no scheduler); the message says why."""


class Interrupted(Exception):
    """Ctrl-C during :func:`run_all`: ``saved`` of ``total`` runs are in the store at ``directory``."""

    def __init__(self, saved: int, total: int, directory: Path) -> None:
        super().__init__(f"interrupted: {saved} of {total} runs saved in {directory}; "
                         "rerun the same command to resume")
        self.saved, self.total, self.directory = saved, total, directory


@dataclass
class Outcome:
    """What :func:`run_all` did: every record in spec order, and where they came from."""

    records: list[RunRecord]
    reused: int  # records served by the store
    corrupt: list[Path]  # store files that were unreadable, moved aside and run again

    @property
    def failed(self) -> list[RunRecord]:
        return [r for r in self.records if not r.ok]


def context_for(rl_dir: str | Path | None = None, *, workers: int | None = None, progress: bool = False,
                distributed: bool = False) -> RunContext:
    """The :class:`RunContext` of runs with the RL agents in ``rl_dir`` (default ``baselines.rl.DEFAULT_DIR``)."""
    if rl_dir is None:
        from baselines.rl import DEFAULT_DIR

        rl_dir = DEFAULT_DIR
    return RunContext(Path(rl_dir), workers=workers, progress=progress, distributed=distributed)


def execute_run(spec: RunSpec, key: str | None = None, rl_dir: str | None = None, progress: bool = False,
                workers: int | None = None) -> RunRecord:
    """Perform one run; never raises: a failure is returned as a record with its error.

    ``key`` is the run key the caller computed (default: ``spec.key()``); the record also holds
    the provenance seen where the run executed, so that a remote worker running other code is
    caught. ``workers`` is passed to ``evaluate_batch`` (its default: every core for a batch).
    """
    start = time.perf_counter()
    record = RunRecord(key=key or spec.key(), spec=spec, versions=environment_versions())
    try:
        record.provenance = provenance(spec)
        result = spec.run_kind.perform(spec, context_for(rl_dir, workers=workers, progress=progress))
        record = replace(record, **result)
    except Exception as err:  # recorded, and the leaderboard goes on
        record = record.failed(f"{type(err).__name__}: {err}", traceback.format_exc())
    record.wall_time_s = time.perf_counter() - start
    return record


def run_all(specs: Iterable[RunSpec], store: RunStore, *, jobs: int = 1, dask_scheduler: str | None = None,
            rl_dir: str | None = None, progress: bool = True) -> Outcome:
    """Execute every spec that ``store`` does not hold as finished; save each run as it ends.

    Parameters
    ----------
    specs : iterable of RunSpec
    store : RunStore
    jobs : int
        Local processes (1 runs in this process).
    dask_scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:port``); replaces ``jobs``.
    rl_dir : str, optional
        The RL agents' directory (default ``baselines.rl.DEFAULT_DIR``).
    progress : bool
        Show a progress bar, weighted by each run's expected cost (``RunKind.expected_cost``).

    Raises
    ------
    Interrupted
        On Ctrl-C, once the workers are stopped; what finished is saved.
    RunnerError
        If local worker processes keep dying, a Dask task kills its workers, or the scheduler
        cannot be reached; what finished is saved.
    """
    specs = list(specs)
    keys = [spec.key() for spec in specs]
    context = context_for(rl_dir, progress=progress, distributed=bool(dask_scheduler))
    records: dict[str, RunRecord] = {}
    todo = []
    for spec, key in zip(specs, keys, strict=True):
        stored = store.load(key)
        if stored is not None and stored.ok:
            records[key] = stored
        else:
            todo.append((spec, key))
    reused = len(records)
    # Runs that must execute here go last: the others' processes start at once.
    here = [item for item in todo if item[0].run_kind.runs_here(item[0], context)]
    remote = [item for item in todo if item not in here]
    bar = _Progress(remote + here, context, len(specs), reused, parallel=1 if not dask_scheduler and jobs <= 1 else jobs,
                    enabled=progress)

    def finished(record: RunRecord) -> None:
        store.save(record)
        records[record.key] = record
        bar.finished(record.key)

    try:
        if dask_scheduler:
            _run_on_dask(remote, dask_scheduler, finished)
        elif jobs > 1 and len(remote) > 1:
            _run_in_processes(remote, jobs, finished, rl_dir)
        else:
            for spec, key in remote:
                finished(execute_run(spec, key, rl_dir))
        for spec, key in here:
            message = spec.run_kind.announce(spec, context)
            if message:
                bar.write(message)
            finished(execute_run(spec, key, rl_dir, progress=progress))
    except KeyboardInterrupt:
        raise Interrupted(_saved(records), len(specs), store.directory) from None
    except RunnerError as err:
        raise RunnerError(f"{err}\n{_saved(records)} of {len(specs)} runs saved in {store.directory}; "
                          "rerun the same command to resume") from None
    finally:
        bar.close()
    return Outcome([records[key] for key in keys], reused, list(store.corrupt))


def _saved(records: dict[str, RunRecord]) -> int:
    return sum(r.ok for r in records.values())


class _Progress:
    """A progress bar over the runs to compute, each weighted by its expected seconds, so that
    the estimate is honest from the start although the longest runs go first; it names the
    tracks of the runs in flight."""

    def __init__(self, todo: list, context: RunContext, total: int, reused: int, parallel: int, enabled: bool) -> None:
        from tqdm.auto import tqdm

        self.weights = {key: spec.run_kind.expected_cost(spec, context) for spec, key in todo}
        self.tracks = {key: spec.track for spec, key in todo}
        self.pending = [key for _, key in todo]
        self.done, self.total, self.parallel = reused, total, max(1, parallel)
        self.bar = tqdm(total=sum(self.weights.values()), disable=not enabled,
                        bar_format="{percentage:3.0f}%|{bar}| {desc} [{elapsed}<{remaining}]")
        self._describe()

    def _describe(self) -> None:
        running = sorted(dict.fromkeys(self.tracks[k] for k in self.pending[: self.parallel]))
        self.bar.set_description_str(f"{self.done}/{self.total} runs" + (f", running: {', '.join(running)}" if running else ""))

    def finished(self, key: str) -> None:
        self.done += 1
        if key in self.weights:
            self.pending.remove(key)
            self.bar.update(self.weights[key])
        self._describe()

    def write(self, message: str) -> None:
        self.bar.write(message, file=sys.stderr)

    def close(self) -> None:
        self.bar.close()


def remote_workers() -> int:
    """Threads per run on local worker processes and Dask workers: 1, or ``$THERMAL_ENV_WORKERS``.

    The processes (or a Dask worker's threads) are the parallelism there; a run that also used
    every core would oversubscribe the machine.
    """
    from thermal_env.lanes import WORKERS_ENV, check_workers

    return check_workers(os.environ.get(WORKERS_ENV, "1"), WORKERS_ENV)


def _worker_init() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    # Ctrl-C reaches the whole process group: the parent stops the workers, they must not
    # print a traceback each.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_in_processes(todo: list, jobs: int, finished: Callable[[dict], None], rl_dir: str | None = None) -> None:
    """Run ``todo`` on ``jobs`` spawned processes; replace a broken pool and rerun what it lost."""
    pending = dict((key, spec) for spec, key in todo)
    for _ in range(MAX_POOL_RESTARTS + 1):
        pool = ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn"), initializer=_worker_init)
        # one core per run: the processes are the parallelism
        futures = {pool.submit(execute_run, spec, key, rl_dir, workers=remote_workers()): key
                   for key, spec in pending.items()}
        try:
            while futures:
                done, _ = wait(futures, return_when=FIRST_COMPLETED)
                for future in done:
                    key = futures.pop(future)
                    finished(future.result())
                    del pending[key]
            pool.shutdown()
            return
        except BrokenProcessPool:
            for future, key in futures.items():  # runs that ended before the pool broke are kept
                if future.done() and not future.cancelled() and future.exception() is None:
                    finished(future.result())
                    del pending[key]
            print(f"a worker process died; running its {len(pending)} unfinished runs again in a new pool",
                  file=sys.stderr)
            _stop(pool)
        except BaseException:
            _stop(pool)
            raise
    raise RunnerError(f"worker processes died {MAX_POOL_RESTARTS + 1} times (killed, or out of memory?); "
                      f"{len(pending)} runs did not finish")


def _stop(pool: ProcessPoolExecutor) -> None:
    """Stop a pool now: cancel what has not started and end the running workers."""
    # ProcessPoolExecutor terminates its workers itself only from Python 3.14 on
    # (terminate_workers); before, its process table is the only handle on them.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(timeout=5)


def _run_on_dask(todo: list, address: str, finished: Callable[[dict], None]) -> None:
    """Run ``todo`` on the Dask cluster at ``address``; check each record's provenance."""
    try:
        from distributed import Client, as_completed
        from distributed.scheduler import KilledWorker
    except ImportError as err:
        raise RunnerError("--dask-scheduler needs the 'dask' extra: pip install 'thermal-fopdt-bench[dask]'") from err
    try:
        client = Client(address, timeout="20s")
    except (OSError, TimeoutError) as err:
        raise RunnerError(f"cannot reach the Dask scheduler at {address} ({err})") from None
    with client:
        specs = {key: spec for spec, key in todo}
        # one core per run: a worker's threads are the parallelism
        # (client.map's own ``workers`` names Dask workers: the argument goes in a partial)
        futures = client.map(functools.partial(execute_run, workers=remote_workers()), list(specs.values()), list(specs),
                             key=[f"run-{k}" for k in specs])
        try:
            for future in as_completed(futures):
                try:
                    record = future.result()
                except KilledWorker as err:
                    raise RunnerError(f"a run killed every Dask worker it ran on ({err}); it is not saved") from None
                finished(_checked(record, specs[record.key]))
        except BaseException:
            client.cancel(futures)
            raise


def _checked(record: RunRecord, spec: RunSpec) -> RunRecord:
    """``record``, or a failed one if it was computed with other code or libraries than this machine's."""
    if not record.ok or record.provenance == provenance(spec):
        return record
    from .keys import explain

    return record.failed(f"RunnerError: the worker's code or libraries differ from this machine's "
                         f"({explain(provenance(spec), record.provenance)}); install the same code on every worker")
