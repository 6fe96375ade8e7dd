"""What the online monitor reads: samples and chunks as the engine's rows, the errors for those
that cannot be read, declared ranges, and the engine's single step loaded once per process."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from stlc._arrays import Array
from stlc.compiler.bounds import rho_bounds
from stlc.errors import TraceError, did_you_mean
from stlc.semantics.api import FormulaLike
from stlc.semantics.forms import is_number, shown
from stlc.semantics.trace import TraceLike, as_trace, trace_length
from stlc.spec import SpecFormula
from stlc.syntax import ast as A
from stlc.syntax.structure import postorder


def given_ranges(formula: FormulaLike) -> dict[str, tuple[float, float]]:
    """The declared signal ranges of a SpecFormula (none for text or an AST); a formula whose
    bounds overflow over them is refused here, before any sample (stlc.compiler.bounds)."""
    if not isinstance(formula, SpecFormula):
        return {}
    ranges = formula.signal_ranges()
    for leaf in postorder(formula.expanded):
        if isinstance(leaf, A.Compare):
            rho_bounds(leaf, ranges)
    return ranges


_ENTRY: list[Any] = []


def one_entry() -> Any:
    """The engine's single step, loaded once per process."""
    if not _ENTRY:
        from stlc.monitor.engine import one_entry as load

        _ENTRY.append(load())
    return _ENTRY[0]


#: the types of a sample value that need no check: Python's and numpy's reals (a subclass of
#: one of them, or a 0-d array, is checked by `sample_value`)
PLAIN: frozenset[type] = frozenset(
    {float, int, bool, np.float64, np.float32, np.float16, np.bool_}
    | {np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint16, np.uint32, np.uint64}
)


def sample_value(name: str, value: Any) -> Any:
    """A value of a pushed sample whose type is not in PLAIN, if it is a number by the one
    rule of `stlc.semantics.forms` (or a 0-d numeric array, as a chunk's column reads it);
    else the TraceError that names the signal and the value. Whatever has `__float__` is not
    a number for that: a duration, a complex number, a Decimal are refused, as in a chunk."""
    if readable(value):
        return value
    raise TraceError(f"signal '{name}' is not a number: {shown(value)}")


def readable(value: Any) -> bool:
    """Whether a sample value is a number by the rule of `sample_value`."""
    if is_number(value):
        return True
    return isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "biuf"


def missing(mapping: Mapping[str, Any], name: str, what: str) -> TraceError:
    known = ", ".join(map(str, mapping)) or "none"
    return TraceError(
        f"the {what} has no signal '{name}' (it has: {known})",
        hint=did_you_mean(name, map(str, mapping)),
    )


def bad_sample(sample: Any, signals: tuple[str, ...], at: int) -> TraceError:
    """The precise error for a sample that could not be read; `at` is its index."""
    if not isinstance(sample, Mapping):
        return TraceError(
            f"a sample is a mapping from signal name to value, got {type(sample).__name__}"
        )
    for name in signals:
        if name not in sample:
            return missing(sample, name, "sample")
        value = sample[name]
        try:
            if readable(value):
                float(value)
                continue
        except (TypeError, ValueError):
            pass
        except OverflowError:
            return TraceError(
                f"signal '{name}' is too large for a float64: {shown(value)} at sample {at}"
            )
        return TraceError(f"signal '{name}' is not a number: {shown(value)} at sample {at}")
    return TraceError(f"the sample could not be read: {shown(sample)}")


def chunk_rows(columns: TraceLike, signals: tuple[str, ...], names: Sequence[str] | None) -> Array:
    """A chunk in any form of trace as a (samples x signals) array, the lengths checked; its
    values are checked sample by sample by the engine."""
    arrays = as_trace(
        columns, signals=names, needed=signals, what="chunk", finite=False, allow_empty=True
    )
    rows = np.empty((trace_length(arrays), len(signals)))
    for j, name in enumerate(signals):
        rows[:, j] = arrays[name]
    return rows
