"""Traces: every form a user holds one in, validated into one mapping of columns.

`as_trace` is the one place a trace is read: a mapping of signal name to samples (lists, arrays,
pandas Series), a data frame, a structured numpy array, or a 2-D array with `signals=[names]`
(stlc.semantics.forms takes them apart; pandas is never imported). Internally arrays may carry
leading batch axes (time is always the last axis), which lets the evaluation score many
rollouts in one vectorised call.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlc.errors import TraceError, did_you_mean, require
from stlc.limits import check_memory
from stlc.semantics.forms import (
    TraceLike,
    check_finite,
    check_lengths,
    column_shape,
    columns_of,
    numeric,
)

__all__ = ["TraceLike", "as_trace", "signal_names"]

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
    only those are converted, checked and returned, though every column's length is checked;
    columns not needed are never read, so a formula that reads no signal (`true`, `0 >= 0`)
    gets one column of zeros, named after the first, that only gives the length. `what` names
    the input in errors; `finite=False` and `allow_empty=True` leave those checks to the
    caller (the online monitor checks values itself, sample by sample).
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
    _check_size(columns, wanted, what)
    if needed is not None and not wanted:
        return _length_only(columns, batched, what, allow_empty)
    out: dict[str, NDArray[np.float64]] = {}
    shape: tuple[int, ...] | None = None
    for name in wanted:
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


def _check_size(columns: Mapping[str, Any], wanted: list[str], what: str) -> None:
    """Refuse a trace whose values would not fit the memory budget once converted and
    evaluated (a broadcast view holds 10^10 samples in no memory at all): 8 bytes a sample for
    each column that is not float64 yet, and 9 for the result and the checks."""
    name = wanted[0] if wanted else next(iter(columns))
    samples = math.prod(column_shape(columns[name]))
    converted = sum(
        not (isinstance(columns[n], np.ndarray) and columns[n].dtype == np.float64) for n in wanted
    )
    check_memory(
        f"the {what}'s {samples} samples",
        samples * (9.0 + 8.0 * converted),
        f"evaluate the {what} in pieces",
    )


def _length_only(
    columns: Mapping[str, Any], batched: bool, what: str, allow_empty: bool
) -> dict[str, NDArray[np.float64]]:
    """For a formula that reads no signal: zeros of the trace's shape, no column converted."""
    name, values = next(iter(columns.items()))
    shape = column_shape(values)
    if not batched:
        shape = shape[:1]
    if shape[-1] == 0 and not allow_empty:
        raise TraceError(f"the {what} has no samples")
    return {name: np.zeros(shape)}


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


def signal_names(signals: Any) -> tuple[str, ...]:
    """`signals` as a tuple, if it is a collection of signal names (a lone str is not)."""
    names = tuple(
        require(
            signals,
            Iterable,
            "signals",
            expected="a collection of signal names (str)",
            valid=lambda s: not isinstance(s, str | bytes),  # a str is one name, not several
            show=True,
            hint="e.g. signals=['x', 'y']" if isinstance(signals, str) else "",
        )
    )
    for name in names:
        require(name, str, "every name in signals", show=True)
    return names
