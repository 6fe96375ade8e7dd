"""One operator's step over values: what the window machine (stlc.mdp.machine) computes for
F/G (a monotone staircase), O/H, U and S at each new sample, and the Boolean operators at one
instant, each exactly as the offline semantics computes it (min, max and negation only, ties
as np.minimum and np.maximum break them)."""

from __future__ import annotations

import numpy as np


def combine(kind: str, x: list[float]) -> float:
    """A Boolean operator over values at one instant, as the offline semantics computes it
    (np.minimum / np.maximum, ties to the second operand)."""
    if kind == "not":
        return -x[0]
    if kind == "and":
        out = x[0]
        for v in x[1:]:
            out = v if v <= out else out
        return out
    if kind == "or":
        out = x[0]
        for v in x[1:]:
            out = v if v >= out else out
        return out
    if kind == "implies":
        left, right = -x[0], x[1]
        return right if right >= left else left
    left, right = x[0], x[1]  # iff: max(min(a, b), min(-a, -b))
    both = right if right <= left else left
    neither = -right if -right <= -left else -left
    return neither if neither >= both else both


def staircase(
    stair: tuple[float, ...], value: float, width: int, maximum: bool
) -> tuple[tuple[float, ...], float]:
    """Lemire's monotone deque as a value: (age, value) pairs, oldest first, of the entries of
    the last `width` values that can still be a window's max (min); returns it after `value`
    arrives, and the max (min) of the last `width` values."""
    kept: list[float] = []
    for i in range(0, len(stair), 2):
        age = stair[i] + 1.0
        if age < width:
            kept += [age, stair[i + 1]]
    while kept and ((kept[-1] <= value) if maximum else (kept[-1] >= value)):
        del kept[-2:]
    kept += [0.0, value]
    return tuple(kept), kept[1]


def past(
    part: tuple[float, ...], value: float, kind: str, a: int, b: int
) -> tuple[tuple[float, ...], float]:
    """O / H: the max (min) of the argument over [t - b + 1, t - a], or over all of the past
    (b = 0, a running max or min); a staircase when a = 0, else the last b values."""
    maximum = kind == "O"
    if not b:
        old = part[0]
        out = (value if value >= old else old) if maximum else (value if value <= old else old)
        return (out,), out
    if not a:
        return staircase(part, value, b, maximum)
    last = (*part[1:], value)
    pick = last[: b - a]
    return last, float(max(pick) if maximum else min(pick))


def since_value(pairs: tuple[float, ...], a: int, b: int) -> float:
    """l S[a,b) r at the newest of b aligned (l, r) pairs: max over t' with t - t' in [a, b)
    of min(r(t'), min of l over (t', t]), as stlc.semantics.kernels.since computes it."""
    best = -np.inf
    low = np.inf
    for j in range(b):  # t' = t - j, newest first
        left, right = pairs[2 * (b - 1 - j)], pairs[2 * (b - 1 - j) + 1]
        if j >= a:
            cand = right if right <= low else low
            best = cand if cand >= best else best
        low = left if left <= low else low
    return float(best)


def until_value(pairs: tuple[float, ...], a: int, b: int) -> float:
    """l U[a,b) r at the oldest of b aligned (l, r) pairs: max over t' in [a, b) of
    min(r(t'), min of l over [0, t')), as stlc.semantics.kernels.until computes it."""
    best = -np.inf
    low = np.inf
    for i in range(b):
        left, right = pairs[2 * i], pairs[2 * i + 1]
        if i >= a:
            cand = right if right <= low else low
            best = cand if cand >= best else best
        low = left if left <= low else low
    return float(best)
