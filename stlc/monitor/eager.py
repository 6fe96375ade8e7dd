"""Eager verdicts: for every sample whose verdict is still pending, the interval of rho that the
stream can still reach (robust satisfaction intervals), given the declared signal ranges.

This module owns `Pending` and its computation; `Monitor(..., eager=True)` keeps the last
hrz - 1 samples and recomputes the intervals after every call that brings samples.

At the newest sample k, the pending times are t = k - hrz + 2 .. k (earlier ones are final).
rho at t reads the samples t .. t + hrz - 1, of which those after k are not known yet. Every
leaf (comparison, atom, constant) at a known time has its value; at an unknown time it can take
any value in its bounds over the declared ranges (`stlc.compiler.bounds.rho_bounds`; a signal
without a declared range is unbounded). The interval [low, high] of each node follows by
interval arithmetic: min, max and the windows of F, G and U are monotone, so they map the lows
to the low and the highs to the high, and negation swaps them. It is sound (rho of every
continuation lies in it) and exact when no leaf is read twice in opposite polarities (e.g.
under `<->`), where the interval can be wider than what the stream can reach. When low > 0 the
verdict is satisfied, when high < 0 violated, before it is final.

Cost: O(hrz x nodes) numbers per call (the windows by the offline kernels, an until in
O(hrz log hrz)), in numpy; the plain monitor stays O(1).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array
from stlc.compiler.bounds import Bounds, rho_bounds
from stlc.errors import StlcError
from stlc.semantics import kernels as K
from stlc.semantics.api import robustness_signal
from stlc.syntax import ast as A
from stlc.syntax.horizon import has_past, past_depth
from stlc.syntax.printer import short_text
from stlc.syntax.structure import postorder

Bounds2 = tuple[Array, Array]  # the lows and highs of a node at every time


@dataclass(frozen=True)
class Pending:
    """The samples whose verdict is not final yet: their times `t`, and the interval
    [`low`, `high`] of rho that the stream can still reach at each."""

    t: NDArray[np.int64]
    low: Array
    high: Array

    @property
    def decided(self) -> NDArray[np.bool_]:
        """Whether the verdict is known already: low > 0 (satisfied) or high < 0 (violated)."""
        return (self.low > 0) | (self.high < 0)

    @property
    def satisfied(self) -> NDArray[np.bool_]:
        """The verdict where it is decided (low > 0); False where it is not."""
        return self.low > 0

    def __len__(self) -> int:
        return len(self.t)


def eager_context(phi: A.Formula, h: int) -> tuple[int, int]:
    """What an eager monitor keeps besides its pending samples: (the samples before them that
    past-time operators read, the held copies of the first sample before the stream that
    they read at its start); refused for a pending verdict that reads the whole past."""
    if not has_past(phi) or h == 1:  # without past operators, or nothing is ever pending
        return 0, 0
    depth = past_depth(phi)
    if depth is None:
        raise StlcError(
            f"eager intervals need a bounded past, but '{short_text(phi)}' reads the whole past "
            "(an unbounded O, H or S) before it is decided",
            hint="bound its past-time operators (O[a,b), H[a,b), S[a,b)) or monitor without eager",
        )
    return depth, h - 1


def kept(recent: Array, rows: Array, h: int, context: tuple[int, int]) -> Array:
    """The samples an eager monitor keeps after `rows` were accepted (`eager_context`)."""
    if h == 1:
        return recent[:0]
    depth, pad = context
    if not len(recent) and pad and len(rows):  # the stream starts: its first sample held
        rows = np.concatenate([np.repeat(rows[:1], pad, axis=0), rows])
    return np.concatenate([recent, rows])[-(h - 1 + depth) :]


def no_pending() -> Pending:
    return Pending(np.empty(0, dtype=np.int64), np.empty(0), np.empty(0))


def pending(
    phi: A.Formula,
    signals: tuple[str, ...],
    ranges: Mapping[str, Bounds],
    recent: Array,
    first: int,
    h: int,
    context: int = 0,
) -> Pending:
    """The intervals of the pending times: `recent` holds `context` samples that the past-time
    operators read, then the samples first, first + 1, ... up to the newest (rows x signals),
    all of them pending."""
    n = len(recent)
    if n <= context:
        return no_pending()
    length = n + h - 1
    known = {name: recent[:, j] for j, name in enumerate(signals)}
    memo: dict[int, tuple[Array, Array]] = {}
    for node in postorder(phi):
        memo[id(node)] = _node(node, memo, known, ranges, n, length)
    low, high = memo[id(phi)]
    times = np.arange(first, first + n - context, dtype=np.int64)
    return Pending(times, low[context:n], high[context:n])


def _node(
    node: A.Formula,
    memo: dict[int, tuple[Array, Array]],
    known: dict[str, Array],
    ranges: Mapping[str, Bounds],
    n: int,
    length: int,
) -> tuple[Array, Array]:
    kids = [memo[id(c)] for c in A.children(node)]
    match node:
        case A.Const() | A.Atom() | A.Compare():
            lo, hi = rho_bounds(node, ranges)
            reads = any(A.names(node))  # a leaf over constants is its bounds, exactly
            values = robustness_signal(node, known) if reads else None
            low, high = np.full(length, lo), np.full(length, hi)
            if values is not None:
                low[:n] = high[:n] = values
            return low, high
        case A.Not():
            return -kids[0][1], -kids[0][0]
        case A.And() | A.Or():
            pick = np.minimum if isinstance(node, A.And) else np.maximum
            return pick(kids[0][0], kids[1][0]), pick(kids[0][1], kids[1][1])
        case A.Implies():
            (a, b), (c, d) = kids
            return np.maximum(-b, c), np.maximum(-a, d)
        case A.Iff():
            (a, b), (c, d) = kids
            low = np.maximum(np.minimum(a, c), np.minimum(-b, -d))
            return low, np.maximum(np.minimum(b, d), np.minimum(-a, -c))
        case A.Eventually(interval=i) | A.Always(interval=i):
            reduce = np.max if isinstance(node, A.Eventually) else np.min
            return tuple(_window(x, i.start, i.end, reduce) for x in kids[0])  # type: ignore[return-value]
        case A.Until(interval=i):
            (a, b), (c, d) = kids
            return _until(a, c, i.start, i.end), _until(b, d, i.start, i.end)
        case A.Once() | A.Historically() | A.Since():
            return _past(node, kids)
    raise TypeError(f"the eager monitor does not support {type(node).__name__}")


def _past(node: A.Once | A.Historically | A.Since, kids: list[tuple[Array, Array]]) -> Bounds2:
    """O, H, S over intervals: monotone in their operands, so the lows give the low."""
    i = node.interval
    if isinstance(node, A.Since):
        (a, b), (c, d) = kids
        if i is None:
            return K.since_all(a, c), K.since_all(b, d)
        return K.since(a, c, i.start, i.end), K.since(b, d, i.start, i.end)
    low, high = kids[0]
    if i is None:
        run = K.once_all if isinstance(node, A.Once) else K.historically_all
        return run(low), run(high)
    window = K.once_window if isinstance(node, A.Once) else K.historically_window
    return window(low, i.start, i.end), window(high, i.start, i.end)


def _window(x: Array, a: int, b: int, reduce: object) -> Array:
    """max / min of x over [s + a, s + b) at every s (the end held: those values are unused),
    in O(len(x)) whatever b - a (stlc.semantics.kernels)."""
    return (K.window_max if reduce is np.max else K.window_min)(x, a, b)


def _until(left: Array, right: Array, a: int, b: int) -> Array:
    """max over t' in [s + a, s + b) of min(right(t'), min of left on [s, t')), the end held:
    the kernels' strict until, in O(len(x) log(b - a))."""
    return K.until(left, right, a, b)
