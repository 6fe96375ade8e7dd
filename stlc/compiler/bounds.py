"""Bounds of rho by interval arithmetic over signal ranges, and the reward ranges they imply.

The bounds are sound: every value rho can take on signals inside their ranges lies in
[low, high]. They are tight where an expression is linear (affine) in the signals: such an
expression, and the margin `lhs - rhs` of a comparison of two, is first collected into
c0 + sum c_i x_i, so that `x - x` is exactly 0 and `x + y - x` is y. Elsewhere (products of
signals, quotients by a signal, abs, min, max) interval arithmetic on the operands' bounds is
sound, not tight in general (its dependency problem). The bounds fix the normalisation of the 2A
reward, so that exp(beta * rho) neither overflows nor collapses.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from stlc.compiler import degeneracy
from stlc.compiler.runtime import reward_range
from stlc.errors import ArgumentError, SpecError, StlcError, did_you_mean, warn
from stlc.semantics.forms import fits_float64, is_number, shown
from stlc.spec import SpecFormula
from stlc.syntax import ast as A

Bounds = tuple[float, float]
UNBOUNDED: Bounds = (-math.inf, math.inf)


def _mul(x: float, y: float) -> float:
    return 0.0 if x == 0 or y == 0 else x * y


Linear = dict[str, float]  # an affine form: signal -> coefficient, "" -> the constant


def linear_form(e: A.Expr) -> Linear | None:
    """`e` as an affine form in the signals, or None if it is not affine (iterative over the
    shared expression)."""
    memo: dict[int, Linear | None] = {}
    for node in reversed(A.walk_expr(e)):  # children before parents
        memo[id(node)] = _linear(node, [memo[id(c)] for c in A.expr_children(node)])
    return memo[id(e)]


def _linear(node: A.Expr, kids: list[Linear | None]) -> Linear | None:
    match node:
        case A.Num(value=v):
            return {"": v}
        case A.Var(name=n):
            return {n: 1.0}
        case A.Neg():
            return None if kids[0] is None else _scale(kids[0], -1.0)
        case A.BinOp(op=op):
            left, right = kids
            if left is None or right is None:
                return None
            if op in "+-":
                sign = 1.0 if op == "+" else -1.0
                out = dict(left)
                for k, v in right.items():
                    out[k] = out.get(k, 0.0) + sign * v
                return out
            lc, rc = _constant(left), _constant(right)
            if op == "*" and lc is not None:
                return _scale(right, lc)
            if op == "*" and rc is not None:
                return _scale(left, rc)
            if op == "/" and rc is not None and rc != 0:
                return _scale(left, 1.0 / rc)
    return None


def _constant(form: Linear) -> float | None:
    return form.get("", 0.0) if all(k == "" or v == 0 for k, v in form.items()) else None


def _scale(form: Linear, c: float) -> Linear:
    return {k: _mul(v, c) for k, v in form.items()}


def linear_bounds(form: Linear, ranges: Mapping[str, Bounds]) -> Bounds:
    """The exact range of an affine form over independent signal ranges."""
    lo = hi = form.get("", 0.0)
    for name, c in form.items():
        if name == "" or c == 0:
            continue
        a, b = ranges.get(name, UNBOUNDED)
        lo, hi = (lo + _mul(c, a), hi + _mul(c, b)) if c > 0 else (lo + _mul(c, b), hi + _mul(c, a))
    return lo, hi


def expr_bounds(e: A.Expr, ranges: Mapping[str, Bounds]) -> Bounds:
    """[low, high] containing every value of `e` for signals within `ranges`."""
    form = linear_form(e)
    if form is not None:
        return linear_bounds(form, ranges)
    return _interval(e, ranges)


def _interval(e: A.Expr, ranges: Mapping[str, Bounds]) -> Bounds:
    """Interval arithmetic, one node at a time (its affine operands exactly, by expr_bounds)."""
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
        case A.Call(func="abs", args=(arg,)):
            lo, hi = expr_bounds(arg, ranges)
            if lo >= 0:
                return (lo, hi)
            if hi <= 0:
                return (-hi, -lo)
            return (0.0, max(-lo, hi))
        case A.Call(func=func, args=(first, second)):
            (a, b), (c, d) = expr_bounds(first, ranges), expr_bounds(second, ranges)
            pick = min if func == "min" else max
            return (pick(a, c), pick(b, d))
    raise TypeError(e)


def _margin(lhs: A.Expr, rhs: A.Expr, op: str, ranges: Mapping[str, Bounds]) -> Bounds:
    """Bounds of a comparison's margin, lhs - rhs for > and >=, rhs - lhs for < and <=: the
    difference is taken as one expression, so that it is exact when both sides are affine."""
    big, small = (lhs, rhs) if op in (">", ">=") else (rhs, lhs)
    return expr_bounds(A.BinOp("-", big, small), ranges)


def rho_bounds(phi: A.Formula, ranges: Mapping[str, Bounds]) -> Bounds:
    """[low, high] containing rho(phi) for all signals within `ranges` (missing: unbounded)."""
    match phi:
        case A.Const(value=v):
            return (math.inf, math.inf) if v else (-math.inf, -math.inf)
        case A.Atom(name=n):
            return ranges.get(n, UNBOUNDED)
        case A.Compare(terms=terms, ops=ops):
            pairs = zip(ops, terms, terms[1:], strict=False)
            margins = [_margin(lhs, rhs, op, ranges) for op, lhs, rhs in pairs]
            return (min(m[0] for m in margins), min(m[1] for m in margins))
        case A.Not(arg=a):
            lo, hi = rho_bounds(a, ranges)
            return (-hi, -lo)
        case A.And() | A.Or():  # a chain: min (and) or max (or) of its operands' bounds
            pick = min if isinstance(phi, A.And) else max
            parts = [rho_bounds(o, ranges) for o in A.operands(phi)]
            return (pick(p[0] for p in parts), pick(p[1] for p in parts))
        case A.Implies(left=l, right=r):
            return rho_bounds(A.Or(A.Not(l), r), ranges)
        case A.Iff(left=l, right=r):
            both = A.And(l, r)
            neither = A.And(A.Not(l), A.Not(r))
            return rho_bounds(A.Or(both, neither), ranges)
        case A.Eventually(arg=a) | A.Always(arg=a) | A.Once(arg=a) | A.Historically(arg=a):
            return rho_bounds(a, ranges)
        case A.Until(interval=i, left=l, right=r) | A.Since(interval=i, left=l, right=r):
            # max over t' of min(right(t'), left before t'); when the window starts at the
            # instant itself (a = 0, or the unbounded since), the term at t' = t is right(t)
            # alone, so right's bounds hold; otherwise each term is a min with left's.
            (l_lo, l_hi), (r_lo, r_hi) = rho_bounds(l, ranges), rho_bounds(r, ranges)
            if i is None or i.start == 0:
                return (r_lo, r_hi)
            return (min(l_lo, r_lo), min(l_hi, r_hi))
    raise TypeError(phi)


def argument_bounds(f: SpecFormula, problem: str, ranges: Mapping[str, Bounds]) -> Bounds:
    """Bounds of what the reward exponentiates: rb in {0, 1} (1A) or min_d rho of phi (2A);
    bounds that come out undefined (inf - inf in the interval arithmetic) are an error at the
    formula."""
    if problem == "1A":
        return (0.0, 1.0)
    lo, hi = rho_bounds(f.require_fragment().inner_expanded, ranges)
    if math.isnan(lo) or math.isnan(hi):
        raise SpecError(
            f"the bounds of rho for '{f.name}' are undefined (inf - inf): the declared signal "
            "ranges are too large for its arithmetic",
            f.location,
            hint="declare tighter signal ranges, or give the bounds: --rho-bounds LOW HIGH",
        )
    return lo, hi


NORMALIZATIONS = ("auto", "shift", "none")


def normalization_for(
    lo: float, hi: float, requested: str, name: str = "", unranged: tuple[str, ...] = ()
) -> str:
    """The normalisation used: `auto` is `shift`, and refused (never a silent `none`) when a
    bound is infinite; `name` and `unranged` (signals without a range) go into that error."""
    if requested not in NORMALIZATIONS:
        raise StlcError(f"normalize must be one of {', '.join(NORMALIZATIONS)}, got {requested!r}")
    finite = math.isfinite(lo) and math.isfinite(hi)
    if requested == "auto":
        if not finite:
            raise degeneracy.refusal(name, lo, hi, unranged)
        return "shift"
    if requested == "shift" and not finite:
        raise StlcError(
            f"normalize='shift' needs finite bounds of rho, got [{lo}, {hi}]",
            hint="declare signal ranges (signal NAME in [LOW, HIGH]) or pass rho_bounds=(lo, hi)",
        )
    return requested


def shift_offset(outer: str, normalization: str, lo: float, hi: float) -> float:
    """The offset of the step reward: under 'shift' the bound of rho the reward is taken
    from (hi under F, lo under G), so that the rewards stay in float64's range; else 0."""
    return (hi if outer == "F" else lo) if normalization == "shift" else 0.0


