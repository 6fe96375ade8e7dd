"""Bounds of rho by interval arithmetic over signal ranges.

The bounds are sound: every value rho can take on signals inside their ranges lies in
[low, high]. They are tight where an expression is linear (affine) in the signals: such an
expression, and the margin `lhs - rhs` of a comparison of two, is first collected into
c0 + sum c_i x_i, so that `x - x` is exactly 0 and `x + y - x` is y. Elsewhere (products of
signals, quotients by a signal, abs, min, max) interval arithmetic on the operands' bounds is
sound, not tight in general (its dependency problem). The normalisation of the 2A reward
(stlc.compiler.normalize) and the eager verdicts of the online monitor read them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from stlc.errors import SpecError
from stlc.syntax import ast as A
from stlc.syntax.printer import to_text

Bounds = tuple[float, float]
UNBOUNDED: Bounds = (-math.inf, math.inf)


class _Overflow(ArithmeticError):
    """A bound of finite numbers that float64 cannot hold (caught and named in expr_bounds)."""


def _mul(x: float, y: float) -> float:
    if x == 0 or y == 0:
        return 0.0
    return _checked(x * y, x, y)


def _add(x: float, y: float) -> float:
    return _checked(x + y, x, y)


def _checked(value: float, x: float, y: float) -> float:
    """`value`, computed from x and y: an infinity made of finite operands is an overflow."""
    if math.isinf(value) and math.isfinite(x) and math.isfinite(y):
        raise _Overflow
    return value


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
                    out[k] = _add(out.get(k, 0.0), sign * v)
                return out
            lc, rc = _constant(left), _constant(right)
            if op == "*" and lc is not None:
                return _scale(right, lc)
            if op == "*" and rc is not None:
                return _scale(left, rc)
            if op == "/" and rc is not None and rc != 0:
                return _scale(left, _checked(1.0 / rc, 1.0, rc))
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
        if c > 0:
            lo, hi = _add(lo, _mul(c, a)), _add(hi, _mul(c, b))
        else:
            lo, hi = _add(lo, _mul(c, b)), _add(hi, _mul(c, a))
    return lo, hi


def expr_bounds(e: A.Expr, ranges: Mapping[str, Bounds]) -> Bounds:
    """[low, high] containing every value of `e` for signals within `ranges`. A bound that
    float64 cannot hold although the ranges and constants are finite (`x * 1e308 * 10` with x
    in [0, 1]) is a SpecError: the expression overflows for signals in their ranges, which the
    semantics refuse at run time (stlc.semantics.undefined)."""
    try:
        form = linear_form(e)
        if form is not None:
            return linear_bounds(form, ranges)
        return _interval(e, ranges)
    except _Overflow:
        raise _overflow_error(e, ranges) from None


def _overflow_error(e: A.Expr, ranges: Mapping[str, Bounds]) -> SpecError:
    text = to_text(e)
    text = text if len(text) <= 80 else text[:77] + "..."
    names = sorted({x.name for x in A.walk_expr(e) if isinstance(x, A.Var)})
    shown = ", ".join(
        f"{n} in [{ranges.get(n, UNBOUNDED)[0]:g}, {ranges.get(n, UNBOUNDED)[1]:g}]" for n in names
    )
    return SpecError(
        f"'{text}' overflows float64 for signals in their declared ranges"
        + (f" ({shown})" if shown else "")
        + ": its bounds are beyond +-1.8e308",
        hint="rescale the signals or the constants, or narrow the declared ranges",
    )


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
                return (_add(a, c), _add(b, d))
            if op == "-":
                return (_add(a, -d), _add(b, -c))
            if op == "/":
                if c <= 0 <= d:
                    return UNBOUNDED
                c, d = _checked(1 / d, 1.0, d), _checked(1 / c, 1.0, c)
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
    try:
        return expr_bounds(A.BinOp("-", big, small), ranges)
    except SpecError:
        expr_bounds(big, ranges)  # name the side that overflows, if one does
        expr_bounds(small, ranges)
        raise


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
