"""Tools for keying cached results: library versions, code digests, import closures.

Caches of results (the leaderboard's run store, the RL agents) key their entries with these, so
that a changed library or a changed line of code is never answered with an old result, and an
unrelated change does not throw a result away. This module names no user: each cache says
which modules and libraries its results depend on (``leaderboard.kinds``, ``baselines.rl``).

* :func:`library_versions`: the installed version of each distribution asked for.
* :func:`module_digests`: a digest of each module's *code*: its tokens, without comments, blank
  lines, line breaks inside brackets and docstrings (string statements). Comments, docstrings
  and spacing do not change it; any change of what Python executes does. (A hash of the raw
  bytes would recompute every run after a typo fixed in a docstring.) It tokenises rather than
  parses: CPython 3.11's ``ast.parse`` is not safe on several threads at once ("AST constructor
  recursion depth mismatch"), and a multi-threaded Dask worker computes digests on several
  threads (:func:`import_closure` parses under a lock).
* :func:`import_closure`: the modules a module reaches through its module-level imports, within
  given packages: the code a run can execute once its entry modules are known.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib
import importlib.metadata
import importlib.util
import io
import sys
import threading
import tokenize
from collections.abc import Iterable
from pathlib import Path
from types import ModuleType

__all__ = ["library_versions", "module_digests", "code_digest", "import_closure", "source_files", "source_path"]


def library_versions(dists: Iterable[str]) -> dict[str, str]:
    """Installed version of each distribution in ``dists``, in that order; "none" if absent."""
    return dict(_versions(tuple(dists)))


@functools.cache  # a tuple built whole before it is cached: threads never see a half-built value
def _versions(dists: tuple[str, ...]) -> tuple[tuple[str, str], ...]:
    found = []
    for dist in dists:
        try:
            found.append((dist, importlib.metadata.version(dist)))
        except importlib.metadata.PackageNotFoundError:
            found.append((dist, "none"))
    return tuple(found)


def source_path(module: str) -> Path:
    """The ``.py`` file of ``module`` (a package's ``__init__.py``).

    Raises
    ------
    ValueError
        If ``module`` cannot be found or has no Python source.
    """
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
    return Path(origin)


def source_files(module: str) -> tuple[Path, ...]:
    """The ``.py`` files of ``module``: all files under a package, or the module's own file."""
    path = source_path(module)
    if path.name == "__init__.py":
        return tuple(sorted(p for p in path.parent.rglob("*.py") if "__pycache__" not in p.parts))
    return (path,)


def module_digests(modules: Iterable[str]) -> dict[str, str]:
    """A 12-hex-digit digest of the code of each module's own file, sorted by module name.

    A package stands for its ``__init__.py`` alone; :func:`code_digest` covers whole packages.
    """
    return {module: _file_digest(source_path(module)) for module in sorted(set(modules))}


def code_digest(*modules: str) -> str:
    """A 12-hex-digit digest of the code (docstrings and comments excluded) of ``modules``,
    a package standing for every file under it."""
    digest = hashlib.sha256()
    for module in sorted(set(modules)):
        root = source_path(module).parent
        for path in source_files(module):
            digest.update(f"{module}:{path.relative_to(root).as_posix()}\n".encode())
            digest.update(_file_digest(path).encode())
    return digest.hexdigest()[:12]


@functools.cache
def _file_digest(path: Path) -> str:
    return hashlib.sha256(_normalised_code(path.read_text(encoding="utf-8")).encode()).hexdigest()[:12]


def import_closure(roots: Iterable[str], packages: Iterable[str], exclude: Iterable[str] = ()) -> tuple[str, ...]:
    """The modules reachable from ``roots`` through their module-level imports.

    A module reaches the modules its top-level ``import`` and ``from ... import`` statements name
    (``from .spec import N_SAMPLES`` reaches ``spec``); a name imported from a package reaches the
    module that defines it (``from thermal_env import evaluate`` reaches ``thermal_env.evaluate``),
    not the package's ``__init__``, which only gathers names. Only modules of ``packages``
    count; the modules of ``exclude`` (registries that import every plug-in) are neither kept nor
    followed. An import inside a function or under ``if TYPE_CHECKING:`` is not followed: a module
    that imports another lazily keeps it out of its closure on purpose (an optional part of a
    run), and the caller names it as a root when it runs.

    Returns
    -------
    tuple of str
        The sorted module names, the roots included.
    """
    packages, exclude = tuple(packages), frozenset(exclude)
    seen: set[str] = set()
    todo = list(roots)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        todo += [m for m in _imported_modules(name) if m.split(".")[0] in packages and m not in exclude and m not in seen]
    return tuple(sorted(seen))


_PARSE_LOCK = threading.Lock()  # CPython 3.11's ast.parse is not safe on several threads at once


@functools.cache
def _imported_modules(module: str) -> tuple[str, ...]:
    """The modules (never packages) that ``module``'s top-level imports bring in."""
    importlib.import_module(module)
    path = source_path(module)
    with _PARSE_LOCK:
        tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: list[str] = []
    for node in tree.body:
        if isinstance(node, ast.Import):
            found += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = importlib.util.resolve_name("." * node.level + (node.module or ""), package) if node.level else node.module
            found += [_origin_of(base, alias.name) for alias in node.names]
    return tuple(dict.fromkeys(m for m in found if m and not _is_package_name(m)))


def _origin_of(base: str, name: str) -> str | None:
    """The module that ``from base import name`` takes ``name`` from."""
    loaded = sys.modules.get(base)
    if loaded is None or not _is_package(loaded):
        return base
    value = getattr(loaded, name, None)
    if isinstance(value, ModuleType):
        return value.__name__
    defined = getattr(value, "__module__", None)
    if isinstance(defined, str) and not isinstance(value, (int, float, str, tuple, frozenset)):
        return defined
    # a constant the package re-exports: the module its __init__ imports it from
    return next((m for m in _imported_modules(base) if hasattr(sys.modules.get(m), name)), None)


def _is_package_name(name: str) -> bool:
    module = sys.modules.get(name)
    return module is not None and _is_package(module)


def _is_package(module: ModuleType) -> bool:
    return hasattr(module, "__path__")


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