def check_bounds(
    bounds: Mapping[str, Any], what: str, names: tuple[str, ...] | None = None
) -> dict[str, Bounds]:
    """User-given (low, high) pairs as floats, each a pair of numbers with low <= high. With
    `names` (a formula's signals), each key must be one of them and the pairs finite, as a
    declared range is (`signal x in [lo, hi]`)."""
    if not isinstance(bounds, Mapping):
        raise StlcError(f"{what} must map names to (low, high), got {type(bounds).__name__}")
    out: dict[str, Bounds] = {}
    for name, pair in bounds.items():
        label = what if name == what else f"{what}: {name!r}"
        if names is not None:
            _check_name(name, what, names)
        try:
            if isinstance(pair, str) or any(isinstance(v, bool) or not is_number(v) for v in pair):
                raise TypeError
            lo, hi = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise StlcError(f"{label} needs (low, high) numbers, got {pair!r:.80}") from None
        except OverflowError:
            big = next(shown(v) for v in pair if not fits_float64(v))
            raise StlcError(f"{label} holds a number too large for float64: {big}") from None
        if math.isnan(lo) or math.isnan(hi):
            raise StlcError(f"{label} needs numbers, got NaN in [{lo}, {hi}]")
        if not lo <= hi:
            raise StlcError(f"{label} needs low <= high, got [{lo}, {hi}]")
        if names is not None and not (math.isfinite(lo) and math.isfinite(hi)):
            raise StlcError(
                f"{label} needs a finite range, got [{lo}, {hi}]",
                hint="leave an unbounded signal out; a signal without a range is unbounded",
            )
        out[str(name)] = (lo, hi)
    return out


