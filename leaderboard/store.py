"""The run store and its run key.

Each finished run is one JSON file, ``<store>/<run key>.json``, written atomically (a temporary
file, then a rename), so a run is stored whole or not at all. The run key is a hash of

* the run's spec (kind, name, seed, budget, objective, options),
* the versions of every library in :data:`thermal_env.provenance.LIBRARIES`,
* a digest of the code the run executes (:func:`thermal_env.provenance.code_digest`):
  ``thermal_env``, ``leaderboard.runner`` and ``leaderboard.robust`` always, ``optimizers`` for optimiser runs (and the
  module of a plug-in optimiser defined elsewhere), ``baselines`` for baselines and PPO.

So a changed library version or a changed line of that code gives new keys, and the runs are
recomputed; an unchanged checkout finds every run again. Docstrings and comments do not count.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict
from pathlib import Path

from thermal_env.provenance import code_digest, library_versions

__all__ = ["RunStore", "run_key", "provenance", "code_modules", "spec_hash"]

#: What a stored record must hold to be used.
_REQUIRED = ("key", "spec", "status", "error")


def code_modules(spec) -> tuple[str, ...]:
    """The modules and packages whose code shapes the result of ``spec``."""
    modules = ["thermal_env", "leaderboard.runner", "leaderboard.robust"]
    if spec.kind == "optimizer":
        import optimizers

        modules.append("optimizers")
        module = optimizers.get(spec.name).__module__
        if module.split(".")[0] != "optimizers":  # a plug-in: its own module counts too
            modules.append(module)
    else:
        modules.append("baselines")
    return tuple(modules)


def provenance(spec) -> dict:
    """The library versions and the code digest that ``spec``'s result depends on."""
    return {"versions": library_versions(), "code": code_digest(*code_modules(spec))}


def spec_hash(spec) -> str:
    """A 10-hex-digit hash of the spec alone (a RunSpec or its dict): the run's identity in ``runs.csv``."""
    data = spec if isinstance(spec, dict) else asdict(spec)
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:10]


def run_key(spec) -> str:
    """``<label>-s<seed>-<hash of the spec and its provenance>``: the file name of its record."""
    payload = json.dumps({"spec": asdict(spec), **provenance(spec)}, sort_keys=True, default=str)
    return f"{spec.label}-s{spec.seed}-{hashlib.sha256(payload.encode()).hexdigest()[:10]}"


class RunStore:
    """Finished runs as one JSON file each.

    A file that cannot be read as a record (truncated, corrupt, or holding another key) is moved
    aside to ``<name>.corrupt`` and listed in :attr:`corrupt`; its run is then run again.

    Parameters
    ----------
    directory : path
        Created if missing.

    Raises
    ------
    ValueError
        If ``directory`` cannot be created or written to.
    """

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)
        ensure_writable(self.directory, "store")
        self.corrupt: list[Path] = []

    def path(self, key: str) -> Path:
        return self.directory / f"{key}.json"

    def load(self, key: str) -> dict | None:
        """The stored record of ``key``, or None (not stored, or unreadable: then moved aside)."""
        path = self.path(key)
        try:
            text = path.read_text()
        except FileNotFoundError:
            return None
        try:
            record = json.loads(text)
            if not isinstance(record, dict) or any(k not in record for k in _REQUIRED) or record["key"] != key:
                raise ValueError("not a run record of this key")
        except ValueError:  # json.JSONDecodeError is a ValueError
            aside = path.with_name(path.name + ".corrupt")
            os.replace(path, aside)
            self.corrupt.append(aside)
            return None
        return record

    def save(self, record: dict) -> None:
        path = self.path(record["key"])
        tmp = path.with_name(f"{path.name}.tmp{os.getpid()}")
        tmp.write_text(json.dumps(record, allow_nan=True))
        os.replace(tmp, path)


def ensure_writable(directory: Path, what: str) -> None:
    """Create ``directory`` and check that a file can be written in it; ValueError naming ``what`` if not."""
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe = directory / f".write-test-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        reason = err.strerror or type(err).__name__
        raise ValueError(f"{what}: cannot write to {str(directory)!r} ({reason})") from None
