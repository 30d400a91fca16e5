"""The run store: each finished run is one JSON file, ``<store>/<run key>.json``.

A file is written atomically (a temporary file, then a rename), so a run is stored whole or not
at all. What a key covers is ``leaderboard.keys``'s business; a file holds one
:class:`~leaderboard.records.RunRecord` (:meth:`~leaderboard.records.RunRecord.to_json`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from .records import RunRecord

__all__ = ["RunStore", "ensure_writable"]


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

    def load(self, key: str) -> RunRecord | None:
        """The stored record of ``key``, or None (not stored, or unreadable: then moved aside)."""
        path = self.path(key)
        try:
            text = path.read_text()
        except FileNotFoundError:
            return None
        try:
            record = RunRecord.from_json(json.loads(text))
            if record.key != key:
                raise ValueError("not a run record of this key")
        except ValueError:  # json.JSONDecodeError is a ValueError
            aside = path.with_name(path.name + ".corrupt")
            os.replace(path, aside)
            self.corrupt.append(aside)
            return None
        return record

    def save(self, record: RunRecord) -> None:
        path = self.path(record.key)
        tmp = path.with_name(f"{path.name}.tmp{os.getpid()}")
        tmp.write_text(json.dumps(record.to_json(), allow_nan=True))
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
