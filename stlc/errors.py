"""The one error hierarchy of stlc, its warning, its diagnostic formatter and its argument
check.

Every error a user can cause is an `StlcError`; a legal but degenerate result is an
`StlcWarning`. Errors about a spec carry the file, line and column; `format()` renders
``file:line:col: error: message`` followed by the source line and a caret, the way compilers
do. `require` is the one type check of the public entry points.
"""

from __future__ import annotations

import difflib
import warnings
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class Location:
    """A 1-based line and column in a named source text."""

    filename: str
    line: int
    column: int
    source_line: str = ""


class StlcError(Exception):
    """Root of every error stlc raises for bad input."""

    def __init__(self, message: str, location: Location | None = None, hint: str = "") -> None:
        super().__init__(message)
        self.message = message
        self.location = location
        self.hint = hint

    def format(self, kind: str = "error") -> str:
        """The full diagnostic: position, message, source line with caret, hint. Control and
        other unprintable characters (a terminal's escape sequences among them) are shown
        escaped, never sent to the terminal raw."""
        loc = self.location
        head = f"{kind}: {escape(self.message)}"
        if loc is not None:
            head = f"{escape(loc.filename)}:{loc.line}:{loc.column}: {head}"
        lines = [head]
        if loc is not None and loc.source_line:
            raw = loc.source_line.rstrip("\n").expandtabs(1)
            column = len(escape(raw[: max(loc.column - 1, 0)]))
            text, caret = _window(escape(raw), column)
            lines.append(f"    {text}")
            lines.append("    " + " " * caret + "^")
        if self.hint:
            lines.append(f"  hint: {escape(self.hint)}")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.format()


class SpecWarning(StlcError):
    """Not raised: a located remark about a spec that is legal but probably not meant."""

    def __str__(self) -> str:
        return self.format("warning")


class StlcWarning(UserWarning):
    """A result that is legal but degenerate (a compiled reward whose float64 values stop
    carrying the signal); `hint` says what to do. Raised with `warnings.warn`, so
    `warnings.simplefilter("error", StlcWarning)` turns it into an error."""

    def __init__(self, message: str, hint: str = "", location: Location | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.hint = hint
        self.location = location
        self.detail = message

    def __str__(self) -> str:
        return f"{self.message} ({self.hint})" if self.hint else self.message

    def format(self, kind: str = "warning") -> str:
        """The diagnostic as `stlc check` prints its warnings: position, message, hint."""
        return StlcError(self.message, self.location, self.hint).format(kind)


def warn(found: Iterable[StlcWarning], stacklevel: int = 3) -> None:
    """Raise each warning with `warnings.warn` (stacklevel 3: the caller of the function that
    calls this)."""
    for w in found:
        warnings.warn(w, stacklevel=stacklevel)


@contextmanager
def collected() -> Iterator[list[StlcWarning]]:
    """Collect the `StlcWarning`s raised inside into the list it yields (filled on the way
    out), for a caller that prints them itself; other warnings pass through unchanged."""
    found: list[StlcWarning] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", StlcWarning)
        try:
            yield found
        finally:
            others = []
            for w in caught:
                if isinstance(w.message, StlcWarning):
                    found.append(w.message)
                else:
                    others.append(w)
    for w in others:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


class SpecSyntaxError(StlcError):
    """The spec text does not follow the grammar."""


class SpecError(StlcError):
    """The spec parses but is not meaningful: unknown names, bad intervals, duplicates."""


class FragmentError(SpecError):
    """A formula is outside the F[0,H) phi / G[0,H) phi fragment the compiler accepts."""


class TraceError(StlcError):
    """A trace is malformed, too short or lacks a signal."""


class PluginError(StlcError):
    """A reward plug-in file is corrupt, of another version or inconsistent."""


class ConfigError(StlcError):
    """An experiment config or checkpoint is malformed or does not match."""


class ArgumentError(StlcError, TypeError):
    """A function of the Python API was called with an argument of the wrong type or value; the
    message names the argument. Also a `TypeError`, as Python's own argument errors are."""


def require(
    value: T,
    kind: type | tuple[type, ...],
    argument: str,
    error: type[StlcError] = ArgumentError,
    expected: str = "",
    valid: Callable[[T], bool] | None = None,
    show: bool = False,
    hint: str = "",
) -> T:
    """`value` if it is an instance of `kind` (never a bool where a number is asked for) and,
    with `valid`, passes that test; else an `error` (an `ArgumentError` unless said) that
    names the argument, says what it must be (`expected`, or the names of the types) and what
    it got (its type's name; with `show` also its repr, at most 60 characters): the one type
    check of the public entry points. `hint` is the error's hint."""
    numeric = kind in (int, float) or (isinstance(kind, tuple) and int in kind)
    typed = isinstance(value, kind) and not (numeric and isinstance(value, bool))
    if typed and (valid is None or valid(value)):
        return value
    kinds = kind if isinstance(kind, tuple) else (kind,)
    expected = expected or "a " + " or ".join(k.__name__ for k in kinds)
    got = type(value).__name__ + (f" {value!r:.60}" if show else "")
    raise error(f"{argument} must be {expected}, got {got}", hint=hint)


def require_int(
    value: object,
    argument: str,
    low: int = 0,
    error: type[StlcError] = ArgumentError,
    shown: str | None = None,
    high: int | None = None,
) -> int:
    """`value` as an int if it is an integer (a Python or numpy one, never a bool) >= `low`
    (and <= `high`, if given), else an `error` (an `ArgumentError` unless said) that names the
    argument and shows the value (`shown`, or its repr): the one integer check of the public
    entry points."""
    if isinstance(value, int | np.integer) and not isinstance(value, bool):
        n = int(value)
        if low <= n and (high is None or n <= high):
            return n
    bound = f">= {low}" if high is None else f"in [{low}, {high}]"
    raise error(f"{argument} must be an integer {bound}, got {shown or repr(value)}")


def escape(text: str) -> str:
    """`text` with every unprintable character (controls, escapes, bidi overrides) written as
    a Python escape, e.g. ESC as \\x1b."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _window(text: str, caret: int, width: int = 100) -> tuple[str, int]:
    """At most `width` characters of a source line around the caret position."""
    if len(text) <= width:
        return text, max(caret, 0)
    start = min(max(caret - width // 2, 0), len(text) - width)
    prefix = "..." if start > 0 else ""
    suffix = "..." if start + width < len(text) else ""
    return prefix + text[start : start + width] + suffix, caret - start + len(prefix)


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """A ``did you mean 'x'?`` suffix for the closest candidate, or an empty string."""
    close = difflib.get_close_matches(name, sorted(set(candidates)), n=1, cutoff=0.6)
    return f"did you mean '{close[0]}'?" if close else ""
