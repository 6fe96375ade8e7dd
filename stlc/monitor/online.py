"""Online monitoring: verdicts as samples arrive, equal to the offline semantics, in O(hrz) memory.

This module owns the monitor's interface (`Monitor`, `Verdicts`) and its input validation; the
incremental algorithms are in `stlc.monitor.engine`, the compiled formula in `program`, the
names of shown sub-formulas in `nodes`.

    monitor = Monitor("G[0,100) (F[0,10) (x > 0.5) & y < 0.8)", delta=2)
    for sample in stream:
        for v in monitor.push(sample):           # usually one verdict, hrz - 1 samples late
            print(v.t, v.satisfied, v.robustness, v.theta_left, v.delayed_robustness)
    rest = monitor.finish()                       # the last hrz - 1 verdicts

Latency: the verdict at t is final, and returned, by the call that brings sample t + hrz - 1.
At the end, `finish()` holds the last sample, as the offline semantics do past the end of a
trace, so the concatenated verdicts of a stream equal `robustness_signal`, `satisfied_signal`
and `temporal_robustness_signal(side="left")` of the whole trace at every t, and
`delayed_robustness` at every t: the same float64 values, infinities included (a zero rho is
+0.0; offline its sign depends on the evaluation order).

`push_values(*values)` is `push` with the values in the order of `monitor.signals`, without a
mapping. With `nodes=True` every verdict also carries rho of the named sub-formulas at t
(`Verdicts.nodes`; `stlc.monitor.nodes` says which and how they are named).

A stream shorter than hrz is not refused: `finish()` returns one verdict per sample, what the
offline semantics give on the trace extended by holding its last sample (the offline functions
refuse such a trace). A stream with no sample has no verdicts.

Errors are `TraceError`s with the offending signal and sample, checked before the sample changes
the state: a sample that is rejected (missing signal, not a number, NaN or infinite, or a
comparison that is undefined, e.g. 0 / 0) leaves the monitor as it was before it, so the stream
can go on. When a chunk is rejected at its k-th sample, the samples before it are kept (the
last of them is the one `finish()` holds) and the verdicts they made final are returned by the
next call. Signals a formula does not read are ignored (in a chunk, only their lengths are
checked). A chunk is any form of trace `stlc.semantics.trace.as_trace` takes. After `finish()`
every call is an error.

Memory: O(hrz + delta) numbers per node of the formula, never the trace (`engine` says how),
estimated and checked against the budget of `stlc.limits` before anything is allocated.
Copies (`copy.deepcopy`, `pickle`) are independent monitors in the same state.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from stlc._arrays import Array
from stlc.errors import ArgumentError, StlcError, TraceError
from stlc.monitor.eager import Pending, eager_context, kept, no_pending, pending
from stlc.monitor.nodes import NodesLike, shown_nodes
from stlc.monitor.samples import (
    PLAIN,
    bad_sample,
    chunk_rows,
    given_ranges,
    one_entry,
    sample_value,
)
from stlc.monitor.verdicts import COLUMNS, Block, One, Verdict, Verdicts
from stlc.semantics.api import FormulaLike, as_formula
from stlc.semantics.trace import TraceLike
from stlc.semantics.undefined import leaf_error
from stlc.spec import check_delta
from stlc.syntax.printer import to_text

if TYPE_CHECKING:
    from stlc.monitor.program import Program

__all__ = ["Monitor", "Verdict", "Verdicts"]

_new = object.__new__

#: rows of the block that single pushes write their verdicts into (then a new block)
_OUT_ROWS = 512
_LAST_ROW = _OUT_ROWS - 1
#: the most steps fed to the engine at once when padding (hold before the start, after the end)
_PIECE = 1 << 14


def _check_delta(delta: int | None) -> int | None:
    """`delta` as an int, if it is None or a delay bound (stlc.spec.check_delta); its queue is
    part of the program's memory estimate."""
    if delta is None:
        return None
    if isinstance(delta, bool) or not isinstance(delta, int | np.integer) or delta < 0:
        raise ArgumentError(f"delta must be None or an integer >= 0, got {delta!r}")
    return check_delta(int(delta))


