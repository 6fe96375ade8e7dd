"""The forms a user holds a trace in, taken apart into named raw columns (for `as_trace`).

- a mapping of signal name to samples: lists, numpy arrays, pandas or polars Series (Series
  that carry an index must share it: samples are read by position);
- a data frame (pandas, polars, or anything with `.columns` and `frame[name]`): its columns are
  the signals, its rows the samples in order (the index is not read);
- a structured numpy array: its fields are the signals;
- a 2-D array whose rows are samples and columns signals, with `signals=[names]`.

pandas is never imported: frames and Series are recognised by what they offer (duck typing).

One rule for what counts as a number, at every entry point (`numeric` for columns, `real` for
single values): a `numbers.Real` (bool, int, float, Fraction, numpy integers and floats) whose
value float64 can hold. Text (also "0.7", also inside an object array or a pandas string
column), bytes, dates, times, Decimal, complex numbers and masked entries are refused, never
coerced; an integer beyond float64's range is refused, never a bare OverflowError.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Protocol, TypeAlias

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array
from stlc.errors import StlcError, TraceError


class FrameLike(Protocol):
    """A data frame as stlc reads it: column names, and a 1-D column by name."""

    @property
    def columns(self) -> Iterable[Any]: ...

    def __getitem__(self, key: Any, /) -> Any: ...


#: Every form of trace the public functions take (see the module docstring).
TraceLike: TypeAlias = "Mapping[str, Any] | FrameLike | NDArray[Any] | Sequence[Sequence[float]]"

FORMS = (
    "a mapping from signal name to samples, a data frame, a structured array, or a 2-D array "
    "with signals=[names]"
)


def is_frame(x: Any) -> bool:
    return (
        not isinstance(x, Mapping | np.ndarray)
        and hasattr(x, "columns")
        and hasattr(x, "__getitem__")
    )


def columns_of(
    trace: Any, signals: Sequence[str] | None, batched: bool, what: str
) -> dict[str, Any]:
    """The raw columns of a trace by name, in its order, not yet converted."""
    structured = isinstance(trace, np.ndarray) and trace.dtype.names is not None
    if signals is not None:
        if isinstance(trace, Mapping) or is_frame(trace) or structured:
            kind = "mapping" if isinstance(trace, Mapping) else type(trace).__name__
            raise TraceError(
                f"signals= names the columns of a 2-D array; this {what} is a {kind}, which "
                "names its own signals"
            )
        return _array_columns(trace, signals, batched, what)
    if isinstance(trace, Mapping):
        out = {str(k): v for k, v in trace.items()}
        _check_indexes(out)
        return out
    if structured:
        return {str(name): trace[name] for name in trace.dtype.names}
    if is_frame(trace):
        names = list(trace.columns)
        text = [str(n) for n in names]
        if len(set(text)) != len(text):
            twice = next(t for k, t in enumerate(text) if t in text[:k])
            raise TraceError(f"the {what} has two columns named '{twice}'")
        return {t: trace[n] for t, n in zip(text, names, strict=True)}
    hint = ""
    if isinstance(trace, np.ndarray | list):
        hint = "a 2-D array needs names: signals=[...]"
    elif callable(getattr(trace, "to_numpy", None)):
        hint = "a Series is one signal: pass {name: series}, or a DataFrame"
    raise TraceError(f"a {what} is {FORMS}, got {type(trace).__name__}", hint=hint)


def _array_columns(trace: Any, signals: Sequence[str], batched: bool, what: str) -> dict[str, Any]:
    if isinstance(signals, str) or not all(isinstance(s, str) for s in signals):
        raise TraceError(f"signals= is a list of signal names, got {signals!r}")
    names = list(signals)
    if len(set(names)) != len(names):
        twice = next(s for k, s in enumerate(names) if s in names[:k])
        raise TraceError(f"signals= names '{twice}' twice")
    try:
        arr = np.asarray(trace)
    except (TypeError, ValueError):
        raise TraceError(f"the {what} is not a 2-D array of numbers") from None
    if arr.ndim != 2 and not (batched and arr.ndim > 2):
        raise TraceError(
            f"signals= needs a 2-D array (rows are samples, columns signals), got shape {arr.shape}"
        )
    if arr.shape[-1] != len(names):
        flipped = arr.shape[-2] == len(names)
        raise TraceError(
            f"the array has {arr.shape[-1]} columns but signals= names {len(names)} "
            f"signal{'s' if len(names) != 1 else ''}",
            hint="rows are samples and columns signals: pass array.T" if flipped else "",
        )
    return {name: arr[..., j] for j, name in enumerate(names)}


def _check_indexes(columns: Mapping[str, Any]) -> None:
    """Series are read by position: refuse Series whose indexes differ, which would be
    silently misaligned (Series of different lengths are refused for that, later)."""
    first: tuple[str, Any] | None = None
    for name, values in columns.items():
        index = getattr(values, "index", None)
        if index is None or not callable(getattr(index, "equals", None)):
            continue
        if first is None:
            first = (name, index)
        elif len(index) == len(first[1]) and not bool(index.equals(first[1])):
            raise TraceError(
                f"the Series '{first[0]}' and '{name}' have different indexes, and stlc reads "
                "samples by position",
                hint="align them first, e.g. into one DataFrame: pandas.DataFrame(series)",
            )


def column_shape(values: Any) -> tuple[int, ...]:
    shape = getattr(values, "shape", None)  # arrays and Series, without converting them
    if isinstance(shape, tuple):
        return shape
    to_numpy = getattr(values, "to_numpy", None)
    if callable(to_numpy):
        return tuple(np.shape(to_numpy()))
    try:
        return tuple(np.shape(values))
    except ValueError:  # ragged nested lists
        return (len(values),)


def check_lengths(columns: Mapping[str, Any], batched: bool) -> None:
    """Every column has the same number of samples (the last axis of a batched trace)."""
    first: tuple[str, int] | None = None
    for name, values in columns.items():
        shape = column_shape(values)
        if not shape:
            raise TraceError(f"signal '{name}' must be a 1-D array, got a single value")
        n = shape[-1] if batched else shape[0]
        if first is None:
            first = (name, n)
        elif n != first[1]:
            raise TraceError(
                f"signals have unequal lengths: '{first[0]}' has {first[1]} samples, "
                f"'{name}' has {n}"
            )


def shown(value: object) -> str:
    """`value` for an error message: an integer of hundreds of digits as its magnitude."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**16:
        digits = int(abs(value).bit_length() * math.log10(2))
        return f"an integer of about {'-' if value < 0 else ''}10^{digits}"
    return f"{value!r:.60}"


