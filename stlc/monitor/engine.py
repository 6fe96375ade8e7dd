"""The online monitor's engine: the compiled (numba) steps over a `program.Program`.

This module owns the machine and the incremental algorithms: the layout constants below, and
what a step does; `program` compiles formulas into that layout. Samples are processed in blocks
of up to BLOCK steps, node after node (leaves first, parents after children), each node reading
its children's values from their ring buffers.

One number per node and time carries both semantics. rho and the Boolean value agree in sign
wherever rho is not zero (rho > 0 implies satisfied, rho < 0 violated), so the pair is the one
float rho, with a zero rho signed by the Boolean value: +0.0 where it holds, -0.0 where not.
Under the total order of float64 that puts -0.0 below +0.0, min and max of these numbers are
the pairs of min and max of both semantics, and negation is both negations; this is how every
operator below compares (`_tmax`, `_tmin`, `_pops`). The verdict's rho is the number with its
zero made +0.0 (offline, the sign of a zero rho depends on the evaluation order anyway).

- comparisons and atoms are evaluated on each new sample (reverse-Polish code, IEEE arithmetic
  exactly as numpy's: no fast-math, division by zero gives inf or NaN);
- not, and, or, implies, iff combine their children's values at one time;
- F[a,b) / G[a,b) are a sliding max / min over the last b - a values of the child: Lemire's
  monotonic deque, amortised O(1) per sample, at most b - a entries;
- `l U[0,w) r` (`program` rewrites U[a,b) as G[0,a) l & F[a,a+1) (l U[0,b-a) r)) by blocks of
  w steps: when a block closes, one backward pass gives, for each u in it, the until V(u)
  inside the block and the min Lb(u) of l from u to the block's end; the next block keeps, as
  samples arrive, the forward until W of its own prefix; the value at u is then
  max(V(u), min(Lb(u), W)) once the window [u, u + w) is complete. O(1) amortised per sample,
  2 w numbers (Donze, Ferrere and Maler's decomposition of a window into two blocks);
- theta- is the current run of chi at the root (its start and sign); rho_delta is a sliding
  min (the same deque) over the root's last delta + 1 values.

A block first evaluates every leaf on its samples and runs the other nodes only up to the first
sample that is not finite or makes a comparison NaN, so the state is always that of the samples
accepted so far.
"""

import numpy as np
from numba import carray, njit, types
from numba.extending import intrinsic
from numpy.typing import NDArray

from stlc.kernel_cache import drop_stale_caches
from stlc.monitor.past import past_all, past_window, since
from stlc.monitor.scalar import (
    ABS,
    ADD,
    CMP,
    DIV,
    MAX,
    MIN,
    MUL,
    NEG,
    PUSH_NUM,
    PUSH_VAR,
    SUB,
    _compare,
    _deque,
    _holds,
    _margin,
    _tmax,
    _tmin,
)

__all__ = ["ABS", "ADD", "CMP", "DIV", "MAX", "MIN", "MUL", "NEG", "PUSH_NUM", "PUSH_VAR", "SUB"]
__all__ += ["one", "run"]

# The machine (`program` compiles formulas for it). Node kinds; leaves come first in a program.
CONST, ATOM, COMPARE, NOT, AND, OR, IMPLIES, IFF, EVENTUALLY, ALWAYS, UNTIL = range(11)
ONCE, HISTORICALLY, ONCE_ALL, HISTORICALLY_ALL, SINCE_ALL, SINCE = range(11, 17)  # `past`

