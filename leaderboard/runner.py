"""Runs of the leaderboard: what one run is, how it is executed, stored and resumed.

A run is a :class:`RunSpec`: an optimiser tuning the gain set with one seed, a gain-set
baseline, or a PPO agent. :func:`execute_run` performs it and evaluates the resulting
controller in every mode. :class:`RunStore` writes each finished run at once and atomically
to ``<out>/store/<run key>.json``; :func:`run_all` skips what is stored, so an interrupted
leaderboard loses nothing and resumes. Runs execute in this process (``jobs=1``), in local
processes, or on a Dask cluster; each run depends only on its spec, so the three give the
same results.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import json
import os
import time
import traceback
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path

import numpy as np

import thermal_env
from thermal_env import MODES, evaluate, evaluate_batch

__all__ = ["RunSpec", "RunStore", "execute_run", "run_all", "versions", "OBJECTIVES"]

#: The objectives an optimiser can tune for: the paper's nominal cost, or the mean cost over
#: the three modes of the paper (nominal, disturbance, composite).
OBJECTIVES = {"nominal": ("nominal",), "robust": ("nominal", "disturbance", "composite")}


@dataclass(frozen=True)
class RunSpec:
    """One run of the leaderboard."""

    kind: str  # "optimizer", "baseline" or "ppo"
    name: str  # optimiser name, baseline name, or PPO action type
    label: str  # the controller's name in the tables
    seed: int = 0
    budget: int = 0  # evaluations (optimisers) or training steps (PPO)
    objective: str = "nominal"
    options: tuple = field(default_factory=tuple)  # (key, value) pairs for the optimiser

    def key(self) -> str:
        """Content hash of the spec and the versions that determine its result."""
        payload = json.dumps({"spec": asdict(self), "versions": versions()}, sort_keys=True, default=str)
        return f"{self.label}-s{self.seed}-{hashlib.sha256(payload.encode()).hexdigest()[:10]}"


def versions() -> dict[str, str]:
    """Versions of the package and of the libraries that shape its numbers."""
    return dict(_versions())


@functools.cache  # built whole before it is stored: two threads never see a half-filled dict
def _versions() -> tuple[tuple[str, str], ...]:
    found = []
    for dist in ("thermal-fopdt-bench", "numpy", "numba", "scipy", "cma"):
        try:
            found.append((dist, importlib.metadata.version(dist)))
        except importlib.metadata.PackageNotFoundError:
            found.append((dist, "none"))
    return tuple(found)


def objective_function(objective: str):
    """The batch objective of ``objective``: (n, 8) gain sets -> (n,) costs."""
    modes = OBJECTIVES[objective]
    if len(modes) == 1:
        return lambda X: evaluate_batch(X, modes[0])["cost"]
    return lambda X: np.mean([evaluate_batch(X, mode)["cost"] for mode in modes], axis=0)


def execute_run(spec: RunSpec, ppo_dir: str | None = None) -> dict:
    """Perform one run; never raises: a failure is returned as a record with its error."""
    start = time.perf_counter()
    record = {"key": spec.key(), "spec": asdict(spec), "versions": versions()}
    try:
        record.update(_perform(spec, ppo_dir))
        record["status"] = "ok"
        record["error"] = ""
    except Exception as err:  # recorded, and the leaderboard goes on
        record["status"] = "failed"
        record["error"] = f"{type(err).__name__}: {err}"
        record["traceback"] = traceback.format_exc()
    record["wall_time_s"] = time.perf_counter() - start
    return record


def _perform(spec: RunSpec, ppo_dir: str | None) -> dict:
    if spec.kind == "optimizer":
        import optimizers

        cls = optimizers.get(spec.name)
        opt = cls(thermal_env.GainSet.bounds(), seed=spec.seed, **dict(spec.options))
        result = opt.minimize(objective_function(spec.objective), spec.budget)
        gains = result.x
        metrics = {mode: evaluate(gains, mode) for mode in MODES}
        return {"gains": gains.tolist(), "metrics": metrics, "history": result.history.tolist(),
                "info": _json_ready(result.info)}
    if spec.kind == "baseline":
        import baselines

        gains = baselines.get(spec.name).to_array()
        return {"gains": gains.tolist(), "metrics": {mode: evaluate(gains, mode) for mode in MODES}}
    if spec.kind == "ppo":
        import dataclasses

        from baselines import ppo

        config = dataclasses.replace(ppo.default_config(spec.name), total_timesteps=spec.budget, seed=spec.seed)
        agent = ppo.load_or_train(config, Path(ppo_dir) if ppo_dir else ppo.DEFAULT_DIR, progress=False)
        gains = np.array(config.base_gains) if spec.name == "gains" else np.full(8, np.nan)
        return {"gains": gains.tolist(), "metrics": {mode: ppo.evaluate_agent(agent, mode) for mode in MODES},
                "info": {"env_steps_per_s_training": agent.info["env_steps_per_s"], "model": str(agent.directory)}}
    raise ValueError(f"unknown run kind {spec.kind!r}")


def _json_ready(value):
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


class RunStore:
    """Finished runs as one JSON file each, written atomically (write, then rename)."""

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)

    def path(self, key: str) -> Path:
        return self.directory / f"{key}.json"

    def load(self, key: str) -> dict | None:
        path = self.path(key)
        if not path.is_file():
            return None
        return json.loads(path.read_text())

    def save(self, record: dict) -> None:
        path = self.path(record["key"])
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps(record, allow_nan=True))
        os.replace(tmp, path)


def _worker_init() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def run_all(specs: Iterable[RunSpec], store: RunStore, *, jobs: int = 1, dask_scheduler: str | None = None,
            ppo_dir: str | None = None, progress: bool = True) -> tuple[list[dict], int]:
    """Execute every spec not yet stored (or stored as failed).

    Returns all records in spec order, and how many of them came from the store.

    Parameters
    ----------
    jobs : int
        Local processes (1 runs in this process).
    dask_scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:port``); replaces ``jobs``.
    """
    from tqdm.auto import tqdm

    specs = list(specs)
    records: dict[str, dict] = {}
    todo = []
    for spec in specs:
        stored = store.load(spec.key())
        if stored is not None and stored["status"] == "ok":
            records[spec.key()] = stored
        else:
            todo.append(spec)
    bar = tqdm(total=len(specs), initial=len(specs) - len(todo), desc="runs", unit="run", disable=not progress)

    def finished(record: dict) -> None:
        store.save(record)
        records[record["key"]] = record
        bar.update(1)

    try:
        if dask_scheduler:
            from distributed import Client
            from distributed import as_completed as dask_completed

            with Client(dask_scheduler) as client:
                futures = client.map(execute_run, todo, ppo_dir=ppo_dir, pure=False)
                for future in dask_completed(futures):
                    finished(future.result())
        elif jobs > 1 and len(todo) > 1:
            with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn"), initializer=_worker_init) as pool:
                futures = [pool.submit(execute_run, spec, ppo_dir) for spec in todo]
                for future in as_completed(futures):
                    finished(future.result())
        else:
            for spec in todo:
                finished(execute_run(spec, ppo_dir))
    finally:
        bar.close()
    return [records[spec.key()] for spec in specs], len(specs) - len(todo)