class Monitor:
    """Online monitor of one bounded formula: push samples, get the verdicts that became final.

    `formula` is text, an AST or a checked `SpecFormula`; `delta` (optional) adds rho_delta;
    `nodes` (True, "all" or a mapping name -> sub-formula) adds rho of sub-formulas to every
    verdict. State: O(hrz + delta) numbers per formula node, whatever the stream's length.
    """

    def __init__(
        self,
        formula: FormulaLike,
        delta: int | None = None,
        eager: bool = False,
        nodes: NodesLike = False,
    ) -> None:
        try:  # numba: imported with the first monitor, not with stlc
            from stlc.monitor import program
        except ImportError as exc:
            raise StlcError(f"the online monitor needs numba ({exc}): pip install numba") from None

        self.formula = as_formula(formula)
        self.delta = _check_delta(delta)
        names, show = shown_nodes(formula, self.formula, nodes)
        self.node_names: tuple[str, ...] = names
        self._program: Program = program.compile_program(self.formula, self.delta, show)
        self.signals: tuple[str, ...] = self._program.signals
        self.hrz: int = self._program.hrz
        self._ints, self._floats = self._program.fresh_state()
        if not isinstance(eager, bool):
            raise ArgumentError(f"eager must be True or False, got {eager!r}")
        self._ranges = given_ranges(formula) if eager else None
        self._context = eager_context(self.formula, self.hrz) if eager else (0, 0)
        self._recent = np.empty((0, len(self.signals)))  # eager: the pending samples
        self._finished = False
        self._final = 0  # the samples accepted, once finished
        self._pending: Verdicts | None = None
        self._attach()

    def _attach(self) -> None:
        """The parts that are not state: the engine, views, the block single pushes fill, and
        the addresses `engine.one` finds them at (current whenever the arrays change)."""
        from stlc.monitor import engine as E

        self._E = E
        self._run, self._one = E.run, one_entry()
        self._columns = tuple(enumerate(self.signals))
        ints, floats = self._ints, self._floats
        at, self._n_signals = int(ints[E.H_ROW]), len(self.signals)
        # where a push writes the sample: a memoryview of the state takes a Python float
        # faster than numpy (the values are checked before: it takes anything with __float__)
        self._values: Any = floats.data[at : at + self._n_signals]
        self._kind = (self.delta is not None, self.node_names)
        self._width = COLUMNS + len(self.node_names)
        self._address = ints.ctypes.data
        ints[E.H_NINTS], ints[E.H_NFLOATS] = len(ints), len(floats)
        ints[E.H_FLOATS] = floats.ctypes.data
        ints[E.H_OUT_ROWS], ints[E.H_WIDTH] = _OUT_ROWS, self._width
        self._new_block()
        self._none = Verdicts.empty(0, *self._kind)
        self._refresh_fast()

    def _refresh_fast(self) -> None:
        """Whether a single push takes the short way (`engine.one` runs): after the first
        sample, nothing pending, not finished, not eager."""
        fast = bool(self._ints[self._E.H_STEP]) and self._pending is None
        fast = fast and not self._finished and self._ranges is None
        self._ints[self._E.H_FAST] = fast

    def _new_block(self) -> None:
        """A new block for the verdict rows of single pushes (the old one stays with the
        verdicts that point into it)."""
        out = np.empty((_OUT_ROWS, self._width))
        self._blk = Block(out, self._kind)
        self._ints[self._E.H_OUT] = out.ctypes.data
        self._at = self._ints[self._E.H_AT] = 0

    def _reset(self) -> None:
        """Back to the state before the first sample."""
        self._ints, self._floats = self._program.fresh_state()
        self._attach()

    def __getstate__(self) -> dict[str, Any]:
        keep = ("formula", "delta", "node_names", "_program", "signals", "hrz", "_ints")
        more = ("_floats", "_finished", "_final", "_pending", "_ranges", "_recent", "_context")
        from stlc.monitor.engine import LAYOUT

        return {"_layout": LAYOUT, **{k: self.__dict__[k] for k in (*keep, *more)}}

    def __setstate__(self, state: dict[str, Any]) -> None:
        from stlc.monitor.engine import LAYOUT

        layout = state.pop("_layout", None)
        if layout != LAYOUT:  # the state arrays hold addresses and offsets of one layout
            saved = (
                "by a version of stlc before state layouts were recorded"
                if layout is None
                else f"with state layout {layout} by another version of stlc"
            )
            raise StlcError(
                f"this Monitor was saved {saved}, and this one reads layout {LAYOUT}: "
                "build a new Monitor and push the stream again"
            )
        self.__dict__.update(state)
        self._attach()

    def __repr__(self) -> str:
        return (
            f"Monitor({to_text(self.formula)!r}, delta={self.delta}, hrz={self.hrz}, "
            f"samples={self.samples}{', finished' if self._finished else ''})"
        )

    @property
    def samples(self) -> int:
        """How many samples the monitor has accepted."""
        if self._finished:
            return self._final
        steps = int(self._ints[self._E.H_STEP])
        return steps - self._program.pre if steps else 0

    @property
    def pending(self) -> Pending:
        """With eager=True: the samples whose verdict is not final yet, each with the interval
        of rho the stream can still reach (`stlc.monitor.eager`); empty after finish()."""
        if self._ranges is None:
            raise StlcError("pending intervals need Monitor(..., eager=True)")
        if self._finished:
            return no_pending()
        count = min(self.samples, self.hrz - 1)
        context = len(self._recent) - count
        return pending(
            self.formula,
            self.signals,
            self._ranges,
            self._recent,
            self.samples - count,
            self.hrz,
            context,
        )

    @property
    def finished(self) -> bool:
        """Whether `finish()` was called."""
        return self._finished

    def push(self, sample: Mapping[str, Any]) -> Verdicts:
        """Take one sample (signal -> value); return the verdicts that became final."""
        values = self._values
        try:
            for j, name in self._columns:
                value = sample[name]
                if type(value) not in PLAIN:
                    value = sample_value(name, value)
                values[j] = value
        except (LookupError, TypeError, ValueError, OverflowError, TraceError):
            return self._refuse(sample)
        # one step, at most one verdict, written into row `_at` of the block `_blk` (a full
        # block is left to the verdicts that point into it)
        t = self._one(self._address)
        if t < 0:
            return self._not_one(t)
        v = _new(One)
        v._t0, v._lo, v._blk = t, self._at, self._blk
        if v._lo == _LAST_ROW:
            self._new_block()
        else:
            self._at += 1
        return v

    def push_values(self, *values: float) -> Verdicts:
        """`push` with the values in the order of `signals` (no mapping to build or read)."""
        if len(values) != self._n_signals:
            raise self._count_error(values)
        row = self._values
        try:
            for j, value in enumerate(values):
                if type(value) not in PLAIN:
                    value = sample_value(self.signals[j], value)
                row[j] = value
        except (TypeError, ValueError, OverflowError, TraceError):
            return self._refuse(dict(zip(self.signals, values, strict=True)))
        t = self._one(self._address)  # as in `push`
        if t < 0:
            return self._not_one(t)
        v = _new(One)
        v._t0, v._lo, v._blk = t, self._at, self._blk
        if v._lo == _LAST_ROW:
            self._new_block()
        else:
            self._at += 1
        return v

    def _refuse(self, sample: Any) -> Verdicts:
        """Raise the error of a sample that could not be read (or of a finished stream)."""
        if self._finished:
            raise self._after_finish()
        raise bad_sample(sample, self.signals, self.samples)

    def _count_error(self, values: tuple[Any, ...]) -> TraceError:
        return TraceError(
            f"push_values takes {self._n_signals} values ({', '.join(self.signals)}), "
            f"got {len(values)}"
        )

    def _not_one(self, code: int) -> Verdicts:
        """A single push that made no verdict final (-1: the first hrz - 1), was rejected (-2),
        or takes the slow way (-3: the first sample, verdicts pending, eager, or finished)."""
        if code == -1:
            return self._none
        if code == -2:
            raise self._error(np.array(self._values, dtype=np.float64))
        if self._finished:
            raise self._after_finish()
        return self._feed(np.array(self._values, dtype=np.float64).reshape(1, -1))

    def push_many(self, columns: TraceLike, *, signals: Sequence[str] | None = None) -> Verdicts:
        """Take a chunk (signal -> 1-D array of equal lengths, or any form of trace: a data
        frame, a structured array, a 2-D array with `signals=[names]`); return the final
        verdicts."""
        if self._finished:
            raise self._after_finish()
        rows = chunk_rows(columns, self.signals, signals)
        if not len(rows):
            return self._take_pending(self._none)
        return self._feed(rows)

    def finish(self) -> Verdicts:
        """End the stream: samples past the end hold the last one; return the last verdicts."""
        if self._finished:
            raise self._after_finish()
        self._final = self.samples
        self._finished = True
        self._refresh_fast()
        if not self._final:
            return self._take_pending(self._none)
        out = np.empty((self.hrz - 1, self._width))
        t0 = int(self._ints[self._E.H_EMITTED])
        count = self._hold(self._program.last_sample(self._floats), self.hrz - 1, out)
        return self._take_pending(Verdicts(t0, out[:count], *self._kind))

    # ---------------------------------------------------------------- internals

    def _hold(self, row: Array, steps: int, out: Array) -> int:
        """Feed `steps` copies of one accepted sample, in pieces; return the verdict count."""
        piece = np.repeat(row, min(steps, _PIECE), axis=0)
        count = 0
        while steps > 0:
            n = min(steps, _PIECE)
            count += self._run(self._ints, self._floats, piece[:n], out, count)
            steps -= n
        return count

    def _feed(self, rows: Array) -> Verdicts:
        """Run `rows`; the very first sample is preceded by `pre` copies of itself."""
        E = self._E
        if not self._ints[E.H_STEP] and self._program.pre:
            if self._run(self._ints, self._floats, rows[:1], self._blk.base[:0], 0) < 0:
                error = self._error(rows[0])  # the first sample is rejected: nothing is kept
                self._reset()
                raise error
            self._reset()
            self._hold(rows[:1], self._program.pre, self._blk.base[:0])
        out = np.empty((len(rows), self._width))
        t0 = int(self._ints[E.H_EMITTED])
        count = self._run(self._ints, self._floats, rows, out, 0)
        rejected, count = count < 0, max(count, -1 - count)
        verdicts = self._take_pending(Verdicts(t0, out[:count], *self._kind))
        if self._ranges is not None:
            accepted = int(self._ints[E.H_ERROR_ROW])
            self._recent = kept(self._recent, rows[:accepted], self.hrz, self._context)
        if rejected:
            error = self._error(rows[int(self._ints[E.H_ERROR_ROW])])
            self._pending = verdicts if len(verdicts) else None
            self._refresh_fast()
            raise error
        self._refresh_fast()
        return verdicts

    def _take_pending(self, verdicts: Verdicts) -> Verdicts:
        if self._pending is None:
            return verdicts
        pending, self._pending = self._pending, None
        self._refresh_fast()
        return Verdicts.concat([pending, verdicts])

    def _error(self, row: Array) -> TraceError:
        """The error the last run stopped at; `row` is the rejected sample, whose index is
        the number of samples accepted before it."""
        code, arg = int(self._ints[self._E.H_ERROR]), int(self._ints[self._E.H_ERROR_ARG])
        if code == self._E.NOT_FINITE:
            value = np.ravel(row)[arg]
            return TraceError(
                f"signal '{self.signals[arg]}' has a non-finite value {value} "
                f"at sample {self.samples}"
            )
        sample = dict(zip(self.signals, np.ravel(row).tolist(), strict=True))
        return leaf_error(self._program.leaf_texts[arg], sample, self.samples)

    def _after_finish(self) -> StlcError:
        n = self.samples
        return StlcError(
            f"the stream has ended: finish() was called after {n} sample{'' if n == 1 else 's'}"
        )
