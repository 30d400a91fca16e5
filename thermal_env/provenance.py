"""What shaped a number: the versions of the libraries and a digest of this package's code.

Caches of results (the leaderboard's run store, the PPO agents) key their entries with these,
so that a changed library or a changed line of code is never answered with an old result.

* :data:`LIBRARIES` is the one table of the distributions whose versions shape numbers, with
  the parts of the benchmark that use each; the run store and the optimiser regression tests
  both read it.
* :func:`code_digest` hashes the *code* of modules and packages: each file's tokens, without
  comments, blank lines, line breaks inside brackets and docstrings (string statements).
  Comments, docstrings and spacing do not change the digest; any change of what Python
  executes does. (A hash of the raw bytes would retrain the PPO agents, five minutes, after a
  typo fixed in a docstring.) It tokenises rather than parses: CPython 3.11's ``ast.parse`` is
  not safe on several threads at once ("AST constructor recursion depth mismatch"), and a
  multi-threaded Dask worker computes digests on several threads.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import importlib.util
import io
import sys
import tokenize
from collections.abc import Iterable
from pathlib import Path
from types import MappingProxyType

__all__ = ["LIBRARIES", "library_versions", "libraries_of", "code_digest", "source_files"]

#: Distribution -> the parts of the benchmark whose numbers depend on its version (optimiser
#: names for the libraries an optimiser wraps).
LIBRARIES = MappingProxyType({
    "numpy": ("thermal_env", "optimizers", "baselines"),
    "numba": ("thermal_env",),
    "scipy": ("de", "leaderboard statistics"),
    "cma": ("cmaes",),
    "gymnasium": ("thermal_env", "ppo"),
    "nevergrad": ("ngopt",),
    "pyswarms": ("pyswarms",),
    "stable-baselines3": ("ppo",),
    "torch": ("ppo",),
})


def libraries_of(user: str) -> tuple[str, ...]:
    """The distributions in :data:`LIBRARIES` that ``user`` (e.g. an optimiser name) depends on."""
    return tuple(dist for dist, users in LIBRARIES.items() if user in users)


def library_versions(dists: Iterable[str] | None = None) -> dict[str, str]:
    """Installed version of each distribution (default: all of :data:`LIBRARIES`); "none" if absent."""
    names = tuple(LIBRARIES) if dists is None else tuple(dists)
    return dict(_versions(names))


@functools.cache  # a tuple built whole before it is cached: threads never see a half-built value
def _versions(dists: tuple[str, ...]) -> tuple[tuple[str, str], ...]:
    found = []
    for dist in dists:
        try:
            found.append((dist, importlib.metadata.version(dist)))
        except importlib.metadata.PackageNotFoundError:
            found.append((dist, "none"))
    return tuple(found)


def source_files(module: str) -> tuple[Path, ...]:
    """The ``.py`` files of ``module``: all files under a package, or the module's own file.

    Raises
    ------
    ValueError
        If ``module`` cannot be found or has no Python source.
    """
    path = Path(_origin(module))
    if path.name == "__init__.py":
        return tuple(sorted(p for p in path.parent.rglob("*.py") if "__pycache__" not in p.parts))
    return (path,)


def _origin(module: str) -> str:
    loaded = sys.modules.get(module)
    origin = getattr(loaded, "__file__", None)
    if origin is None:
        try:
            spec = importlib.util.find_spec(module)
        except (ImportError, ValueError):
            spec = None
        origin = spec.origin if spec is not None else None
    if origin is None or not origin.endswith(".py"):
        raise ValueError(f"module {module!r} has no Python source to digest")
    return origin


def code_digest(*modules: str) -> str:
    """A 12-hex-digit digest of the code (docstrings and comments excluded) of ``modules``."""
    return _code_digest(tuple(sorted(set(modules))))


@functools.cache
def _code_digest(modules: tuple[str, ...]) -> str:
    digest = hashlib.sha256()
    for module in modules:
        files = source_files(module)
        root = Path(_origin(module)).parent
        for path in files:
            digest.update(f"{module}:{path.relative_to(root).as_posix()}\n".encode())
            digest.update(_normalised_code(path.read_text(encoding="utf-8")).encode())
    return digest.hexdigest()[:12]


#: Tokens after which a string token starts a statement (then a string alone is a docstring).
_STATEMENT_START = {tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT}
#: Tokens that carry no code: comments, blank lines, line breaks inside brackets.
_NOT_CODE = {tokenize.COMMENT, tokenize.NL, tokenize.ENCODING}
#: Structural tokens, hashed by type only (their text is indentation or a line ending).
_STRUCTURE = {tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT, tokenize.ENDMARKER}


def _normalised_code(source: str) -> str:
    tokens = [t for t in tokenize.generate_tokens(io.StringIO(source).readline) if t.type not in _NOT_CODE]
    kept = []
    skip_newline = False
    for i, tok in enumerate(tokens):
        if skip_newline and tok.type == tokenize.NEWLINE:
            skip_newline = False
            continue
        previous = tokens[i - 1].type if i else tokenize.NEWLINE
        following = tokens[i + 1].type if i + 1 < len(tokens) else tokenize.ENDMARKER
        if tok.type == tokenize.STRING and previous in _STATEMENT_START and following == tokenize.NEWLINE:
            skip_newline = True  # a docstring (or another string statement): nothing that runs
            continue
        kept.append(str(tok.type) if tok.type in _STRUCTURE else f"{tok.type}:{tok.string}")
    return "\n".join(kept)
