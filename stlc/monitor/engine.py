"""The online monitor's engine: the compiled (numba) steps over a `program.Program`.

This module owns the machine and the incremental algorithms: the layout constants below, and
what a step does; `program` compiles formulas into that layout. Samples are processed in blocks
of up to BLOCK steps, node after node (leaves first, parents after children), each node reading
its children's values from their ring buffers:

- comparisons and atoms are evaluated on each new sample (reverse-Polish code, IEEE arithmetic
  exactly as numpy's: no fast-math, division by zero gives inf or NaN);
- not, and, or, implies, iff combine their children's values at one time (ties as np.maximum
  and np.minimum break them);
- F[a,b) / G[a,b) are a sliding max / min over the last b - a values of the child: Lemire's
  monotonic deque, amortised O(1) per sample, at most b - a entries;
- `l U[a,b) r` keeps, for each of the b start times t still open, acc(t) = the best
  min(r(t'), min of l on [t, t')) so far and the running min of l since t: O(b) per sample;
- theta- is the current run of chi at the root (its start and sign); rho_delta is a sliding
  min (the same deque) over the root's last delta + 1 values of rho.

A block first evaluates every leaf on its samples and runs the other nodes only up to the first
sample that is not finite or makes a comparison NaN, so the state is always that of the samples
accepted so far.
"""

import numpy as np
from numba import njit
from numpy.typing import NDArray

# The machine (`program` compiles formulas for it). Node kinds; leaves come first in a program.
CONST, ATOM, COMPARE, NOT, AND, OR, IMPLIES, IFF, EVENTUALLY, ALWAYS, UNTIL = range(11)
# instructions of a comparison leaf, (opcode, argument) pairs in reverse Polish notation
PUSH_VAR, PUSH_NUM, NEG, ADD, SUB, MUL, DIV, CMP = range(8)

# header of the integer array
H_STEP, H_NODES, H_LEAVES, H_ROOT, H_PRE, H_DELTA, H_RUN, H_CHI = range(8)
H_DQ, H_DQ_MASK, H_DQ_VALS, H_NSIG, H_STACK = range(8, 13)
H_ERROR, H_ERROR_ROW, H_ERROR_ARG = range(13, 16)  # what the last run stopped at, if anything
HEADER = 16
# fields of a node: kind, children, interval [a, b), first step it runs (its input lag), lag,
# ring buffer (float offset, capacity - 1), state (float offset, int offset, capacity - 1),
# comparison code (int offset, instruction count), and an argument (signal column, or +-1)
F_OP, F_LEFT, F_RIGHT, F_A, F_B, F_START, F_LAG, F_RING, F_MASK = range(9)
F_FST, F_IST, F_SMASK, F_CODE, F_LEN, F_ARG = range(9, 15)
NF = 16
#: The engine runs blocks of up to BLOCK steps node after node (each node's loop over the
#: block is tight); every ring buffer holds BLOCK values more than its parents look back.
BLOCK = 32


Ints = NDArray[np.int64]
Floats = NDArray[np.float64]
#: error codes returned by `run`
OK, NOT_FINITE, UNDEFINED = 0, 1, 2


@njit(cache=True, inline="always")
def _maximum(x: float, y: float) -> float:
    """np.maximum of two numbers that are not NaN: y on ties, as numpy (so the same zero)."""
    return x if x > y else y


@njit(cache=True, inline="always")
def _minimum(x: float, y: float) -> float:
    return x if x < y else y


@njit(cache=True, inline="always")
def _ring(ints: Ints, node: int) -> tuple[int, int]:
    """Where a node's values live: (float offset of its ring buffer, capacity - 1)."""
    b = HEADER + node * NF
    return ints[b + F_RING], ints[b + F_MASK]


@njit(cache=True, inline="always")
def _slot(ring: tuple[int, int], t: int, lane: int) -> int:
    """The index in `floats` of a node's value at step-time t."""
    return ring[0] + 2 * (t & ring[1]) + lane


@njit(cache=True, inline="always")
def _deque(
    ints: Ints,
    floats: Floats,
    where: tuple[int, int, int],
    head: int,
    count: int,
    value: float,
    t: int,
    first: int,
    is_max: bool,
) -> tuple[float, int, int]:
    """Lemire's monotonic deque in a ring (`where` = float offset of the values, int offset of
    the times, capacity - 1): drop entries older than `first`, then those `value` dominates,
    append (value, t). Returns the front, the max (or min) over [first, t], and head, count."""
    vals, times, mask = where
    while count > 0 and ints[times + head] < first:
        head = (head + 1) & mask
        count -= 1
    while count > 0:
        back = floats[vals + ((head + count - 1) & mask)]
        if (back <= value) if is_max else (back >= value):
            count -= 1
        else:
            break
    slot = (head + count) & mask
    floats[vals + slot] = value
    ints[times + slot] = t
    return floats[vals + head], head, count + 1


