"""Spatial robustness rho of every sub-formula at every sample, one vectorised pass each.

rho(h > 0) = h(s_t); rho(!phi) = -rho(phi); & is min, | is max; F/G are windowed max/min;
U is the paper's strict until (kernels.until). The past-time operators mirror them: O/H are
windowed max/min over [t - b + 1, t - a] (the whole past [0, t] when unbounded), S mirrors U.
Shared sub-formulas are evaluated once.

Padding: the signals hold their first sample before the trace and their last after it. A
formula without past-time operators needs nothing more (the kernels hold the last entry of
every robustness signal, which is exact). A formula with them is evaluated on the trace
extended by hrz - 1 held first samples in front and `settle` held last samples behind
(stlc.syntax.horizon), so that every sub-formula is constant beyond both ends and the kernels'
paddings are exact; fewer are enough where the root at t reads less, no sample before
t - past depth nor after t + hrz - 1 (and a value nothing reads need not be exact). The
extension is cut off again, and its size is checked against the memory budget first.

Boolean satisfaction runs the same recursion over values in {-1, +1}: a comparison is +1 where it
holds (so `x >= 1` holds at x = 1), a bare atom where its value is > 0; negation, min and max are
then exactly not, and, or. Soundness: rho > 0 implies satisfied, rho < 0 implies violated; at
rho = 0 the Boolean semantics decides (the paper's eq. 3, "sat iff rho > 0", says violated).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array
from stlc.limits import check_memory
from stlc.semantics import kernels as K
from stlc.semantics.undefined import undefined_error
from stlc.syntax import ast as A
from stlc.syntax.horizon import has_past, hrz, past_depth, settle
from stlc.syntax.printer import short_text
from stlc.syntax.structure import postorder


def rho_signal(
    formula: A.Formula, columns: Mapping[str, Array], shape: tuple[int, ...] | None = None
) -> Array:
    """rho of `formula` at every sample of `columns` (time on the last axis, hold padding).
    `shape` is needed only when `columns` is empty (a formula over constants)."""
    return evaluate(formula, columns, False, shape)


def sat_signal(
    formula: A.Formula, columns: Mapping[str, Array], shape: tuple[int, ...] | None = None
) -> NDArray[np.bool_]:
    """Boolean satisfaction of `formula` at every sample (time on the last axis, hold padding)."""
    return evaluate(formula, columns, True, shape) > 0


#: Long traces are evaluated in blocks of this many samples (times the batch size), which
#: overlap by hrz - 1 samples: rho at t reads only [t, t + hrz - 1], so every block's first
#: CHUNK outputs are exact, every temporary stays cache-sized, and memory use is bounded.
#: Many short traces are evaluated in groups of about CHUNK samples for the same reason.
CHUNK = 1 << 16


def evaluate(
    formula: A.Formula, columns: Mapping[str, Array], boolean: bool, shape: tuple[int, ...] | None
) -> Array:
    """rho of `formula` at every sample, or with `boolean` its truth as +-1."""
    if shape is None:
        shape = next(iter(columns.values())).shape
    if has_past(formula):
        return _evaluate_extended(formula, columns, boolean, shape)
    return _evaluate(formula, columns, boolean, shape)


def _evaluate_extended(
    formula: A.Formula, columns: Mapping[str, Array], boolean: bool, shape: tuple[int, ...]
) -> Array:
    """A formula with past-time operators: evaluated on the trace extended at both ends by held
    samples (the module docstring), then cut back to its samples."""
    # The root at t in [0, n) reads no sample outside [t - past depth, t + hrz - 1], so more
    # held samples than the past depth in front and hrz - 1 behind change nothing (and a bound
    # of 10^9 must not make 10^9 of them).
    ahead, depth, n = hrz(formula) - 1, past_depth(formula), shape[-1]
    front = ahead if depth is None else min(ahead, depth)
    back = min(settle(formula), ahead)
    check_memory(
        f"evaluating '{short_text(formula)}' on the trace extended by {front + back} held samples",
        _extended_bytes(formula, len(columns), shape, front + n + back, ahead + (depth or 0)),
        "use smaller time bounds",
    )
    extended = {}
    for name, x in columns.items():
        x = np.broadcast_to(x, shape)
        head = np.repeat(x[..., :1], front, axis=-1)
        tail = np.repeat(x[..., -1:], back, axis=-1)
        extended[name] = np.concatenate([head, x, tail], axis=-1)
    wide = (*shape[:-1], front + n + back)
    return _evaluate(formula, extended, boolean, wide, front)[..., front : front + n]


def _extended_bytes(
    formula: A.Formula, n_columns: int, shape: tuple[int, ...], length: int, reach: int
) -> float:
    """What `_evaluate_extended` holds at once: the extended columns, and every sub-formula's
    values on one block of `_evaluate` (of about CHUNK samples, more for a wide `reach`, or
    the whole trace under an unbounded past operator)."""
    rows = int(np.prod(shape[:-1]))
    block = length if past_depth(formula) is None else min(length, CHUNK + 5 * reach)
    at_once = min(rows, 2 * max(1, CHUNK // max(length, 1))) * block
    return 8.0 * (n_columns * rows * length + len(postorder(formula)) * at_once)


def _evaluate(
    formula: A.Formula,
    columns: Mapping[str, Array],
    boolean: bool,
    shape: tuple[int, ...],
    origin: int = 0,
) -> Array:
    """`evaluate` on traces whose sample `origin` is the first of the user's (for messages)."""
    n, batch = shape[-1], int(np.prod(shape[:-1]))
    rows = max(1, CHUNK // max(n, 1))
    if batch <= 2 * rows:
        return _evaluate_rows(formula, columns, boolean, shape, origin)
    flat = {k: np.broadcast_to(v, shape).reshape(batch, n) for k, v in columns.items()}
    out = np.empty((batch, n))
    for r in range(0, batch, rows):
        piece = {k: v[r : r + rows] for k, v in flat.items()}
        part = (min(rows, batch - r), n)
        out[r : r + rows] = _evaluate_rows(formula, piece, boolean, part, origin)
    return out.reshape(shape)


def _evaluate_rows(
    formula: A.Formula,
    columns: Mapping[str, Array],
    boolean: bool,
    shape: tuple[int, ...],
    origin: int,
) -> Array:
    """Blocks of time overlap by hrz - 1 samples after them and by the past depth before."""
    n, batch = shape[-1], int(np.prod(shape[:-1]))
    overlap, depth = hrz(formula) - 1, past_depth(formula)
    step = max(CHUNK // max(batch, 1), 4 * (overlap + (depth or 0)), 1)
    if n <= step + overlap or depth is None:  # the whole past: one block
        return _evaluate_block(formula, columns, boolean, shape, -origin)
    out = np.empty(shape)
    for start in range(0, n, step):
        before = min(depth, start)
        piece = {k: v[..., start - before : start + step + overlap] for k, v in columns.items()}
        m = min(step + overlap, n - start) + before
        value = _evaluate_block(formula, piece, boolean, (*shape[:-1], m), start - before - origin)
        out[..., start : start + step] = value[..., before : before + step]
    return out


def _evaluate_block(
    formula: A.Formula,
    columns: Mapping[str, Array],
    boolean: bool,
    shape: tuple[int, ...],
    offset: int,
) -> Array:
    memo: dict[A.Formula, Array] = {}

    def ev(node: A.Formula) -> Array:
        if node in memo:
            return memo[node]
        value = _node(node, ev, columns, shape, boolean, offset)
        memo[node] = value
        return value

    return ev(formula)


def _node(
    node: A.Formula,
    e: Callable[[A.Formula], Array],
    columns: Mapping[str, Array],
    shape: tuple[int, ...],
    boolean: bool,
    offset: int,
) -> Array:
    match node:
        case A.Const(value=v):
            return np.full(shape, np.inf if v else -np.inf)
        case A.Atom(name=n):
            return K.atom(columns[n], boolean)
        case A.Compare():
            return _compare(node, columns, shape, boolean, offset)
        case A.Not(arg=a):
            return -e(a)
        case A.And() | A.Or():  # a chain, folded left to right without recursing down it
            fold = np.minimum if isinstance(node, A.And) else np.maximum
            first, *rest = A.operands(node)
            out = e(first)
            for operand in rest:
                out = fold(out, e(operand))
            return out
        case A.Implies(left=l, right=r):
            return np.maximum(-e(l), e(r))
        case A.Iff(left=l, right=r):
            return K.iff(e(l), e(r))
        case A.Eventually(interval=i, arg=a):
            return K.window_max(e(a), i.start, i.end)
        case A.Always(interval=i, arg=a):
            return K.window_min(e(a), i.start, i.end)
        case A.Until(interval=i, left=l, right=r):
            return K.until(e(l), e(r), i.start, i.end)
        case A.Once(interval=None, arg=a):
            return K.once_all(e(a))
        case A.Once(interval=A.Interval() as i, arg=a):
            return K.once_window(e(a), i.start, i.end)
        case A.Historically(interval=None, arg=a):
            return K.historically_all(e(a))
        case A.Historically(interval=A.Interval() as i, arg=a):
            return K.historically_window(e(a), i.start, i.end)
        case A.Since(interval=None, left=l, right=r):
            return K.since_all(e(l), e(r))
        case A.Since(interval=A.Interval() as i, left=l, right=r):
            return K.since(e(l), e(r), i.start, i.end)
    raise TypeError(f"not a formula: {node!r}")


def _compare(
    node: A.Compare,
    columns: Mapping[str, Array],
    shape: tuple[int, ...],
    boolean: bool,
    offset: int,
) -> Array:
    values = [expr_value(t, columns, shape) for t in node.terms]
    out = K.compare(values, node.ops, boolean, shape)
    bad = np.isnan(out)
    if bad.any():
        index = np.unravel_index(int(np.argmax(bad)), out.shape)
        sample = {k: float(np.broadcast_to(v, shape)[index]) for k, v in columns.items()}
        raise undefined_error(node, sample, offset + int(index[-1]))
    return out


def expr_value(node: A.Expr, columns: Mapping[str, Array], shape: tuple[int, ...]) -> Array:
    """An arithmetic expression over the signals: an array of `shape`, or a scalar where it
    is a constant (it broadcasts; `compare` returns the full shape)."""
    match node:
        case A.Num(value=v):
            return np.float64(v)  # type: ignore[return-value]
        case A.Var(name=n):
            return columns[n]
        case A.Neg(arg=a):
            return -expr_value(a, columns, shape)
        case A.BinOp(op=op, left=l, right=r):
            x, y = expr_value(l, columns, shape), expr_value(r, columns, shape)
            with np.errstate(all="ignore"):
                if op == "+":
                    return x + y
                if op == "-":
                    return x - y
                if op == "*":
                    return x * y
                return x / y
        case A.Call(func=func, args=args):
            values = [expr_value(a, columns, shape) for a in args]
            if func == "abs":
                return np.abs(values[0])
            return (np.minimum if func == "min" else np.maximum)(values[0], values[1])
    raise TypeError(f"not an expression: {node!r}")
