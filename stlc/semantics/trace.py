"""Traces: every form a user holds one in, validated into one mapping of columns; CSV loading.

`as_trace` is the one place a trace is read: a mapping of signal name to samples (lists, arrays,
pandas Series), a data frame, a structured numpy array, or a 2-D array with `signals=[names]`
(stlc.semantics.forms takes them apart; pandas is never imported). Internally arrays may carry
leading batch axes (time is always the last axis), which lets the evaluation score many
rollouts in one vectorised call.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from stlc.errors import ArgumentError, TraceError, did_you_mean
from stlc.limits import MAX_TRACE_BYTES
from stlc.semantics.forms import (
    TraceLike,
    check_finite,
    check_lengths,
    columns_of,
    numeric,
)

__all__ = ["TraceLike", "as_trace", "load_csv"]

TIME_COLUMNS = ("time", "t", "timestamp")


def as_trace(
    trace: TraceLike,
    batched: bool = False,
    *,
    signals: Sequence[str] | None = None,
    needed: Iterable[str] | None = None,
    what: str = "trace",
    finite: bool = True,
    allow_empty: bool = False,
) -> dict[str, NDArray[np.float64]]:
    """Validate a trace in any of its forms: float arrays of one shape, finite, >= 1 sample.

    `signals` names the columns of a 2-D array. With `needed` (the signals a formula reads)
    only those are converted, checked and returned (the first column when none is needed: it
    gives the length), though every column's length is checked. `what` names the input in
    errors; `finite=False` and `allow_empty=True` leave those checks to the caller (the online
    monitor checks values itself, sample by sample).
    """
    columns = columns_of(trace, signals, batched, what)
    if not columns:
        raise TraceError(
            f"the {what} has no signals: it needs at least one column (it gives the number "
            "of samples)"
        )
    check_lengths(columns, batched)
    wanted = list(columns) if needed is None else list(needed)
    for name in wanted:
        if name not in columns:
            raise TraceError(
                f"the {what} has no signal '{name}' (it has: {', '.join(columns)})",
                hint=did_you_mean(name, columns),
            )
    out: dict[str, NDArray[np.float64]] = {}
    shape: tuple[int, ...] | None = None
    for name in wanted or list(columns)[:1]:
        arr = numeric(name, columns[name])
        if arr.ndim != 1 and not (batched and arr.ndim >= 1):
            raise TraceError(f"signal '{name}' must be a 1-D array, got shape {arr.shape}")
        if arr.shape[-1] == 0 and not allow_empty:
            raise TraceError(f"signal '{name}' has no samples")
        if shape is not None and arr.shape != shape:
            raise TraceError(f"signals have unequal shapes: {shape} and '{name}' {arr.shape}")
        shape = arr.shape
        if finite:
            check_finite(name, arr)
        out[name] = arr
    return out


def trace_length(trace: Mapping[str, NDArray[np.float64]]) -> int:
    return int(next(iter(trace.values())).shape[-1])


def require_signals(trace: Mapping[str, Any], names: tuple[str, ...] | list[str]) -> None:
    for name in names:
        if name not in trace:
            hint = did_you_mean(name, trace)
            raise TraceError(
                f"the trace has no signal '{name}' (it has: {', '.join(trace) or 'none'})",
                hint=hint,
            )


#: The longest line of a CSV trace.
MAX_LINE = 1 << 20


def bounded_lines(fh: TextIO, source: str) -> Iterator[str]:
    """The lines of a text stream, refusing a line longer than MAX_LINE (a device such as
    /dev/zero has no line end) and input beyond MAX_TRACE_BYTES."""
    total = 0
    number = 0
    while True:
        line = fh.readline(MAX_LINE + 1)
        if not line:
            return
        number += 1
        if len(line) > MAX_LINE:
            raise TraceError(f"{source}:{number}: the line is longer than {MAX_LINE} characters")
        total += len(line)
        if total > MAX_TRACE_BYTES:
            raise TraceError(
                f"{source}: more than {MAX_TRACE_BYTES} characters of CSV; stlc reads traces up "
                "to that size",
                hint="split the trace, or follow it with `stlc monitor SPEC - --follow`",
            )
        yield line


def csv_rows(lines: Iterable[str], source: str) -> Iterator[tuple[int, list[str]]]:
    """The non-blank rows of CSV text as (line number, cells); CSV syntax errors are
    TraceErrors naming the line."""
    if hasattr(lines, "readline"):
        lines = bounded_lines(lines, source)  # type: ignore[arg-type]
    reader = csv.reader(lines, strict=True)
    while True:
        try:
            cells = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            raise TraceError(f"{source}:{reader.line_num}: malformed CSV: {exc}") from None
        if any(cell.strip() for cell in cells):
            yield reader.line_num, cells


@dataclass(frozen=True)
class Header:
    """The columns of a CSV trace: their names, and which are kept as signals."""

    names: tuple[str, ...]
    keep: tuple[int, ...]  # indices of the signal columns (a time column is dropped)

    @classmethod
    def parse(cls, cells: list[str], source: str, line: int, signals: Iterable[str]) -> Header:
        """Validate a header row. A column named time, t or timestamp is a time column, and
        dropped, unless one of `signals` (the names the formulas read) has that name."""
        names = tuple(_clean(h) for h in cells)
        if len(set(names)) != len(names):
            raise TraceError(f"{source}:{line}: duplicate column names in the header {names}")
        for h in names:
            if not h:
                raise TraceError(f"{source}:{line}: the header has an empty column name")
            if parses_as_number(h):
                raise TraceError(
                    f"{source}:{line}: expected a header row of signal names, found the number "
                    f"{h!r}"
                )
        used = set(signals)
        keep = tuple(j for j, h in enumerate(names) if h in used or h.lower() not in TIME_COLUMNS)
        return cls(names, keep)

    def values(self, cells: list[str], source: str, line: int) -> list[float]:
        """The signal columns of a data row as floats, every one checked."""
        if len(cells) != len(self.names):
            n = len(self.names)
            raise TraceError(f"{source}:{line}: expected {n} values, got {len(cells)}")
        out = []
        for j in self.keep:
            cell = cells[j]
            try:
                value = float(cell)
            except ValueError:
                raise TraceError(
                    f"{source}:{line}: column '{self.names[j]}' is not a number: {_clean(cell)!r}"
                ) from None
            if not math.isfinite(value):
                raise TraceError(
                    f"{source}:{line}: column '{self.names[j]}' is {_clean(cell)} (NaN or infinite)"
                )
            out.append(value)
        return out


def _clean(text: str) -> str:
    return text.strip()


def parses_as_number(text: str) -> bool:
    """Whether `float` reads `text` as a number (inf and nan included): a CSV header cell that
    is data, a command-line token that is a negative value."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def load_csv(path: str | Path, signals: Iterable[str] = ()) -> dict[str, NDArray[np.float64]]:
    """A trace from a CSV file with a header row. A column named time, t or timestamp is
    dropped, unless one of `signals` (the names the formulas read) has that name."""
    if not isinstance(path, str | Path):
        raise TraceError(f"a trace path must be a str or Path, got {type(path).__name__}")
    names = _names(signals)
    p = Path(path)
    try:
        with p.open(newline="", encoding="utf-8") as fh:
            rows = csv_rows(fh, str(p))
            first = next(rows, None)
            if first is None:
                raise TraceError(
                    f"{p}: the trace file is empty (expected a header row of signal names)"
                )
            header = Header.parse(first[1], str(p), first[0], names)
            blocks, block = [], []
            for line, cells in rows:  # parsed into float blocks, never a list of all rows
                block.append(header.values(cells, str(p), line))
                if len(block) == _BLOCK_ROWS:
                    blocks.append(np.array(block, dtype=np.float64))
                    block = []
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise TraceError(f"cannot read trace {p}: {reason}") from None
    blocks.append(np.array(block, dtype=np.float64).reshape(len(block), len(header.keep)))
    array = np.concatenate(blocks)
    if array.shape[0] == 0:
        raise TraceError(f"{p}: the trace has a header but no samples")
    return {header.names[j]: array[:, i].copy() for i, j in enumerate(header.keep)}


_BLOCK_ROWS = 1 << 16


def _names(signals: object) -> tuple[str, ...]:
    """`signals` as a tuple, if it is a collection of signal names (a lone str is not)."""
    if isinstance(signals, str | bytes) or not isinstance(signals, Iterable):
        raise ArgumentError(
            f"signals must be a collection of signal names (str), got {type(signals).__name__} "
            f"{signals!r:.60}",
            hint="e.g. signals=['x', 'y']" if isinstance(signals, str) else "",
        )
    names = tuple(signals)
    for name in names:
        if not isinstance(name, str):
            raise ArgumentError(
                f"signals must be a collection of signal names (str), but it holds "
                f"{type(name).__name__} {name!r:.60}"
            )
    return names