def _check_name(name: object, what: str, names: tuple[str, ...]) -> None:
    if isinstance(name, str) and name in names:
        return
    known = ", ".join(names) or "none"
    if not isinstance(name, str):
        raise ArgumentError(
            f"{what} must map signal names (str) to (low, high), got the key "
            f"{type(name).__name__} {name!r} (the formula reads: {known})"
        )
    raise StlcError(
        f"{what}: the formula reads no signal {name!r} (it reads: {known})",
        hint=did_you_mean(name, names),
    )


def reward_ranges(
    f: SpecFormula, delta: int, beta: float, ranges: Mapping[str, Bounds] | None = None
) -> dict[str, Any]:
    """Per-step reward ranges of Problems 1A and 2A, as `stlc check --delta` reports them:
    those `stlc compile` gives with normalize 'auto' (the raw ones where it refuses). Rewards
    that degenerate in float64 are reported as `StlcWarning`s (stlc.compiler.degeneracy)."""
    fragment = f.require_fragment()
    fragment.tau(delta)
    ranges = ranges if ranges is not None else {}
    unranged = tuple(s for s in f.signals if s not in ranges)
    out: dict[str, Any] = {}
    for problem in ("1A", "2A"):
        lo, hi = argument_bounds(f, problem, ranges)
        finite = math.isfinite(lo) and math.isfinite(hi)
        norm = normalization_for(lo, hi, "auto") if finite else "none"
        offset = shift_offset(fragment.outer, norm, lo, hi)
        shape = degeneracy.RewardShape(f.name, problem, fragment.outer, beta, lo, hi, offset, norm)
        warn(degeneracy.findings(shape, unranged, "auto", f.location))
        r_lo, r_hi = reward_range(problem, fragment.outer, beta, lo, hi, offset)
        out[problem] = {
            "low": r_lo,
            "high": r_hi,
            "rho_low": lo,
            "rho_high": hi,
            "normalization": norm,
        }
    return out