# header of the integer array
H_STEP, H_NODES, H_LEAVES, H_ROOT, H_PRE, H_DELTA, H_RUN, H_CHI = range(8)
H_DQ, H_DQ_MASK, H_DQ_VALS, H_NSIG, H_STACK = range(8, 13)
H_ERROR, H_ERROR_ROW, H_ERROR_ARG = range(13, 16)  # what the last run stopped at, if anything
H_SHOW, H_NSHOW = 16, 17  # the nodes whose values each verdict row also carries (int offset)
H_LAST = 18  # the last accepted sample (float offset): what finish() holds
H_AT, H_EMITTED, H_ROW = 19, 20, 21  # `one`: its output row; verdicts so far; its sample
# `one`'s arguments, which it finds from the address of the int array (`Monitor` writes them):
# the int array's length; the float array (address, length); the block the verdicts go to
# (address, rows, columns); whether a single push may take the short way (else `one` returns -3)
H_NINTS, H_FLOATS, H_NFLOATS, H_OUT, H_OUT_ROWS, H_WIDTH, H_FAST = range(22, 29)
HEADER = 29
# the layout of the state arrays; a Monitor pickled under another layout is refused on loading
LAYOUT = 2
# fields of a node: kind, children, interval [a, b), first step it runs (its input lag), lag,
# ring buffer (float offset, capacity - 1), state (float offset, int offset, capacity - 1),
# comparison code (int offset, instruction count), and an argument (signal column, or +-1)
F_OP, F_LEFT, F_RIGHT, F_A, F_B, F_START, F_LAG, F_RING, F_MASK = range(9)
F_FST, F_IST, F_SMASK, F_CODE, F_LEN, F_ARG = range(9, 15)
NF = 16
#: The engine runs blocks of up to BLOCK steps node after node (each node's loop over the
#: block is tight); every ring buffer holds BLOCK values more than its parents look back.
BLOCK = 32
#: the columns of a verdict row before the shown nodes: rho, satisfied, theta-, rho_delta
COLUMNS = 4


Ints = NDArray[np.int64]
Floats = NDArray[np.float64]
#: error codes returned by `run`
OK, NOT_FINITE, UNDEFINED = 0, 1, 2


@njit(cache=True, inline="always")
def _ring(ints: Ints, node: int) -> tuple[int, int]:
    """Where a node's values live: (float offset of its ring buffer, capacity - 1)."""
    b = HEADER + node * NF
    return ints[b + F_RING], ints[b + F_MASK]


@njit(cache=True, inline="always")
def _slot(ring: tuple[int, int], t: int) -> int:
    """The index in `floats` of a node's value at step-time t."""
    return ring[0] + (t & ring[1])


@njit(cache=True, inline="always")
def _first_bad_input(ints: Ints, rows: Floats) -> tuple[int, int]:
    """The first row with a sample that is not finite, and its signal (or len(rows), 0)."""
    for r in range(rows.shape[0]):
        for j in range(ints[H_NSIG]):
            if not np.isfinite(rows[r, j]):
                return r, j
    return rows.shape[0], 0


@njit(cache=True, error_model="numpy", inline="always")
def _leaf(
    ints: Ints, floats: Floats, i: int, rows: Floats, r0: int, e0: int, size: int, stack: Floats
) -> int:
    """Evaluate leaf i on rows r0.. (steps e0..); return how many rows it is defined on."""
    b = HEADER + i * NF
    op, arg, code, length = ints[b + F_OP], ints[b + F_ARG], ints[b + F_CODE], ints[b + F_LEN]
    ring = _ring(ints, i)
    if op == COMPARE and length == 3 and ints[code] == PUSH_VAR and ints[code + 2] == PUSH_NUM:
        column, c, kind = ints[code + 1], floats[ints[code + 3]], ints[code + 5]
        for s in range(size):  # x op c, the common case, without the interpreter
            value = _margin(rows[r0 + s, column], c, kind)
            if not np.isfinite(value):  # |x - c| beyond float64's range
                return s
            floats[_slot(ring, e0 + s)] = value
        return size
    for s in range(size):
        if op == COMPARE:
            value = _compare(ints, floats, code, length, rows[r0 + s], stack)
            if np.isnan(value):
                return s
        elif op == ATOM:
            value = rows[r0 + s, arg]
            if value == 0.0:
                value = -0.0
        else:
            value = np.inf * arg
        floats[_slot(ring, e0 + s)] = value
    return size


