"""Run third-party optimisers that use numpy's global random state, without leaking it.

pycma and pyswarms draw from ``np.random`` (the global ``RandomState``). Inside
:class:`PrivateGlobalRandom` the global state is the optimiser's own, seeded from its
``seed``; on leaving, the user's global state is put back untouched. Runs are therefore
reproducible per seed and invisible to any other code that uses ``np.random``.

The global state is one per process, so two threads must not both hold theirs at once (on a
multi-threaded Dask worker, two CMA-ES runs would otherwise draw from each other's state):
every such context holds :data:`GLOBAL_RANDOM_LOCK` from entering to leaving. The lock is
re-entrant, and other code that reseeds ``np.random`` while such optimisers run in other
threads (stable-baselines3's ``set_random_seed``, say) should hold it too.

:class:`CallbackDriven` turns a library that insists on calling the objective itself
(scipy's ``differential_evolution``, pyswarms) into ask/tell: the library runs in a worker
thread whose objective hands each batch to ``ask`` and waits for ``tell``. Only one of the two
threads runs at any time (``tell`` waits until the library has produced its next batch), so
the private random state and the optimiser's generator are never used concurrently.
"""

from __future__ import annotations

import queue
import threading

import numpy as np

from .base import Optimizer

__all__ = ["PrivateGlobalRandom", "CallbackDriven", "GLOBAL_RANDOM_LOCK"]

#: Held by every :class:`PrivateGlobalRandom` while its state is numpy's global one.
GLOBAL_RANDOM_LOCK = threading.RLock()


class PrivateGlobalRandom:
    """A context in which ``np.random``'s global state is a private, seeded one."""

    def __init__(self, seed: int) -> None:
        self._state = np.random.RandomState(seed).get_state()
        self._saved = None

    def __enter__(self):
        GLOBAL_RANDOM_LOCK.acquire()
        self._saved = np.random.get_state()
        np.random.set_state(self._state)
        return self

    def __exit__(self, *exc) -> None:
        try:
            self._state = np.random.get_state()
            np.random.set_state(self._saved)
            self._saved = None
        finally:
            GLOBAL_RANDOM_LOCK.release()


class _Stop(Exception):
    """Raised inside the library's objective to end its worker thread."""


class CallbackDriven(Optimizer):
    """Base of adapters for libraries that call the objective themselves.

    Subclasses implement ``_run(objective)``: run the library once, from a fresh start drawn
    from ``self.rng``, calling ``objective(X) -> F`` with batches of ``popsize`` points. If the
    library finishes before the budget does, it is restarted (counted in ``info["restarts"]``).
    """

    def __init__(self, bounds, *, seed=None, popsize: int = 20, max_iter: int = 30) -> None:
        super().__init__(bounds, seed=seed, popsize=popsize, max_iter=max_iter)
        self._random = PrivateGlobalRandom(int(self.rng.integers(2**32)))
        self._to_main: queue.Queue = queue.Queue(maxsize=1)
        self._to_worker: queue.Queue = queue.Queue(maxsize=1)
        self._thread: threading.Thread | None = None
        self._next: np.ndarray | None = None
        self.restarts = 0

    def _run(self, objective) -> None:
        raise NotImplementedError

    def _objective(self, X: np.ndarray) -> np.ndarray:
        self._to_main.put(("batch", np.array(X, dtype=float)))
        F = self._to_worker.get()
        if F is None:
            raise _Stop
        return F

    def _worker(self) -> None:
        try:
            while True:
                self._run(self._objective)
                self.restarts += 1
        except _Stop:
            pass
        except BaseException as err:  # hand the library's error to the caller of ask/tell
            self._to_main.put(("error", err))

    def _receive(self) -> np.ndarray:
        kind, payload = self._to_main.get()
        if kind == "error":
            raise RuntimeError(f"{self.name} failed inside its library: {payload!r}") from payload
        return payload

    def _ask(self) -> np.ndarray:
        if self._thread is None:
            self._thread = threading.Thread(target=self._worker, name=f"{self.name}-worker", daemon=True)
            with self._random:
                self._thread.start()
                self._next = self._receive()
        return self._next

    def _tell(self, X: np.ndarray, F: np.ndarray) -> None:
        full = np.full(self._next.shape[0], np.inf)
        full[: F.size] = F
        with self._random:
            self._to_worker.put(full)
            self._next = self._receive()

    def close(self) -> None:
        """End the library's worker thread (called by ``minimize`` at the end of a run)."""
        if self._thread is not None and self._thread.is_alive():
            with self._random:
                self._to_worker.put(None)
                self._thread.join()

    def _finish(self) -> None:
        self.close()

    def _info(self) -> dict:
        return {"restarts": self.restarts}

    def __del__(self) -> None:
        # Garbage collection may run in any thread, even in a library thread whose caller holds
        # GLOBAL_RANDOM_LOCK: only tell the worker to stop, without the lock and without joining.
        try:
            if self._thread is not None and self._thread.is_alive():
                self._to_worker.put_nowait(None)
        except Exception:
            pass
