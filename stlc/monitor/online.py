"""Online monitoring: verdicts as samples arrive, equal to the offline semantics, in O(hrz) memory.

This module owns the monitor's interface (`Monitor`, `Verdicts`) and its input validation; the
incremental algorithms are in `stlc.monitor.engine`, the compiled formula in `program`.

    monitor = Monitor("G[0,100) (F[0,10) (x > 0.5) & y < 0.8)", delta=2)
    for sample in stream:
        for v in monitor.push(sample):           # usually one verdict, hrz - 1 samples late
            print(v.t, v.satisfied, v.robustness, v.theta_left, v.delayed_robustness)
    rest = monitor.finish()                       # the last hrz - 1 verdicts

Latency: the verdict at t is final, and returned, by the call that brings sample t + hrz - 1.
At the end, `finish()` holds the last sample, as the offline semantics do past the end of a
trace, so the concatenated verdicts of a stream equal `robustness_signal`, `satisfied_signal`
and `temporal_robustness_signal(side="left")` of the whole trace at every t, and
`delayed_robustness` at every t: the same float64 values, infinities included (a zero may differ
in sign: which of tied +0.0 and -0.0 a max or min returns depends on the evaluation order, which
the offline semantics do not fix either).

A stream shorter than hrz is not refused: `finish()` returns one verdict per sample, what the
offline semantics give on the trace extended by holding its last sample (the offline functions
refuse such a trace). A stream with no sample has no verdicts.

Errors are `TraceError`s with the offending signal and sample, checked before the sample changes
the state: a sample that is rejected (missing signal, not a number, NaN or infinite, or a
comparison that is undefined, e.g. 0 / 0) leaves the monitor as it was before it, so the stream
can go on. When a chunk is rejected at its k-th sample, the samples before it are kept and the
verdicts they made final are returned by the next call. Signals a formula does not read are
ignored (in a chunk, only their lengths are checked). A chunk is any form of trace
`stlc.semantics.trace.as_trace` takes. After `finish()` every call is an error.

Memory: O(hrz + delta) numbers per node of the formula, never the trace (`engine` says how).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from stlc._arrays import Array
from stlc.errors import ArgumentError, StlcError, TraceError, did_you_mean
from stlc.limits import check_memory
from stlc.monitor.verdicts import COLUMNS, Verdict, Verdicts
from stlc.semantics.api import FormulaLike, as_formula
from stlc.semantics.trace import TraceLike, as_trace, trace_length
from stlc.spec import check_delta
from stlc.syntax import ast as A
from stlc.syntax.horizon import hrz
from stlc.syntax.printer import to_text

if TYPE_CHECKING:
    from stlc.monitor.program import Program

__all__ = ["Monitor", "Verdict", "Verdicts"]


def _check_delta(formula: A.Formula, delta: int | None) -> int | None:
    """`delta` as an int, if it is None or a delay bound (stlc.spec.check_delta) whose state
    fits the memory budget: a queue of about 2 (delta + 1) numbers, and the first sample held
    for max(hrz - 1, delta) steps before the start."""
    if delta is None:
        return None
    if isinstance(delta, bool) or not isinstance(delta, int | np.integer) or delta < 0:
        raise ArgumentError(f"delta must be None or an integer >= 0, got {delta!r}")
    delta = check_delta(int(delta))
    atoms, variables = A.names(formula)
    pre = max(hrz(formula) - 1, delta)
    need = 16 * (1 << delta.bit_length()) + 16 * pre * max(len(atoms | variables), 1)
    check_memory(f"a monitor with delta = {delta}", need, "monitor with a smaller delta")
    return delta


class Monitor:
    """Online monitor of one bounded formula: push samples, get the verdicts that became final.

    `formula` is text, an AST or a checked `SpecFormula`; `delta` (optional) adds rho_delta.
    State: O(hrz + delta) numbers per formula node, whatever the stream's length.
    """

    def __init__(self, formula: FormulaLike, delta: int | None = None) -> None:
        try:  # numba: imported with the first monitor, not with stlc
            from stlc.monitor import engine, program
        except ImportError as exc:
            raise StlcError(f"the online monitor needs numba ({exc}): pip install numba") from None

        self.formula = as_formula(formula)
        self.delta = _check_delta(self.formula, delta)
        self._program: Program = program.compile_program(self.formula, self.delta)
        self._run = engine.run
        self._status = (engine.H_ERROR, engine.H_ERROR_ROW, engine.H_ERROR_ARG)
        self.signals: tuple[str, ...] = self._program.signals
        self.hrz: int = self._program.hrz
        self._columns = tuple(enumerate(self.signals))
        self._ints, self._floats = self._program.fresh_state()
        self._row = _buffer(len(self.signals))  # the sample being pushed
        self._last = _buffer(len(self.signals))  # the last accepted sample
        self._samples = 0
        self._emitted = 0
        self._finished = False
        self._pending: Verdicts | None = None
        self._none = Verdicts.empty(0, self.delta is not None)

    def __repr__(self) -> str:
        return (
            f"Monitor({to_text(self.formula)!r}, delta={self.delta}, hrz={self.hrz}, "
            f"samples={self._samples}{', finished' if self._finished else ''})"
        )

    @property
    def samples(self) -> int:
        """How many samples the monitor has accepted."""
        return self._samples

    @property
    def finished(self) -> bool:
        """Whether `finish()` was called."""
        return self._finished

    def push(self, sample: Mapping[str, Any]) -> Verdicts:
        """Take one sample (signal -> value); return the verdicts that became final."""
        if self._finished:
            raise self._after_finish()
        row, values = self._row
        try:
            for j, name in self._columns:
                values[j] = sample[name]
        except (LookupError, TypeError, ValueError):
            raise _bad_sample(sample, self.signals) from None
        if not self._samples or self._pending is not None:
            return self._feed(row)
        out = np.empty((1, COLUMNS))  # the common case, kept short: one step, one verdict
        count = self._run(self._ints, self._floats, row, out)
        if count < 0:
            raise self._error(row)
        self._samples += 1
        self._row, self._last = self._last, self._row
        if not count:
            return self._none
        self._emitted += 1
        return Verdicts(self._emitted - 1, out, self.delta is not None)

    def push_many(self, columns: TraceLike, *, signals: Sequence[str] | None = None) -> Verdicts:
        """Take a chunk (signal -> 1-D array of equal lengths, or any form of trace: a data
        frame, a structured array, a 2-D array with `signals=[names]`); return the final
        verdicts."""
        if self._finished:
            raise self._after_finish()
        rows = _chunk(columns, self.signals, signals)
        if not len(rows):
            return self._take_pending(self._none)
        return self._feed(rows)

    def finish(self) -> Verdicts:
        """End the stream: samples past the end hold the last one; return the last verdicts."""
        if self._finished:
            raise self._after_finish()
        self._finished = True
        if not self._samples:
            return self._take_pending(self._none)
        tail = np.repeat(self._last[0], self.hrz - 1, axis=0)
        out = np.empty((len(tail), COLUMNS))
        count = self._run(self._ints, self._floats, tail, out)
        return self._take_pending(self._verdicts(out, count))

    # ---------------------------------------------------------------- internals

    def _feed(self, rows: Array) -> Verdicts:
        """Run `rows`; the very first sample is preceded by `pre` copies of itself."""
        first, pre = self._samples == 0, self._program.pre
        data = np.concatenate([np.repeat(rows[:1], pre, axis=0), rows]) if first and pre else rows
        out = np.empty((len(rows), COLUMNS))
        count = self._run(self._ints, self._floats, data, out)
        rejected, count = count < 0, max(count, -1 - count)
        accepted = int(self._ints[self._status[1]]) - (pre if first else 0)
        if accepted > 0:
            self._samples += accepted
            self._last[1][:] = rows[accepted - 1]
        error = self._error(rows[max(accepted, 0)]) if rejected else None
        if first and accepted <= 0:  # the first sample itself was rejected: forget the padding
            self._ints, self._floats = self._program.fresh_state()
        verdicts = self._take_pending(self._verdicts(out, count))
        if error is not None:
            self._pending = verdicts if len(verdicts) else None
            raise error
        return verdicts

    def _verdicts(self, out: Array, count: int) -> Verdicts:
        t0 = self._emitted
        self._emitted += count
        return Verdicts(t0, out[:count], self.delta is not None)

    def _take_pending(self, verdicts: Verdicts) -> Verdicts:
        if self._pending is None:
            return verdicts
        pending, self._pending = self._pending, None
        return Verdicts.concat([pending, verdicts])

    def _error(self, row: Array) -> TraceError:
        """The error the last run stopped at; `row` is the rejected sample, whose index is
        the number of samples accepted before it."""
        from stlc.monitor.engine import NOT_FINITE

        code, arg = int(self._ints[self._status[0]]), int(self._ints[self._status[2]])
        if code == NOT_FINITE:
            value = np.ravel(row)[arg]
            return TraceError(
                f"signal '{self.signals[arg]}' has a non-finite value {value} "
                f"at sample {self._samples}"
            )
        text = self._program.leaf_texts[arg]
        return TraceError(f"'{text}' is undefined (NaN) at sample {self._samples}")

    def _after_finish(self) -> StlcError:
        return StlcError(f"the stream has ended: finish() was called after {self._samples} samples")


def _buffer(width: int) -> tuple[Array, Array]:
    """One sample as a (1, width) array and a 1-D view of it."""
    row = np.empty((1, width))
    return row, row[0]


def _missing(mapping: Mapping[str, Any], name: str, what: str) -> TraceError:
    known = ", ".join(map(str, mapping)) or "none"
    return TraceError(
        f"the {what} has no signal '{name}' (it has: {known})",
        hint=did_you_mean(name, map(str, mapping)),
    )


def _bad_sample(sample: Any, signals: tuple[str, ...]) -> TraceError:
    """The precise error for a sample that could not be read."""
    if not isinstance(sample, Mapping):
        return TraceError(
            f"a sample is a mapping from signal name to value, got {type(sample).__name__}"
        )
    for name in signals:
        if name not in sample:
            return _missing(sample, name, "sample")
        try:
            float(sample[name])
        except (TypeError, ValueError):
            return TraceError(f"signal '{name}' is not a number: {sample[name]!r}")
    return TraceError(f"the sample could not be read: {sample!r}")


def _chunk(columns: TraceLike, signals: tuple[str, ...], names: Sequence[str] | None) -> Array:
    """A chunk in any form of trace as a (samples x signals) array, the lengths checked; its
    values are checked sample by sample by the engine."""
    arrays = as_trace(
        columns, signals=names, needed=signals, what="chunk", finite=False, allow_empty=True
    )
    rows = np.empty((trace_length(arrays), len(signals)))
    for j, name in enumerate(signals):
        rows[:, j] = arrays[name]
    return rows