@njit(cache=True, inline="always")
def _leaves(
    ints: Ints, floats: Floats, rows: Floats, r0: int, e0: int, size: int, stack: Floats
) -> tuple[int, int]:
    """Evaluate every leaf on a block: (rows defined everywhere, the leaf NaN on the next)."""
    bad = 0
    for i in range(ints[H_LEAVES]):
        defined = _leaf(ints, floats, i, rows, r0, e0, size, stack)
        if defined < size:
            size, bad = defined, i
    return size, bad


@njit(cache=True, inline="always")
def _boolean(ints: Ints, floats: Floats, i: int, e0: int, size: int) -> None:
    b = HEADER + i * NF
    op, lag = ints[b + F_OP], ints[b + F_LAG]
    own, left, right = _ring(ints, i), _ring(ints, ints[b + F_LEFT]), _ring(ints, ints[b + F_RIGHT])
    for t in range(max(e0 - lag, 0), e0 + size - lag):
        x = floats[_slot(left, t)]
        if op == NOT:
            v = -x
        else:
            y = floats[_slot(right, t)]
            if op == AND:
                v = _tmin(x, y)
            elif op == OR:
                v = _tmax(x, y)
            elif op == IMPLIES:
                v = _tmax(-x, y)
            else:
                v = _tmax(_tmin(x, y), _tmin(-x, -y))
        floats[_slot(own, t)] = v


@njit(cache=True, inline="always")
def _window(ints: Ints, floats: Floats, i: int, e0: int, size: int) -> None:
    """F[a,b) / G[a,b): for each new child value at k, the value at t = k - b + 1 is the
    max / min of the child on [k - (b - a) + 1, k]."""
    b = HEADER + i * NF
    start, hi, mask = ints[b + F_START], ints[b + F_B], ints[b + F_SMASK]
    w, is_max = hi - ints[b + F_A], ints[b + F_OP] == EVENTUALLY
    own, child = _ring(ints, i), _ring(ints, ints[b + F_LEFT])
    hd = ints[b + F_IST]
    where = (ints[b + F_FST], hd + 2, mask)
    head, count = ints[hd], ints[hd + 1]
    for k in range(max(e0 - start, 0), e0 + size - start):
        value = floats[_slot(child, k)]
        front, head, count = _deque(ints, floats, where, head, count, value, k, k - w + 1, is_max)
        if k >= hi - 1:
            floats[_slot(own, k - hi + 1)] = front
    ints[hd], ints[hd + 1] = head, count


@njit(cache=True, inline="always")
def _until(ints: Ints, floats: Floats, i: int, e0: int, size: int) -> None:
    """l U[0,w): blocks of w steps (see the module docstring). State: l and r of the open
    block (overwritten by Lb and V when it closes), then W and the running min of l."""
    b = HEADER + i * NF
    start, w = ints[b + F_START], ints[b + F_B]
    own, left, right = _ring(ints, i), _ring(ints, ints[b + F_LEFT]), _ring(ints, ints[b + F_RIGHT])
    cl = ints[b + F_FST]
    cr = cl + w
    fw, lf = floats[cr + w], floats[cr + w + 1]
    for k in range(max(e0 - start, 0), e0 + size - start):
        pos = k % w
        if pos == 0:
            fw, lf = -np.inf, np.inf
        lv, rv = floats[_slot(left, k)], floats[_slot(right, k)]
        floats[cl + pos], floats[cr + pos] = lv, rv
        fw = _tmax(fw, _tmin(rv, lf))
        lf = _tmin(lf, lv)
        if pos == w - 1:  # the block closes: its value at its first step is W
            if k >= w - 1:
                floats[_slot(own, k - w + 1)] = fw
            v, low = -np.inf, np.inf
            for s in range(w - 1, -1, -1):
                lv = floats[cl + s]
                v = _tmax(floats[cr + s], _tmin(lv, v))
                low = _tmin(low, lv)
                floats[cl + s], floats[cr + s] = low, v
        elif k >= w - 1:  # u = k - w + 1 is at pos + 1 of the previous (closed) block
            value = _tmax(floats[cr + pos + 1], _tmin(floats[cl + pos + 1], fw))
            floats[_slot(own, k - w + 1)] = value
    floats[cr + w], floats[cr + w + 1] = fw, lf


