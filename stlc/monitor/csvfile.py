"""CSV traces: a header row of signal names, then one row of numbers per sample, read with a
bounded line length and size, every cell checked (`load_csv`, and the rows `--follow` reads)."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np
from numpy.typing import NDArray

from stlc.errors import TraceError, require
from stlc.limits import MAX_TRACE_BYTES, check_memory
from stlc.semantics.trace import TIME_COLUMNS, signal_names

__all__ = ["Header", "csv_rows", "load_csv", "parses_as_number"]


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
    read: tuple[int, ...] | None = None  # the columns the formulas read (None: all are)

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
        return cls(names, keep, tuple(j for j in keep if names[j] in used) if used else None)

    def values(self, cells: list[str], source: str, line: int) -> list[float]:
        """The signal columns of a data row as floats, every one checked."""
        if len(cells) != len(self.names):
            n = len(self.names)
            raise TraceError(f"{source}:{line}: expected {n} values, got {len(cells)}")
        out = []
        row = "".join(cells)  # float() reads 1_000 and full-width digits: a CSV number is not
        plain = "_" not in row and row.isascii()
        for j in self.keep:
            cell = cells[j]
            try:
                value = float(cell)
                if not plain and ("_" in cell or not cell.isascii()):
                    raise ValueError(cell)
            except ValueError:
                raise TraceError(
                    f"{source}:{line}: column '{self.names[j]}' is not a number: {_clean(cell)!r}"
                ) from None
            if not math.isfinite(value) and (self.read is None or j in self.read):
                word = cell.strip().lstrip("+-")[:1].isalpha()  # nan, inf, infinity
                what = "NaN or infinite" if word else "too large for float64"
                raise TraceError(
                    f"{source}:{line}: column '{self.names[j]}' is {_clean(cell)} ({what})"
                )
            out.append(value)
        return out


def _clean(text: str) -> str:
    """A cell as an error shows it: stripped, and at most 40 characters of it."""
    text = text.strip()
    return text if len(text) <= 40 else f"{text[:37]}... ({len(text)} characters)"


def parses_as_number(text: str) -> bool:
    """Whether `float` reads `text` as a number (inf and nan included): a CSV header cell that
    is data, a command-line token that is a negative value."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def load_csv(
    path: str | Path, signals: Iterable[str] = (), per_sample: tuple[int, str] = (0, "")
) -> dict[str, NDArray[np.float64]]:
    """A trace from a CSV file with a header row. A column named time, t or timestamp is
    dropped, unless one of `signals` (the names the formulas read) has that name.

    Memory: once the header is read, every sample costs 8 bytes per column, plus the bytes
    `per_sample` = (bytes, what) says what the caller will build from the trace needs per
    sample (e.g. `stlc monitor --all`); the rows read so far, and the next block, are checked
    against the budget of `stlc.limits` as they are read, so a trace that would not fit is
    refused before it is all read."""
    require(path, (str, Path), "a trace path", TraceError)
    names = signal_names(signals)
    p = Path(path)
    try:
        with p.open(newline="", encoding="utf-8-sig") as fh:  # a byte-order mark is skipped
            rows = csv_rows(fh, str(p))
            first = next(rows, None)
            if first is None:
                raise TraceError(
                    f"{p}: the trace file is empty (expected a header row of signal names)"
                )
            header = Header.parse(first[1], str(p), first[0], names)
            cost = 2 * 8 * len(header.keep) + per_sample[0]  # the blocks, then one array
            blocks, block = [], []
            for line, cells in rows:  # parsed into float blocks, never a list of all rows
                block.append(header.values(cells, str(p), line))
                if len(block) == _BLOCK_ROWS:
                    blocks.append(np.array(block, dtype=np.float64))
                    block = []
                    samples = _BLOCK_ROWS * (len(blocks) + 1)
                    what = f"{p} read{per_sample[1]} (more than {samples - _BLOCK_ROWS} samples)"
                    check_memory(what, samples * cost, "split the trace, or --follow it")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise TraceError(f"cannot read trace {p}: {reason}") from None
    blocks.append(np.array(block, dtype=np.float64).reshape(len(block), len(header.keep)))
    array = np.concatenate(blocks)
    if array.shape[0] == 0:
        raise TraceError(f"{p}: the trace has a header but no samples")
    return {header.names[j]: array[:, i].copy() for i, j in enumerate(header.keep)}


_BLOCK_ROWS = 1 << 16