@njit(cache=True, inline="always")
def _margin(lhs: float, rhs: float, kind: int) -> tuple[float, float]:
    """(rho, Boolean value) of one comparison lhs > rhs (kind 0), >=, <, <= (kind 3)."""
    margin = lhs - rhs if kind <= 1 else rhs - lhs
    if kind == 0:
        holds = lhs > rhs
    elif kind == 1:
        holds = lhs >= rhs
    elif kind == 2:
        holds = lhs < rhs
    else:
        holds = lhs <= rhs
    return margin, 1.0 if holds else -1.0


@njit(cache=True, error_model="numpy", inline="always")
def _compare(
    ints: Ints, floats: Floats, start: int, length: int, row: Floats, stack: Floats
) -> tuple[float, float]:
    """(rho, Boolean value) of a comparison chain on one sample; NaN where undefined."""
    sp, rho, sat = 0, np.inf, np.inf
    for p in range(start, start + 2 * length, 2):
        op, arg = ints[p], ints[p + 1]
        if op == PUSH_VAR:
            stack[sp] = row[arg]
            sp += 1
        elif op == PUSH_NUM:
            stack[sp] = floats[arg]
            sp += 1
        elif op == NEG:
            stack[sp - 1] = -stack[sp - 1]
        elif op == CMP:
            margin, holds = _margin(stack[sp - 2], stack[sp - 1], arg)
            if np.isnan(margin):
                return np.nan, np.nan
            rho, sat = _minimum(rho, margin), _minimum(sat, holds)
            stack[sp - 2] = stack[sp - 1]
            sp -= 1
        else:
            x, y = stack[sp - 2], stack[sp - 1]
            sp -= 1
            if op == ADD:
                stack[sp - 1] = x + y
            elif op == SUB:
                stack[sp - 1] = x - y
            elif op == MUL:
                stack[sp - 1] = x * y
            else:
                stack[sp - 1] = x / y
    return rho, sat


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
    simple = op == COMPARE and length == 3 and ints[code] == PUSH_VAR and ints[code + 2] == PUSH_NUM
    ring = _ring(ints, i)
    for s in range(size):
        if simple:  # x op c, the common case, without the interpreter
            rho, sat = _margin(rows[r0 + s, ints[code + 1]], floats[ints[code + 3]], ints[code + 5])
        elif op == COMPARE:
            rho, sat = _compare(ints, floats, code, length, rows[r0 + s], stack)
        elif op == ATOM:
            rho = rows[r0 + s, arg]
            sat = 1.0 if rho > 0 else -1.0
        else:
            rho = sat = np.inf * arg
        if np.isnan(rho):
            return s
        floats[_slot(ring, e0 + s, 0)] = rho
        floats[_slot(ring, e0 + s, 1)] = sat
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
    for lane in range(2):
        for t in range(max(e0 - lag, 0), e0 + size - lag):
            x = floats[_slot(left, t, lane)]
            if op == NOT:
                v = -x
            else:
                y = floats[_slot(right, t, lane)]
                if op == AND:
                    v = _minimum(x, y)
                elif op == OR:
                    v = _maximum(x, y)
                elif op == IMPLIES:
                    v = _maximum(-x, y)
                else:
                    v = _maximum(_minimum(x, y), _minimum(-x, -y))
            floats[_slot(own, t, lane)] = v


@njit(cache=True, inline="always")
def _window(ints: Ints, floats: Floats, i: int, e0: int, size: int) -> None:
    """F[a,b) / G[a,b): for each new child value at k, the value at t = k - b + 1 is the
    max / min of the child on [k - (b - a) + 1, k]."""
    b = HEADER + i * NF
    start, hi, mask = ints[b + F_START], ints[b + F_B], ints[b + F_SMASK]
    w, is_max = hi - ints[b + F_A], ints[b + F_OP] == EVENTUALLY
    own, child = _ring(ints, i), _ring(ints, ints[b + F_LEFT])
    for lane in range(2):
        hd = ints[b + F_IST] + 2 * lane
        where = (ints[b + F_FST] + lane * (mask + 1), ints[b + F_IST] + 4 + lane * (mask + 1), mask)
        head, count = ints[hd], ints[hd + 1]
        for k in range(max(e0 - start, 0), e0 + size - start):
            value = floats[_slot(child, k, lane)]
            front, head, count = _deque(
                ints, floats, where, head, count, value, k, k - w + 1, is_max
            )
            if k >= hi - 1:
                floats[_slot(own, k - hi + 1, lane)] = front
        ints[hd], ints[hd + 1] = head, count