@njit(cache=True, inline="always")
def _past(ints: Ints, floats: Floats, i: int, e0: int, size: int) -> None:
    """O, H, S, bounded or not (`stlc.monitor.past`): at the times of the block, the lag of
    their operands."""
    b = HEADER + i * NF
    op, start, a = ints[b + F_OP], ints[b + F_START], ints[b + F_A]
    own, left, right = _ring(ints, i), _ring(ints, ints[b + F_LEFT]), _ring(ints, ints[b + F_RIGHT])
    lo, hi = max(e0 - start, 0), e0 + size - start
    if op in (ONCE, HISTORICALLY):
        where = (ints[b + F_FST], ints[b + F_IST], ints[b + F_SMASK])
        past_window(ints, floats, own, left, lo, hi, a, ints[b + F_B] - a, where, op == ONCE)
    elif op == SINCE:
        since(floats, own, left, right, lo, hi, ints[b + F_B], ints[b + F_FST])
    else:
        past_all(floats, own, left, right, lo, hi, ints[b + F_FST], op - ONCE_ALL)


@njit(cache=True, inline="always")
def _root(ints: Ints, floats: Floats, e0: int, size: int, out: Floats, count: int) -> int:
    """Take the root's new values into theta- and rho_delta; write the verdicts for t >= 0
    (and the values of the shown nodes at t)."""
    root, pre, delta = ints[H_ROOT], ints[H_PRE], ints[H_DELTA]
    lag, ring = ints[HEADER + root * NF + F_LAG], _ring(ints, root)
    hd = ints[H_DQ]
    where = (ints[H_DQ_VALS], hd + 2, ints[H_DQ_MASK])
    head, queued = ints[hd], ints[hd + 1]
    run_start, last = ints[H_RUN], ints[H_CHI]
    show, n_show = ints[H_SHOW], ints[H_NSHOW]
    for t in range(max(e0 - lag, 0), e0 + size - lag):
        value = floats[_slot(ring, t)]
        chi = 1 if _holds(value) else -1
        if t == 0 or chi != last:
            run_start, last = t, chi
        # a run that starts at step 0 reaches time 1 - hrz, before which chi is constant
        theta = (np.inf if run_start == 0 else float(t - run_start)) * chi + 0.0
        delayed = np.nan
        if delta >= 0:
            delayed, head, queued = _deque(
                ints, floats, where, head, queued, value, t, t - delta, False
            )
        if t >= pre:
            out[count, 0], out[count, 1] = value + 0.0, 1.0 if chi > 0 else 0.0
            out[count, 2], out[count, 3] = theta, delayed + 0.0
            for j in range(n_show):
                out[count, COLUMNS + j] = floats[_slot(_ring(ints, ints[show + j]), t)] + 0.0
            count += 1
            ints[H_EMITTED] += 1
    ints[hd], ints[hd + 1], ints[H_RUN], ints[H_CHI] = head, queued, run_start, last
    return count


@intrinsic
def _floats_at(typingctx, address):  # type: ignore[no-untyped-def]
    """The float64 pointer at an address (an int64)."""
    sig = types.CPointer(types.float64)(types.int64)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

    return sig, codegen


@intrinsic
def _ints_at(typingctx, address):  # type: ignore[no-untyped-def]
    """The int64 pointer at an address (an int64)."""
    sig = types.CPointer(types.int64)(types.int64)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

    return sig, codegen


