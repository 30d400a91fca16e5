"""Numbers in prose, checked against the committed data in their context.

A :class:`Check` names a file, a regular expression that matches ONE sentence (or table row)
and captures the number(s) printed in it, and a function that computes the expected value(s)
from the committed data. Because the pattern spells out the words around each number (which
controller, which statistic), a number that moved to another sentence, or two controllers'
medians swapped, no longer match: a number is checked where it stands, not merely found
somewhere. The printed number is compared at its printed precision: ``159 198`` must be the
expected value rounded to units, ``0.83`` to hundredths, ``6.2e-6`` to two significant digits.

An :class:`Exempt` names a span of a file whose numbers are not results of the committed data
(a definition, a constant of SPEC, a measurement of a named script on a named date) and says
why. :func:`uncovered` lists every number of a file that neither a check nor an exemption
claims, so a test over it fails when a new result sentence is written without a check.

Usage (a test)::

    from tests.leaderboard.textcheck import NUM, Check, failures, uncovered

    CHECKS = [Check("docs/x.md", rf"IPSO's median cost is {NUM}", lambda: median("ipso"), "IPSO median")]
    assert failures(CHECKS, root) == []

Patterns are compiled with :data:`re.S` (``.`` crosses line breaks: write ``\\s+`` between words
a line break may separate); code blocks (fenced or indented) are blanked before matching, and the digits of
inline code spans are masked as ``#`` (code is run by the doc tests, not read as prose; a span's
name stays, so `` `simc` `` can be part of a pattern).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = ["NUM", "Check", "Exempt", "section", "parse_number", "printed_matches", "check_failures", "failures",
           "uncovered", "prose"]

#: A printed number as a capture group: a sign, thousands grouped by spaces or commas, decimals,
#: an exponent (``-0.467``, ``159 198``, ``1,196,143``, ``+3 235``, ``6.2e-6``).
NUM = r"([-+]?(?:\d{1,3}(?:[ ,]\d{3})+|\d+)(?:\.\d+)?(?:e[-+]?\d+)?)"
_TOKEN = re.compile(r"(?<![\w.])" + NUM + r"(?![\w])")

Expected = Callable[[], "float | Sequence[float]"]


@dataclass(frozen=True)
class Check:
    """The number(s) one pattern captures in ``path``, against ``expected()``.

    Parameters
    ----------
    path : str
        The file, relative to the repository root.
    pattern : str
        A regular expression (with :data:`re.S`) that must match exactly once; each capture group
        is one printed number (use :data:`NUM`).
    expected : callable
        ``expected() -> float`` or a sequence of floats, one per group, in the printed unit.
    what : str
        What the number is, for the failure message.
    """

    path: str
    pattern: str
    expected: Expected
    what: str


@dataclass(frozen=True)
class Exempt:
    """A span of ``path`` (``pattern``, with :data:`re.S` and :data:`re.M`) whose numbers are
    no results of the committed data, and ``reason``, why."""

    path: str
    pattern: str
    reason: str


def section(title: str) -> str:
    """A pattern for the markdown section headed ``title`` (any level), up to the next heading."""
    return r"^#{1,6} " + re.escape(title) + r"[^\n]*\n.*?(?=^#{1,6} |\Z)"


def prose(text: str) -> str:
    """``text`` with code blocks (fenced or indented) blanked and the digits of inline code spans masked as
    ``#`` (offsets kept): a span's name stays as context (`` `simc` ``), its numbers are code."""
    def blank(match: re.Match) -> str:
        return re.sub(r"[^\n]", " ", match.group(0))

    text = re.sub(r"^```.*?^```[^\n]*$", blank, text, flags=re.S | re.M)
    # an indented code block: lines of four spaces or more after a blank line
    text = re.sub(r"(?<=\n\n)(?: {4}[^\n]*(?:\n|\Z))+", blank, text)
    return re.sub(r"`[^`\n]+`", lambda m: re.sub(r"\d", "#", m.group(0)), text)


def parse_number(text: str) -> tuple[float, float]:
    """The value of a printed number and half a unit of its last printed digit.

    >>> parse_number("159 198")
    (159198.0, 0.5)
    >>> parse_number("6.2e-6")[1]
    5e-08
    """
    compact = re.sub(r"[ ,]", "", text)
    if not re.fullmatch(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?", compact):
        raise ValueError(f"text must be a printed number, got {text!r}")
    mantissa, _, exponent = compact.partition("e")
    decimals = len(mantissa.partition(".")[2])
    return float(compact), 0.5 * 10.0 ** (int(exponent or 0) - decimals)


def printed_matches(printed: str, expected: float) -> bool:
    """Whether ``printed`` is ``expected`` at the printed precision (half a unit of the last digit)."""
    value, half = parse_number(printed)
    if not math.isfinite(expected):
        return False
    return abs(value - expected) <= half * (1 + 1e-9) + 1e-12 * abs(expected)


def check_failures(check: Check, text: str) -> list[str]:
    """Why ``check`` fails on ``text`` (empty if it holds)."""
    found = list(re.finditer(check.pattern, prose(text), flags=re.S))
    if len(found) != 1:
        return [f"{check.path}: {check.what}: the pattern matches {len(found)} times, not once: {check.pattern!r}"]
    groups = found[0].groups()
    expected = check.expected()
    expected = [float(x) for x in (expected if isinstance(expected, Sequence) else [expected])]
    if len(expected) != len(groups):
        return [f"{check.path}: {check.what}: {len(groups)} numbers captured, {len(expected)} expected"]
    return [f"{check.path}: {check.what}: printed {printed}, the data give {want:,.6g}"
            for printed, want in zip(groups, expected, strict=True) if not printed_matches(printed, want)]


def failures(checks: Iterable[Check], root: Path, texts: dict[str, str] | None = None) -> list[str]:
    """Every failure of ``checks`` on the files under ``root`` (or on ``texts[path]`` where given)."""
    texts = dict(texts or {})
    out = []
    for check in checks:
        if check.path not in texts:
            texts[check.path] = (root / check.path).read_text(encoding="utf-8")
        out += check_failures(check, texts[check.path])
    return out


def uncovered(path: str, text: str, checks: Iterable[Check], exempts: Iterable[Exempt]) -> list[str]:
    """The numbers of ``text`` (prose only) that no check captures and no exemption spans, as
    ``"path:line: number in 'context'"``."""
    body = prose(text)
    covered: list[tuple[int, int]] = []
    for check in checks:
        if check.path == path:
            covered += [m.span(i) for m in re.finditer(check.pattern, body, flags=re.S)
                        for i in range(1, len(m.groups()) + 1)]
    for exempt in exempts:
        if exempt.path == path:
            covered += [m.span() for m in re.finditer(exempt.pattern, body, flags=re.S | re.M)]
    out = []
    for m in _TOKEN.finditer(body):
        if not any(start <= m.start(1) and m.end(1) <= end for start, end in covered):
            line = body.count("\n", 0, m.start()) + 1
            context = body[max(0, m.start() - 40):m.end() + 20].replace("\n", " ").strip()
            out.append(f"{path}:{line}: {m.group(1)} in '{context}'")
    return out