@njit(cache=True, inline="always")
def _until(ints: Ints, floats: Floats, i: int, e0: int, size: int) -> None:
    """l U[a,b): with both children known up to k, every start t in (k - b, k] takes
    min(r(k), min of l on [t, k)) into acc(t) if k - t >= a, then takes l(k) into its min."""
    b = HEADER + i * NF
    start, lo, hi, mask = ints[b + F_START], ints[b + F_A], ints[b + F_B], ints[b + F_SMASK]
    own, left, right = _ring(ints, i), _ring(ints, ints[b + F_LEFT]), _ring(ints, ints[b + F_RIGHT])
    for lane in range(2):
        acc = ints[b + F_FST] + lane * 2 * (mask + 1)
        low = acc + mask + 1
        for k in range(max(e0 - start, 0), e0 + size - start):
            lv, rv = floats[_slot(left, k, lane)], floats[_slot(right, k, lane)]
            floats[acc + (k & mask)] = -np.inf
            floats[low + (k & mask)] = np.inf
            oldest = max(0, k - hi + 1)
            for t in range(oldest, k - lo + 1):
                s = t & mask
                floats[acc + s] = _maximum(floats[acc + s], _minimum(rv, floats[low + s]))
            for t in range(oldest, k + 1):
                s = t & mask
                floats[low + s] = _minimum(floats[low + s], lv)
            if k >= hi - 1:
                floats[_slot(own, k - hi + 1, lane)] = floats[acc + ((k - hi + 1) & mask)]


@njit(cache=True, inline="always")
def _root(ints: Ints, floats: Floats, e0: int, size: int, out: Floats, count: int) -> int:
    """Take the root's new values into theta- and rho_delta; write the verdicts for t >= 0."""
    root, pre, delta = ints[H_ROOT], ints[H_PRE], ints[H_DELTA]
    lag, ring = ints[HEADER + root * NF + F_LAG], _ring(ints, root)
    hd = ints[H_DQ]
    where = (ints[H_DQ_VALS], hd + 2, ints[H_DQ_MASK])
    head, queued = ints[hd], ints[hd + 1]
    run_start, last = ints[H_RUN], ints[H_CHI]
    for t in range(max(e0 - lag, 0), e0 + size - lag):
        rho = floats[_slot(ring, t, 0)]
        chi = 1 if floats[_slot(ring, t, 1)] > 0 else -1
        if t == 0 or chi != last:
            run_start, last = t, chi
        # a run that starts at step 0 reaches time 1 - hrz, before which chi is constant
        theta = (np.inf if run_start == 0 else float(t - run_start)) * chi + 0.0
        delayed = np.nan
        if delta >= 0:
            delayed, head, queued = _deque(
                ints, floats, where, head, queued, rho, t, t - delta, False
            )
        if t >= pre:
            out[count, 0], out[count, 1] = rho, 1.0 if chi > 0 else 0.0
            out[count, 2], out[count, 3] = theta, delayed
            count += 1
    ints[hd], ints[hd + 1], ints[H_RUN], ints[H_CHI] = head, queued, run_start, last
    return count


@njit(cache=True, error_model="numpy")
def run(ints: Ints, floats: Floats, rows: Floats, out: Floats) -> int:
    """Feed `rows` (samples x signals), one step each, in blocks of BLOCK steps; write the
    verdicts that become final into `out` (rho, satisfied, theta-, rho_delta) and return how
    many. If a row is rejected, stop before it, record (error code, the row, the signal or
    leaf) in the header and return -1 - how many."""
    stack = floats[ints[H_STACK] :]
    good, signal = _first_bad_input(ints, rows)
    ints[H_ERROR], ints[H_ERROR_ROW], ints[H_ERROR_ARG] = OK, good, 0
    if good < rows.shape[0]:
        ints[H_ERROR], ints[H_ERROR_ARG] = NOT_FINITE, signal
    count, r0 = 0, 0
    while r0 < good:
        e0, size = ints[H_STEP], min(BLOCK, good - r0)
        defined, leaf = _leaves(ints, floats, rows, r0, e0, size, stack)
        for i in range(ints[H_LEAVES], ints[H_NODES]):
            op = ints[HEADER + i * NF + F_OP]
            if op in (EVENTUALLY, ALWAYS):
                _window(ints, floats, i, e0, defined)
            elif op == UNTIL:
                _until(ints, floats, i, e0, defined)
            else:
                _boolean(ints, floats, i, e0, defined)
        count = _root(ints, floats, e0, defined, out, count)
        ints[H_STEP] = e0 + defined
        r0 += defined
        if defined < size:
            ints[H_ERROR], ints[H_ERROR_ROW], ints[H_ERROR_ARG] = UNDEFINED, r0, leaf
            break
    return count if ints[H_ERROR] == OK else -1 - count
