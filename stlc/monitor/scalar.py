"""The online engine's scalar primitives: the total order of its numbers, comparisons, and
the monotonic deque (`stlc.monitor.engine` runs them; its docstring says why one number with a
signed zero carries both semantics)."""

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

# instructions of a comparison leaf, (opcode, argument) pairs in reverse Polish notation
PUSH_VAR, PUSH_NUM, NEG, ADD, SUB, MUL, DIV, CMP = range(8)
ABS, MIN, MAX = range(8, 11)  # the functions abs(e), min(e1, e2), max(e1, e2)

Ints = NDArray[np.int64]
Floats = NDArray[np.float64]


@njit(cache=True, inline="always")
def _neg0(x: float) -> bool:
    """Whether x is -0.0 (or negative): the sign bit."""
    return math.copysign(1.0, x) < 0.0


@njit(cache=True, inline="always")
def _tmax(x: float, y: float) -> float:
    """max under the total order with -0.0 < +0.0."""
    if x > y:
        return x
    if y > x:
        return y
    return y if _neg0(x) else x


@njit(cache=True, inline="always")
def _tmin(x: float, y: float) -> float:
    if x < y:
        return x
    if y < x:
        return y
    return x if _neg0(x) else y


@njit(cache=True, inline="always")
def _holds(x: float) -> bool:
    """The Boolean value a number carries: > 0, or +0.0."""
    return x > 0.0 or (x == 0.0 and not _neg0(x))


@njit(cache=True, inline="always")
def _pops(back: float, value: float, is_max: bool) -> bool:
    """Whether a deque entry `back` is dominated by a newer `value` (ties: the newer wins)."""
    if is_max:
        return back < value or (back == value and (_neg0(back) or not _neg0(value)))
    return back > value or (back == value and (_neg0(value) or not _neg0(back)))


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
    while count > 0 and _pops(floats[vals + ((head + count - 1) & mask)], value, is_max):
        count -= 1
    slot = (head + count) & mask
    floats[vals + slot] = value
    ints[times + slot] = t
    return floats[vals + head], head, count + 1


@njit(cache=True, inline="always")
def _margin(lhs: float, rhs: float, kind: int) -> float:
    """One comparison lhs > rhs (kind 0), >=, <, <= (kind 3): its margin, a zero signed by
    whether it holds; NaN where undefined."""
    margin = lhs - rhs if kind <= 1 else rhs - lhs
    if margin == 0.0:
        if kind == 0:
            holds = lhs > rhs
        elif kind == 1:
            holds = lhs >= rhs
        elif kind == 2:
            holds = lhs < rhs
        else:
            holds = lhs <= rhs
        return 0.0 if holds else -0.0
    return margin


@njit(cache=True, error_model="numpy", inline="always")
def _compare(
    ints: Ints, floats: Floats, start: int, length: int, row: Floats, stack: Floats
) -> float:
    """A comparison chain on one sample (the min of its comparisons); NaN where undefined."""
    sp, value = 0, np.inf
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
        elif op == ABS:
            stack[sp - 1] = abs(stack[sp - 1])
        elif op == CMP:
            margin = _margin(stack[sp - 2], stack[sp - 1], arg)
            if not np.isfinite(margin):  # NaN, or arithmetic beyond float64 (undefined.py)
                return np.nan
            value = _tmin(value, margin)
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
            elif op == MIN:  # as numpy's minimum: NaN if either is, y where they are equal
                stack[sp - 1] = x if x < y or x != x else y
            elif op == MAX:
                stack[sp - 1] = x if x > y or x != x else y
            else:
                stack[sp - 1] = x / y
    return value
