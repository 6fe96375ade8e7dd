"""Traces: a mapping from signal name to samples, validated; CSV loading.

A trace is any mapping of signal name to a 1-D array of equal lengths. Internally arrays may
carry leading batch axes (time is always the last axis), which lets the evaluation score many
rollouts in one vectorised call.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlc.errors import TraceError, did_you_mean

Trace = Mapping[str, NDArray[np.float64]]
TIME_COLUMNS = ("time", "t", "timestamp")


def as_trace(trace: Mapping[str, Any], batched: bool = False) -> dict[str, NDArray[np.float64]]:
    """Validate a trace: float arrays of one shape, finite, at least one sample."""
    if not isinstance(trace, Mapping):
        raise TraceError(
            f"a trace is a mapping from signal name to samples, got {type(trace).__name__}"
        )
    out: dict[str, NDArray[np.float64]] = {}
    shape: tuple[int, ...] | None = None
    first = ""
    for name, values in trace.items():
        try:
            arr = np.asarray(values, dtype=np.float64)
        except (TypeError, ValueError):
            raise TraceError(f"signal '{name}' is not numeric") from None
        if arr.ndim != 1 and not (batched and arr.ndim >= 1):
            raise TraceError(f"signal '{name}' must be a 1-D array, got shape {arr.shape}")
        if arr.shape[-1] == 0:
            raise TraceError(f"signal '{name}' has no samples")
        if shape is None:
            shape, first = arr.shape, str(name)
        elif arr.shape != shape:
            raise TraceError(
                f"signals have unequal lengths: '{first}' has {shape[-1]} samples, "
                f"'{name}' has {arr.shape[-1]}"
            )
        bad = ~np.isfinite(arr)
        if bad.any():
            index = np.unravel_index(int(np.argmax(bad)), arr.shape)
            raise TraceError(
                f"signal '{name}' has a non-finite value {arr[index]} at sample {index[-1]}"
            )
        out[str(name)] = arr
    if not out:
        raise TraceError("the trace has no signals")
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


def load_csv(path: str | Path) -> dict[str, NDArray[np.float64]]:
    """A trace from a CSV file with a header row; a time column (time, t, timestamp) is dropped."""
    p = Path(path)
    try:
        with p.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise TraceError(f"cannot read trace {p}: {exc}") from None
    rows = [r for r in rows if r and any(cell.strip() for cell in r)]
    if not rows:
        raise TraceError(f"{p}: the trace file is empty (expected a header row of signal names)")
    header = [h.strip() for h in rows[0]]
    if len(set(header)) != len(header):
        raise TraceError(f"{p}:1: duplicate column names in the header {header}")
    for h in header:
        if not h:
            raise TraceError(f"{p}:1: the header has an empty column name")
        try:
            float(h)
        except ValueError:
            continue
        raise TraceError(f"{p}:1: expected a header row of signal names, found the number {h!r}")
    if len(rows) == 1:
        raise TraceError(f"{p}: the trace has a header but no samples")
    data = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise TraceError(f"{p}:{i}: expected {len(header)} values, got {len(row)}")
        for j, cell in enumerate(row):
            try:
                value = float(cell)
            except ValueError:
                raise TraceError(
                    f"{p}:{i}: column '{header[j]}' is not a number: {cell.strip()!r}"
                ) from None
            if not math.isfinite(value):
                raise TraceError(
                    f"{p}:{i}: column '{header[j]}' is {cell.strip()} (NaN or infinite)"
                )
            data[i - 2, j] = value
    return {h: data[:, j].copy() for j, h in enumerate(header) if h.lower() not in TIME_COLUMNS}
