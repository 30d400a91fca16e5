"""Figures drawn only when their PNG is not already what their inputs make.

Drawing the leaderboard's PNGs is a third of a rerun served by the run store, and an unchanged
leaderboard redraws the same bytes. :func:`cached` wraps a figure function of ``plots`` (one that
writes one PNG at its ``path`` argument and returns nothing) so that it skips the drawing when a
key says that the PNG already there is what the call would write. The key is a SHA-256 of
everything the picture depends on:

* the function (its module and qualified name) and the code of its module's import closure
  within the project's packages (``thermal_env.provenance``: comments and docstrings excluded;
  ``plots`` simulates the plant for the step responses, so ``thermal_env``'s kernel is in it),
* the versions of the libraries that draw or compute it (:data:`LIBRARIES`), of Python and of
  the zlib that compresses the PNG, the font file of the default text, and matplotlib's
  ``rcParams`` (a ``matplotlibrc`` changes them),
* every argument but ``path``, by value: arrays by dtype, shape and bytes, floats by their bits,
  mappings in their order (the legend's), dataclasses field by field, pandas objects with their
  index. An argument of any other type makes the call uncacheable: it draws.

The key and the SHA-256 of the PNG it made are kept in ``<the PNG's directory>/store/figures/
<name>.json``, only where that ``store`` directory exists (the leaderboard's output directory, whose
run store it is; git ignores it); anywhere else every call draws. A PNG edited, deleted or
replaced since is drawn again, and so is one whose entry is unreadable.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import inspect
import json
import os
import struct
import sys
import zlib
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from thermal_env.provenance import import_closure, library_versions, module_digests

__all__ = ["cached", "figure_key", "entry_path", "LIBRARIES", "PACKAGES", "Uncacheable"]

#: The libraries whose versions a figure's key covers: the drawing, the PNG encoder, and what the
#: figure functions compute with (the step responses run the compiled kernel).
LIBRARIES = ("matplotlib", "pillow", "numpy", "numba", "scipy", "pandas", "scikit-posthocs")
#: The project's packages that a figure module's import closure follows.
PACKAGES = ("leaderboard", "thermal_env", "optimizers", "baselines")


class Uncacheable(TypeError):
    """An argument the key cannot describe by value; the figure is drawn."""


def entry_path(path: Path) -> Path | None:
    """Where the key of the PNG at ``path`` is kept, or None where figures are not cached."""
    store = Path(path).parent / "store"
    return store / "figures" / f"{Path(path).name}.json" if store.is_dir() else None


def figure_key(func: Callable, arguments: Mapping[str, object]) -> str:
    """The key of drawing ``func(**arguments)`` (``path`` left out of ``arguments``).

    Raises
    ------
    Uncacheable
        If an argument is of a type that cannot be hashed by value.
    """
    import matplotlib

    digest = hashlib.sha256()
    digest.update(f"{func.__module__}:{func.__qualname__}\n{_platform()}\n".encode())
    digest.update(json.dumps({"code": _code(func.__module__), "libraries": library_versions(LIBRARIES)},
                             sort_keys=True).encode())
    # the raw values: reading "backend" through rcParams would resolve it (and import pyplot);
    # the backend does not draw these figures (Figure.savefig picks Agg for a PNG)
    params = sorted((k, repr(v)) for k, v in dict.items(matplotlib.rcParams) if k != "backend")
    digest.update(repr(params).encode())
    for name, value in arguments.items():
        digest.update(f"\0{name}=".encode())
        _feed(digest, value)
    return digest.hexdigest()


@functools.cache
def _platform() -> str:
    """Python, the zlib that compresses the PNG, and the font file that draws the default text."""
    from matplotlib.font_manager import FontProperties, findfont

    return f"python {sys.version}; zlib {zlib.ZLIB_RUNTIME_VERSION}; font {findfont(FontProperties())}"


@functools.cache  # per process: a module's code does not change under a running leaderboard
def _code(module: str) -> tuple[tuple[str, str], ...]:
    return tuple(module_digests(import_closure((module,), PACKAGES)).items())


def _feed(digest, value) -> None:  # noqa: C901 (one branch per type, each a line)
    """Hash ``value`` by value, its type included, into ``digest``."""
    if value is None or isinstance(value, (bool, str)):
        digest.update(f"{type(value).__name__}:{len(str(value))}:{value}".encode())
    elif isinstance(value, (int, np.integer)):
        digest.update(f"int:{int(value)};".encode())
    elif isinstance(value, (float, np.floating)):
        digest.update(b"float:" + struct.pack("<d", float(value)))
    elif isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            digest.update(f"objects{value.shape}".encode())
            for item in value.ravel().tolist():
                _feed(digest, item)
        else:
            digest.update(f"array:{value.dtype.str}{value.shape}".encode())
            digest.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, (list, tuple)):
        digest.update(f"{type(value).__name__}:{len(value)}[".encode())
        for item in value:
            _feed(digest, item)
        digest.update(b"]")
    elif isinstance(value, Mapping):
        digest.update(f"map:{len(value)}{{".encode())
        for key, item in value.items():  # in order: the order is the legend's
            _feed(digest, key)
            _feed(digest, item)
        digest.update(b"}")
    elif isinstance(value, (pd.Series, pd.DataFrame)):
        digest.update(f"{type(value).__name__}:".encode())
        _feed(digest, value.index.to_numpy())
        if isinstance(value, pd.DataFrame):
            _feed(digest, value.columns.to_numpy())
            _feed(digest, [value[c].to_numpy() for c in value.columns])
        else:
            _feed(digest, value.to_numpy())
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        digest.update(f"dataclass:{type(value).__module__}.{type(value).__qualname__}".encode())
        _feed(digest, {f.name: getattr(value, f.name) for f in dataclasses.fields(value)})
    else:
        raise Uncacheable(f"cannot key an argument of type {type(value).__qualname__}")


def _file_sha256(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None


def _up_to_date(entry: Path, key: str, path: Path) -> bool:
    try:
        recorded = json.loads(entry.read_text())
    except (OSError, ValueError):
        return False
    return (isinstance(recorded, dict) and recorded.get("key") == key
            and recorded.get("png_sha256") is not None and recorded.get("png_sha256") == _file_sha256(path))


def _record(entry: Path, key: str, path: Path) -> None:
    """Keep ``key`` for the PNG just drawn; a store that cannot be written only loses the skip."""
    try:
        entry.parent.mkdir(parents=True, exist_ok=True)
        tmp = entry.with_name(f"{entry.name}.tmp{os.getpid()}")
        tmp.write_text(json.dumps({"key": key, "png_sha256": _file_sha256(path)}) + "\n")
        os.replace(tmp, entry)
    except OSError:
        pass


def cached(func: Callable[..., None]) -> Callable[..., None]:
    """``func`` (a figure function with a ``path`` parameter), drawing only when its key or its PNG changed."""
    signature = inspect.signature(func)
    if "path" not in signature.parameters:
        raise ValueError(f"func: {func.__qualname__} has no 'path' parameter to cache a figure by")

    @functools.wraps(func)
    def draw(*args, **kwargs) -> None:
        bound = signature.bind(*args, **kwargs)
        bound.apply_defaults()
        path = Path(bound.arguments["path"])
        entry = entry_path(path)
        if entry is None:
            return func(*args, **kwargs)
        try:
            key = figure_key(func, {k: v for k, v in bound.arguments.items() if k != "path"})
        except Uncacheable:
            return func(*args, **kwargs)
        if _up_to_date(entry, key, path):
            return None
        result = func(*args, **kwargs)
        _record(entry, key, path)
        return result

    return draw
