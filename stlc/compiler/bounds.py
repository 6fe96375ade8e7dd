"""Bounds of rho by interval arithmetic over signal ranges, and the reward ranges they imply.

The bounds are sound, not tight (the dependency problem of interval arithmetic): every value
rho can take on signals inside their ranges lies in [low, high]. They fix the normalisation
of the 2A reward, so that exp(beta * rho) neither overflows nor collapses.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from stlc.spec import SpecFormula
from stlc.syntax import ast as A

Bounds = tuple[float, float]
UNBOUNDED: Bounds = (-math.inf, math.inf)


def _mul(x: float, y: float) -> float:
    return 0.0 if x == 0 or y == 0 else x * y


def expr_bounds(e: A.Expr, ranges: Mapping[str, Bounds]) -> Bounds:
    match e:
        case A.Num(value=v):
            return (v, v)
        case A.Var(name=n):
            return ranges.get(n, UNBOUNDED)
        case A.Neg(arg=arg):
            lo, hi = expr_bounds(arg, ranges)
            return (-hi, -lo)
        case A.BinOp(op=op, left=left, right=right):
            (a, b), (c, d) = expr_bounds(left, ranges), expr_bounds(right, ranges)
            if op == "+":
                return (a + c, b + d)
            if op == "-":
                return (a - d, b - c)
            if op == "/":
                if c <= 0 <= d:
                    return UNBOUNDED
                c, d = 1 / d, 1 / c
            products = [_mul(a, c), _mul(a, d), _mul(b, c), _mul(b, d)]
            return (min(products), max(products))
    raise TypeError(e)


def rho_bounds(phi: A.Formula, ranges: Mapping[str, Bounds]) -> Bounds:
    """[low, high] containing rho(phi) for all signals within `ranges` (missing: unbounded)."""
    match phi:
        case A.Const(value=v):
            return (math.inf, math.inf) if v else (-math.inf, -math.inf)
        case A.Atom(name=n):
            return ranges.get(n, UNBOUNDED)
        case A.Compare(terms=terms, ops=ops):
            vals = [expr_bounds(t, ranges) for t in terms]
            margins = []
            for op, (a, b), (c, d) in zip(ops, vals, vals[1:], strict=False):
                margins.append((a - d, b - c) if op in (">", ">=") else (c - b, d - a))
            return (min(m[0] for m in margins), min(m[1] for m in margins))
        case A.Not(arg=a):
            lo, hi = rho_bounds(a, ranges)
            return (-hi, -lo)
        case A.And(left=l, right=r):
            (a, b), (c, d) = rho_bounds(l, ranges), rho_bounds(r, ranges)
            return (min(a, c), min(b, d))
        case A.Or(left=l, right=r):
            (a, b), (c, d) = rho_bounds(l, ranges), rho_bounds(r, ranges)
            return (max(a, c), max(b, d))
        case A.Implies(left=l, right=r):
            return rho_bounds(A.Or(A.Not(l), r), ranges)
        case A.Iff(left=l, right=r):
            both = A.And(l, r)
            neither = A.And(A.Not(l), A.Not(r))
            return rho_bounds(A.Or(both, neither), ranges)
        case A.Eventually(arg=a) | A.Always(arg=a):
            return rho_bounds(a, ranges)
        case A.Until(interval=i, left=l, right=r):
            (a, b), (c, d) = rho_bounds(l, ranges), rho_bounds(r, ranges)
            return (min(a, c), d if i.start == 0 else min(b, d))
    raise TypeError(phi)


def reward_argument_bounds(f: SpecFormula, problem: str, ranges: Mapping[str, Bounds]) -> Bounds:
    """Bounds of what the reward exponentiates: rb in {0, 1} (1A) or min_d rho of phi (2A)."""
    if problem == "1A":
        return (0.0, 1.0)
    assert f.inner_expanded is not None
    lo, hi = rho_bounds(f.inner_expanded, ranges)
    return (lo, hi)


def step_reward_range(outer: str, beta: float, lo: float, hi: float, normalized: bool) -> Bounds:
    """The range of sign * exp(sign * beta * (x - offset)) for x in [lo, hi]."""
    sign = 1.0 if outer == "F" else -1.0
    offset = (hi if outer == "F" else lo) if normalized else 0.0
    ends = []
    for x in (lo, hi):
        exponent = sign * beta * (x - offset)
        if math.isnan(exponent):  # inf - inf: an unbounded argument without normalisation
            exponent = math.inf if x == hi else -math.inf
        ends.append(sign * (math.exp(exponent) if exponent < 709 else math.inf))
    return (min(ends), max(ends))


def reward_ranges(
    f: SpecFormula, delta: int, beta: float, ranges: Mapping[str, Bounds] | None = None
) -> dict[str, Any]:
    """Per-step reward ranges of Problems 1A and 2A, as `stlc check --delta` reports them."""
    from stlc.compiler.reward import normalization_for

    f.require_fragment()
    assert f.outer is not None
    out: dict[str, Any] = {}
    for problem in ("1A", "2A"):
        lo, hi = reward_argument_bounds(f, problem, ranges if ranges is not None else {})
        norm = normalization_for(lo, hi, "auto")
        r_lo, r_hi = step_reward_range(f.outer, beta, lo, hi, norm == "shift")
        out[problem] = {
            "low": r_lo,
            "high": r_hi,
            "rho_low": lo,
            "rho_high": hi,
            "normalization": norm,
        }
    return out
