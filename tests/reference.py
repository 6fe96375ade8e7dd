"""Literal reference semantics: the recursive definitions as written, one sample at a time.

Slow on purpose; the fast vectorised semantics are checked against these. A trace is indexed
with the paper's Remark 1 padding unless a `pad` function says otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

from stlc.syntax import ast as A

Sample = Callable[[str, int], float]


def hold(trace: Mapping[str, Sequence[float]]) -> Sample:
    n = len(next(iter(trace.values())))
    return lambda name, k: float(trace[name][min(max(k, 0), n - 1)])


def zero_padded(trace: Mapping[str, Sequence[float]]) -> Sample:
    n = len(next(iter(trace.values())))
    return lambda name, k: float(trace[name][k]) if 0 <= k < n else 0.0


def expr(e: A.Expr, s: Sample, t: int) -> float:
    match e:
        case A.Num(value=v):
            return v
        case A.Var(name=n):
            return s(n, t)
        case A.Neg(arg=a):
            return -expr(a, s, t)
        case A.BinOp(op="+", left=l, right=r):
            return expr(l, s, t) + expr(r, s, t)
        case A.BinOp(op="-", left=l, right=r):
            return expr(l, s, t) - expr(r, s, t)
        case A.BinOp(op="*", left=l, right=r):
            return expr(l, s, t) * expr(r, s, t)
        case A.BinOp(op="/", left=l, right=r):
            return expr(l, s, t) / expr(r, s, t)
        case A.Call(func="abs", args=(a,)):
            return abs(expr(a, s, t))
        case A.Call(func="min", args=(a, b)):
            return min(expr(a, s, t), expr(b, s, t))
        case A.Call(func="max", args=(a, b)):
            return max(expr(a, s, t), expr(b, s, t))
    raise TypeError(e)


def past(interval: A.Interval | None, t: int, start: int) -> range:
    """The instants t' a past-time operator reads at t: t - t' in [a, b), or every t' <= t
    down to `start` (a time before which the trace is known to be constant)."""
    if interval is None:
        return range(start, t + 1)
    return range(t - interval.end + 1, t - interval.start + 1)


#: Before this many samples ahead of the trace every formula the tests draw reads only the
#: held first sample, so the unbounded past can stop there.
PAST_START = -64


def rho(phi: A.Formula, s: Sample, t: int) -> float:
    """Definition 1 of the paper (spatial robustness), with the derived operators expanded."""
    match phi:
        case A.Const(value=v):
            return math.inf if v else -math.inf
        case A.Atom(name=n):
            return s(n, t)
        case A.Compare(terms=terms, ops=ops):
            vals = [expr(e, s, t) for e in terms]
            margins = []
            for op, lhs, rhs in zip(ops, vals, vals[1:], strict=False):
                margins.append(lhs - rhs if op in (">", ">=") else rhs - lhs)
            return min(margins)
        case A.Not(arg=a):
            return -rho(a, s, t)
        case A.And(left=l, right=r):
            return min(rho(l, s, t), rho(r, s, t))
        case A.Or(left=l, right=r):
            return max(rho(l, s, t), rho(r, s, t))
        case A.Implies(left=l, right=r):
            return max(-rho(l, s, t), rho(r, s, t))
        case A.Iff(left=l, right=r):
            x, y = rho(l, s, t), rho(r, s, t)
            return max(min(x, y), min(-x, -y))
        case A.Eventually(interval=i, arg=a):
            return max(rho(a, s, k) for k in range(t + i.start, t + i.end))
        case A.Always(interval=i, arg=a):
            return min(rho(a, s, k) for k in range(t + i.start, t + i.end))
        case A.Until(interval=i, left=l, right=r):
            return max(
                min(rho(r, s, k), min((rho(l, s, j) for j in range(t, k)), default=math.inf))
                for k in range(t + i.start, t + i.end)
            )
        case A.Once(interval=i, arg=a):
            return max(rho(a, s, k) for k in past(i, t, min(t, PAST_START)))
        case A.Historically(interval=i, arg=a):
            return min(rho(a, s, k) for k in past(i, t, min(t, PAST_START)))
        case A.Since(interval=i, left=l, right=r):
            return max(
                min(
                    rho(r, s, k), min((rho(l, s, j) for j in range(k + 1, t + 1)), default=math.inf)
                )
                for k in past(i, t, min(t, PAST_START))
            )
    raise TypeError(phi)


_HOLDS = {
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
}


def sat(phi: A.Formula, s: Sample, t: int) -> bool:
    """Boolean (qualitative) semantics."""
    match phi:
        case A.Const(value=v):
            return v
        case A.Atom(name=n):
            return s(n, t) > 0
        case A.Compare(terms=terms, ops=ops):
            vals = [expr(e, s, t) for e in terms]
            return all(_HOLDS[op](a, b) for op, a, b in zip(ops, vals, vals[1:], strict=False))
        case A.Not(arg=a):
            return not sat(a, s, t)
        case A.And(left=l, right=r):
            return sat(l, s, t) and sat(r, s, t)
        case A.Or(left=l, right=r):
            return sat(l, s, t) or sat(r, s, t)
        case A.Implies(left=l, right=r):
            return (not sat(l, s, t)) or sat(r, s, t)
        case A.Iff(left=l, right=r):
            return sat(l, s, t) == sat(r, s, t)
        case A.Eventually(interval=i, arg=a):
            return any(sat(a, s, k) for k in range(t + i.start, t + i.end))
        case A.Always(interval=i, arg=a):
            return all(sat(a, s, k) for k in range(t + i.start, t + i.end))
        case A.Until(interval=i, left=l, right=r):
            return any(
                sat(r, s, k) and all(sat(l, s, j) for j in range(t, k))
                for k in range(t + i.start, t + i.end)
            )
        case A.Once(interval=i, arg=a):
            return any(sat(a, s, k) for k in past(i, t, min(t, PAST_START)))
        case A.Historically(interval=i, arg=a):
            return all(sat(a, s, k) for k in past(i, t, min(t, PAST_START)))
        case A.Since(interval=i, left=l, right=r):
            return any(
                sat(r, s, k) and all(sat(l, s, j) for j in range(k + 1, t + 1))
                for k in past(i, t, min(t, PAST_START))
            )
    raise TypeError(phi)


def chi(phi: A.Formula, s: Sample, t: int) -> int:
    return 1 if sat(phi, s, t) else -1


def theta(phi: A.Formula, s: Sample, t: int, side: str, limit: int) -> float:
    """Definition 2 literally: the largest d with chi constant on [t-d, t] (or [t, t+d]).

    `limit` is a shift beyond which chi is known to be constant; a run that reaches it is
    unbounded.
    """
    c = chi(phi, s, t)
    step = -1 if side == "left" else 1
    d = 0
    while d < limit:
        if chi(phi, s, t + step * (d + 1)) != c:
            return float(c * d)
        d += 1
    return c * math.inf


def first_change(phi: A.Formula, s: Sample, t: int, side: str, limit: int) -> float:
    """The Table I variant: the first shift d >= 1 that changes the verdict."""
    c = chi(phi, s, t)
    step = -1 if side == "left" else 1
    for d in range(1, limit + 1):
        if chi(phi, s, t + step * d) != c:
            return float(c * d)
    return c * math.inf


def delayed(trace: Mapping[str, Sequence[float]], d: int) -> dict[str, list[float]]:
    """The trace delayed by d samples: s0 repeated d times, then the trace without its last d."""
    n = len(next(iter(trace.values())))
    return {k: [float(v[0])] * d + [float(x) for x in v[: n - d]] for k, v in trace.items()}


def synchronous(phi: A.Formula, s: Sample, t: int, side: str, limit: int) -> float:
    """Rodionova et al.'s recursive time robustness, literally: predicates by Definition 2,
    then the robustness recursion."""
    match phi:
        case A.Const(value=v):
            return math.inf if v else -math.inf
        case A.Atom() | A.Compare():
            if side == "right" and t <= PAST_START:  # an unbounded past's farthest instant:
                return chi(phi, s, t) * math.inf  # its run to the first change is unbounded
            return theta(phi, s, t, side, limit + abs(t))
        case A.Not(arg=a):
            return -synchronous(a, s, t, side, limit)
        case A.And(left=l, right=r):
            return min(synchronous(l, s, t, side, limit), synchronous(r, s, t, side, limit))
        case A.Or(left=l, right=r):
            return max(synchronous(l, s, t, side, limit), synchronous(r, s, t, side, limit))
        case A.Implies(left=l, right=r):
            return max(-synchronous(l, s, t, side, limit), synchronous(r, s, t, side, limit))
        case A.Iff(left=l, right=r):
            x, y = synchronous(l, s, t, side, limit), synchronous(r, s, t, side, limit)
            return max(min(x, y), min(-x, -y))
        case A.Eventually(interval=i, arg=a):
            return max(synchronous(a, s, k, side, limit) for k in range(t + i.start, t + i.end))
        case A.Always(interval=i, arg=a):
            return min(synchronous(a, s, k, side, limit) for k in range(t + i.start, t + i.end))
        case A.Until(interval=i, left=l, right=r):
            return max(
                min(
                    synchronous(r, s, k, side, limit),
                    min((synchronous(l, s, j, side, limit) for j in range(t, k)), default=math.inf),
                )
                for k in range(t + i.start, t + i.end)
            )
        case A.Once(interval=i, arg=a):
            return max(synchronous(a, s, k, side, limit) for k in past(i, t, min(t, PAST_START)))
        case A.Historically(interval=i, arg=a):
            return min(synchronous(a, s, k, side, limit) for k in past(i, t, min(t, PAST_START)))
        case A.Since(interval=i, left=l, right=r):
            return max(
                min(
                    synchronous(r, s, k, side, limit),
                    min(
                        (synchronous(l, s, j, side, limit) for j in range(k + 1, t + 1)),
                        default=math.inf,
                    ),
                )
                for k in past(i, t, min(t, PAST_START))
            )
    raise TypeError(phi)
