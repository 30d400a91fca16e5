"""Runs of the leaderboard: what one run is, and how runs are executed, stored and resumed.

A run is a :class:`RunSpec`: an optimiser tuning the gain set with one seed, a gain-set
baseline, a model-based reference, or an RL agent. :func:`execute_run` performs it and evaluates the resulting
controller in every mode. :func:`run_all` skips what the :class:`~leaderboard.store.RunStore`
holds and saves each finished run at once, so an interrupted leaderboard loses nothing.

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

An RL run whose agent is saved (``rl_dir``) is an evaluation like the others; one whose agent
must be trained executes in this process, after the others, says so and shows its progress
(``thermal-bench train-rl --jobs 2`` trains them all beforehand, two at a time). With Dask,
RL runs always execute here: the workers may not hold the agent files.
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
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path

import numpy as np

import thermal_env
from thermal_env import MODES, evaluate, evaluate_batch

from .robust import batch_scores, gain_set_scores, scores, training_set
from .store import RunStore, provenance, run_key

__all__ = ["RunSpec", "execute_run", "run_all", "Outcome", "RunnerError", "Interrupted", "OBJECTIVES",
           "TRACKS", "MAX_POOL_RESTARTS"]

#: The objectives an optimiser can tune for, as the scenarios whose mean cost it minimises: the
#: cost in one mode (the paper's is ``nominal``), or ``robust``, the mean cost over the robust
#: track's 16 training scenarios (``leaderboard.robust``).
OBJECTIVES = {**{mode: (mode,) for mode in MODES}, "robust": training_set()}

#: What a run is for: the main experiment, the Levy-index sensitivity, the long-budget ranking
#: (10x the paper's budget), the long searches of the best-known costs, or the robust track
#: (optimisers tuned on the training scenarios).
TRACKS = ("main", "robust", "beta", "long", "best_known")

#: The modes of the step-response figures: an RL or reference record holds its agent's response in each
#: (an agent, unlike a gain set, cannot be re-simulated from the record).
RESPONSE_MODES = ("nominal", "disturbance", "composite")

#: How often a broken local process pool is replaced before the leaderboard gives up.
MAX_POOL_RESTARTS = 3


@dataclass(frozen=True)
class RunSpec:
    """One run of the leaderboard."""

    kind: str  # "optimizer", "baseline", "reference" (model-based) or "rl"
    name: str  # optimiser name, baseline or reference name, or RL agent (baselines.rl.AGENTS)
    label: str  # the controller's name in the tables
    seed: int = 0
    budget: int = 0  # evaluations (optimisers) or training episodes (RL)
    objective: str = "nominal"
    options: tuple = field(default_factory=tuple)  # (key, value) pairs for the optimiser
    track: str = "main"  # one of TRACKS
    robust_scores: bool = False  # also score the controller on the robust track's training and test sets

    def key(self) -> str:
        """The run key: a hash of the spec, the library versions and the code (``store.run_key``)."""
        return run_key(self)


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

    records: list[dict]
    reused: int  # records served by the store
    corrupt: list[Path]  # store files that were unreadable, moved aside and run again

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.records if r["status"] != "ok"]


def objective_function(objective: str, workers: int | None = None):
    """The batch objective of ``objective``: (n, 8) gain sets -> (n,) costs, on ``workers`` threads."""
    scenarios = OBJECTIVES[objective]
    if len(scenarios) == 1:
        return lambda X: evaluate_batch(X, scenarios[0], workers=workers)["cost"]
    return lambda X: np.mean([evaluate_batch(X, s, workers=workers)["cost"] for s in scenarios], axis=0)


def _gain_set_analysis(gains: np.ndarray, robust_scores: bool) -> dict:
    """What a gain-set run records besides its metrics: its margins, and its robust-track scores."""
    from thermal_env.margins import linearised_pid, pid_margins

    analysis = {"margins": pid_margins(*linearised_pid(gains)).as_dict()}
    if robust_scores:
        analysis["robust"] = gain_set_scores(gains)
    return analysis


def execute_run(spec: RunSpec, key: str | None = None, rl_dir: str | None = None, progress: bool = False,
                workers: int | None = None) -> dict:
    """Perform one run; never raises: a failure is returned as a record with its error.

    ``key`` is the run key the caller computed (default: ``spec.key()``); the record also holds
    the provenance seen where the run executed, so that a remote worker running other code is
    caught. ``workers`` is passed to ``evaluate_batch`` (its default: every core for a batch).
    """
    start = time.perf_counter()
    record = {"key": key or spec.key(), "spec": asdict(spec), "versions": {}, "code": ""}
    try:
        record.update(provenance(spec))
        record.update(_perform(spec, rl_dir, progress, workers))
        record["status"] = "ok"
        record["error"] = ""
    except Exception as err:  # recorded, and the leaderboard goes on
        record["status"] = "failed"
        record["error"] = f"{type(err).__name__}: {err}"
        record["traceback"] = traceback.format_exc()
    record["wall_time_s"] = time.perf_counter() - start
    return record


def _perform(spec: RunSpec, rl_dir: str | None, progress: bool, workers: int | None) -> dict:
    if spec.kind == "optimizer":
        import optimizers

        cls = optimizers.get(spec.name)
        opt = cls(thermal_env.GainSet.bounds(), seed=spec.seed, **dict(spec.options))
        result = opt.minimize(objective_function(spec.objective, workers), spec.budget)
        gains = result.x
        metrics = {mode: evaluate(gains, mode) for mode in MODES}
        analysis = _gain_set_analysis(gains, spec.robust_scores) if spec.track in ("main", "robust") else {}
        return {"gains": gains.tolist(), "metrics": metrics, "history": result.history.tolist(), "popsize": opt.popsize,
                "info": _json_ready(result.info), **analysis}
    if spec.kind == "baseline":
        import baselines

        gains = baselines.get(spec.name).to_array()
        return {"gains": gains.tolist(), "metrics": {mode: evaluate(gains, mode) for mode in MODES},
                **_gain_set_analysis(gains, spec.robust_scores)}
    if spec.kind == "reference":
        return _reference_record(spec.name, spec.robust_scores)
    if spec.kind == "rl":
        return _rl_record(spec, rl_dir, progress)
    raise ValueError(f"unknown run kind {spec.kind!r}")


def _policy_episodes(simulate: Callable[[str], thermal_env.Trajectory], evaluate: Callable[[str], dict]) -> dict:
    """A policy's ``metrics`` in every mode and its recorded ``trajectories`` in RESPONSE_MODES,
    one episode per mode (a recorded episode gives its mode's metrics too)."""
    trajectories = {mode: simulate(mode) for mode in RESPONSE_MODES}
    metrics = {mode: trajectories[mode].metrics if mode in trajectories else evaluate(mode) for mode in MODES}
    return {"metrics": metrics,
            "trajectories": {m: {"y": t.y.tolist(), "u": t.u.tolist()} for m, t in trajectories.items()}}


def _reference_record(name: str, robust_scores: bool) -> dict:
    """A model-based reference controller in every mode, on the robust track, and its responses."""
    from baselines import model_based

    def episode(scenario, simulate: bool = False):
        policy, interval = model_based.reference_policy(name)
        run = thermal_env.simulate_policy if simulate else thermal_env.evaluate_policy
        return run(policy, scenario, action_type="heater", control_interval_s=interval)

    record = {"gains": [float("nan")] * 8,
              **_policy_episodes(lambda mode: episode(mode, simulate=True), episode)}
    if robust_scores:
        record["robust"] = scores(lambda scenario: episode(scenario)["cost"])
    return record


def rl_recipe(spec: RunSpec):
    """The :class:`baselines.rl.AgentRecipe` of an RL run (``options`` may ask for the tiny one)."""
    from baselines import rl

    return rl.tiny(spec.name, spec.seed) if dict(spec.options).get("tiny") else rl.recipe(spec.name, spec.seed)


def _rl_record(spec: RunSpec, rl_dir: str | None, progress: bool) -> dict:
    """An RL agent's snapshot at ``spec.budget`` episodes in every mode (trained first if it is not
    saved), its responses, its training curve and, with ``robust_scores``, its robust-track scores."""
    from baselines import rl
    from optimizers.isolation import GLOBAL_RANDOM_LOCK

    recipe = rl_recipe(spec)
    # stable-baselines3 seeds numpy's and torch's global generators: never beside a thread
    # that holds a private global state (optimizers.isolation).
    with GLOBAL_RANDOM_LOCK:
        agent = rl.load_or_train(recipe, spec.budget, Path(rl_dir) if rl_dir else rl.DEFAULT_DIR, progress=progress)
        record = {"gains": [float("nan")] * 8,
                  **_policy_episodes(lambda mode: rl.agent_trajectory(agent, mode), lambda mode: rl.evaluate_agent(agent, mode))}
        if spec.robust_scores:
            record["robust"] = batch_scores(lambda scenarios: [m["cost"] for m in rl.evaluate_agent_many(agent, scenarios)])
    info = agent.info
    record["info"] = {"train_seconds": info["train_seconds"], "env_steps_per_s": info["env_steps_per_s"],
                      "curve": [c for c in info["curve"] if c[0] <= spec.budget],
                      "train_costs": [c for c in info["train_costs"] if c[0] <= spec.budget]}
    return record


def _json_ready(value):
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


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
        Show a progress bar.

    Raises
    ------
    Interrupted
        On Ctrl-C, once the workers are stopped; what finished is saved.
    RunnerError
        If local worker processes keep dying, a Dask task kills its workers, or the scheduler
        cannot be reached; what finished is saved.
    """
    from tqdm.auto import tqdm

    specs = list(specs)
    keys = [spec.key() for spec in specs]
    records: dict[str, dict] = {}
    todo = []
    for spec, key in zip(specs, keys, strict=True):
        stored = store.load(key)
        if stored is not None and stored["status"] == "ok":
            records[key] = stored
        else:
            todo.append((spec, key))
    reused = len(records)
    bar = tqdm(total=len(specs), initial=reused, desc="runs", unit="run", disable=not progress)

    def finished(record: dict) -> None:
        store.save(record)
        records[record["key"]] = record
        bar.update(1)

    # An RL run whose agent must be trained runs here, with its progress shown; one whose agent
    # is saved is an evaluation like any other and goes to the local processes (a Dask worker
    # may not hold the agent files: those stay here too).
    here = [item for item in todo if item[0].kind == "rl" and (dask_scheduler or not _rl_saved(item[0], rl_dir))]
    remote = [item for item in todo if item not in here]
    try:
        if dask_scheduler:
            _run_on_dask(remote, dask_scheduler, finished)
        elif jobs > 1 and len(remote) > 1:
            _run_in_processes(remote, jobs, finished, rl_dir)
        else:
            for spec, key in remote:
                finished(execute_run(spec, key, rl_dir))
        for spec, key in here:
            _announce_training(spec, rl_dir, bar)
            finished(execute_run(spec, key, rl_dir, progress=progress))
    except KeyboardInterrupt:
        raise Interrupted(_saved(records), len(specs), store.directory) from None
    except RunnerError as err:
        raise RunnerError(f"{err}\n{_saved(records)} of {len(specs)} runs saved in {store.directory}; "
                          "rerun the same command to resume") from None
    finally:
        bar.close()
    return Outcome([records[key] for key in keys], reused, list(store.corrupt))


def _saved(records: dict[str, dict]) -> int:
    return sum(r["status"] == "ok" for r in records.values())


def _rl_saved(spec: RunSpec, rl_dir: str | None) -> bool:
    import importlib.util

    if importlib.util.find_spec("stable_baselines3") is None:
        return False  # no 'rl' extra: the run fails here, and its record says why
    from baselines import rl

    return rl.is_cached(rl_recipe(spec), Path(rl_dir) if rl_dir else rl.DEFAULT_DIR)


def _announce_training(spec: RunSpec, rl_dir: str | None, bar) -> None:
    import importlib.util

    if importlib.util.find_spec("stable_baselines3") is None or _rl_saved(spec, rl_dir):
        return  # saved, or no 'rl' extra (the run fails, and its record says why)
    from baselines import rl

    recipe = rl_recipe(spec)
    bar.write(f"training the RL agent {recipe.name} seed {recipe.seed} ({recipe.budget_episodes:,} episodes; "
              f"not saved in {Path(rl_dir) if rl_dir else rl.DEFAULT_DIR}; 'thermal-bench train-rl --jobs 2' trains "
              "them all, two at a time)", file=sys.stderr)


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
                finished(_checked(record, specs[record["key"]]))
        except BaseException:
            client.cancel(futures)
            raise


def _checked(record: dict, spec: RunSpec) -> dict:
    """``record``, or a failed one if it was computed with other code or libraries than this machine's."""
    expected = provenance(spec)
    seen = {k: record.get(k) for k in expected}
    if seen == expected:
        return record
    differ = [k for k in expected if seen[k] != expected[k]]
    return {**record, "status": "failed",
            "error": f"RunnerError: the worker's {' and '.join(differ)} differ from this machine's "
                     f"({seen} against {expected}); install the same code on every worker"}