@njit(cache=True, error_model="numpy")
def one(address: int) -> int:
    """Feed the one sample at H_ROW of the state whose int array is at `address` (the header
    gives the rest: H_NINTS .. H_WIDTH); write its verdict, if one becomes final, into row
    H_AT of the block at H_OUT and return its t; -1 if none, -2 if the sample is rejected (as
    `run`), -3 if the state is not ready for a single step (H_FAST is 0: nothing done).

    One int argument instead of arrays: numba's wrapper turns each array argument into a
    reference-counted array (most of the cost of a call that steps once), while arrays over
    raw memory carry no count. The caller keeps the arrays alive and the addresses current."""
    ints = carray(_ints_at(address), (HEADER,))
    if not ints[H_FAST]:
        return -3
    ints = carray(_ints_at(address), (ints[H_NINTS],))
    start = ints[H_FLOATS]
    floats = carray(_floats_at(start), (ints[H_NFLOATS],))
    out = carray(_floats_at(ints[H_OUT]), (ints[H_OUT_ROWS], ints[H_WIDTH]))
    row = carray(_floats_at(start + 8 * ints[H_ROW]), (1, ints[H_NSIG]))
    at = ints[H_AT]
    count = run(ints, floats, row, out, at)
    if count == 1:
        ints[H_AT] = at + 1
        return ints[H_EMITTED] - 1
    return -1 if count == 0 else -2


@njit(cache=True, error_model="numpy")
def run(ints: Ints, floats: Floats, rows: Floats, out: Floats, at: int) -> int:
    """Feed `rows` (samples x signals), one step each, in blocks of BLOCK steps; write the
    verdicts that become final into `out` from row `at` on (rho, satisfied, theta-, rho_delta,
    then the shown nodes) and return how many. If a row is rejected, stop before it, record
    (error code, the row, the signal or leaf) in the header and return -1 - how many. The
    last accepted row is kept in the state (H_LAST)."""
    stack = floats[ints[H_STACK] :]
    good, signal = _first_bad_input(ints, rows)
    ints[H_ERROR], ints[H_ERROR_ROW], ints[H_ERROR_ARG] = OK, good, 0
    if good < rows.shape[0]:
        ints[H_ERROR], ints[H_ERROR_ARG] = NOT_FINITE, signal
    count, r0 = at, 0
    while r0 < good:
        e0, size = ints[H_STEP], min(BLOCK, good - r0)
        defined, leaf = _leaves(ints, floats, rows, r0, e0, size, stack)
        for i in range(ints[H_LEAVES], ints[H_NODES]):
            op = ints[HEADER + i * NF + F_OP]
            if op in (EVENTUALLY, ALWAYS):
                _window(ints, floats, i, e0, defined)
            elif op == UNTIL:
                _until(ints, floats, i, e0, defined)
            elif op >= ONCE:
                _past(ints, floats, i, e0, defined)
            else:
                _boolean(ints, floats, i, e0, defined)
        count = _root(ints, floats, e0, defined, out, count)
        ints[H_STEP] = e0 + defined
        r0 += defined
        if defined < size:
            ints[H_ERROR], ints[H_ERROR_ROW], ints[H_ERROR_ARG] = UNDEFINED, r0, leaf
            break
    if r0 > 0:
        last = ints[H_LAST]
        for j in range(ints[H_NSIG]):
            floats[last + j] = rows[r0 - 1, j]
    count -= at
    return count if ints[H_ERROR] == OK else -1 - count


def one_entry() -> object:
    """`one`'s compiled entry point, without numba's dispatch on argument types, loaded by one
    call on a state that is not ready (it returns at once). The caller passes exactly one
    Python int: the address of a monitor's int array, whose header is current."""
    idle = np.zeros(HEADER, dtype=np.int64)
    one(idle.ctypes.data)
    try:
        return one.overloads[one.signatures[0]].entry_point
    except (AttributeError, IndexError, KeyError):  # another numba: its dispatcher
        return one


drop_stale_caches(__name__)