def _real_type(kind: type) -> bool:
    # numpy registers timedelta64 as an integer type: a duration is not a sample value
    return issubclass(kind, numbers.Real | np.bool_) and not issubclass(kind, np.timedelta64)


def is_number(value: object) -> bool:
    """The one rule: a real number (bool, int, float, Fraction, numpy numbers), not text."""
    return _real_type(type(value))


def fits_float64(value: Any) -> bool:
    """Whether float(value) does not overflow."""
    try:
        float(value)
    except OverflowError:
        return False
    return True


def real(value: object, what: str, error: type[StlcError] = StlcError) -> float:
    """A single value as a float, by the one rule; `what` names it in the error."""
    if not is_number(value):
        raise error(f"{what} must be a real number, got {type(value).__name__} {shown(value)}")
    try:
        return float(value)  # type: ignore[arg-type]
    except OverflowError:
        raise error(f"{what} is too large for float64: {shown(value)}") from None


def numeric(name: str, values: Any) -> Array:
    """One column as float64 by the one rule: numbers or booleans, never text, dates, complex
    numbers or masked entries."""
    if isinstance(values, np.ma.MaskedArray):
        mask = np.ma.getmaskarray(values)
        if mask.any():
            index = np.unravel_index(int(np.argmax(mask)), mask.shape)
            raise TraceError(
                f"signal '{name}' has a masked value at sample {index[-1]}",
                hint="fill or drop the masked samples first (array.filled(v) or compressed())",
            )
        values = np.ma.getdata(values)
    if not isinstance(values, np.ndarray):
        to_numpy = getattr(values, "to_numpy", None)  # a pandas or polars Series
        values = to_numpy() if callable(to_numpy) else values
    try:
        arr = np.asarray(values)
    except (TypeError, ValueError, OverflowError):
        raise TraceError(f"signal '{name}' is not numeric") from None
    if arr.dtype.kind in "biuf":
        return arr.astype(np.float64, copy=False)
    if arr.dtype.kind == "O":
        return _objects(name, arr)
    raise TraceError(f"signal '{name}' is not numeric: its dtype is {arr.dtype}")


def _objects(name: str, arr: NDArray[Any]) -> Array:
    """An object column (Python lists of mixed numbers, pandas object columns) by the rule."""
    items = arr.ravel().tolist()
    kinds = {type(v) for v in items}
    bad_kinds = {k for k in kinds if not _real_type(k)}
    if bad_kinds:
        bad = next(v for v in items if type(v) in bad_kinds)
        why = (
            "text is never read as a number"
            if isinstance(bad, (str, bytes))
            else f"a {type(bad).__name__} is not read as one"
        )
        raise TraceError(
            f"signal '{name}' is not numeric: it holds {shown(bad)}",
            hint=f"convert it to numbers first ({why})",
        )
    try:
        return arr.astype(np.float64)
    except OverflowError:
        bad = next(v for v in items if not fits_float64(v))
        raise TraceError(
            f"signal '{name}' holds a value too large for float64: {shown(bad)}"
        ) from None
    except (TypeError, ValueError):
        raise TraceError(f"signal '{name}' is not numeric") from None


def check_finite(name: str, arr: Array) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        index = np.unravel_index(int(np.argmax(bad)), arr.shape)
        missing = "NaN is a missing value: fill or drop it first" if np.isnan(arr[index]) else ""
        raise TraceError(
            f"signal '{name}' has a non-finite value {arr[index]} at sample {index[-1]}",
            hint=missing,
        )
