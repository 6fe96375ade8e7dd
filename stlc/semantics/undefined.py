"""Why a comparison has no value at a sample: the one message of an undefined predicate.

Signals and spec constants are finite (stlc.semantics.forms, the parser), so a comparison whose
margin is not finite got there by its own arithmetic: 0 / 0 or inf - inf (NaN), a product or a
sum beyond float64's range (about 1.8e308), or a division by zero. Each is refused, in the
offline semantics, the plug-ins' kernels and the online monitor alike, with the predicate, the
sample and the sub-expression that made the value: an infinite margin would be a silent
+-inf robustness (an infinitely satisfied `x * 1e308 * 10 > 0`), and an infinite reward after
it. The vectorised callers find the first such sample with one check per array; only the
message is built here, by re-evaluating that one sample.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping

import numpy as np

from stlc.errors import TraceError
from stlc.syntax import ast as A
from stlc.syntax.parser import parse
from stlc.syntax.printer import short_text, to_text

_HINT = "keep the predicate's arithmetic within float64 (rescale the signals or constants)"
_DIVIDE_HINT = "guard the divisor, e.g. write x > c * y for x / y > c where y > 0"


def undefined_error(node: A.Compare, sample: Mapping[str, float], where: int) -> TraceError:
    """The error of comparison `node` at the user's sample `where`, whose signal values are
    `sample`: NaN (undefined), or infinite (overflow or a division by zero)."""
    cause, hint = _cause(node, sample)
    text = short_text(node)
    if cause is None:
        return TraceError(f"'{text}' is undefined (NaN) at sample {where}")
    return TraceError(f"'{text}' {cause} at sample {where}", hint=hint)


def _cause(node: A.Compare, sample: Mapping[str, float]) -> tuple[str | None, str]:
    """How the first non-finite value of the chain came about (None: a NaN of 0 / 0)."""
    memo: dict[int, float] = {}
    for term in node.terms:
        for e in reversed(A.walk_expr(term)):  # children before parents
            value = _value(e, memo, sample)
            memo[id(e)] = value
            kids = [memo[id(c)] for c in A.expr_children(e)]
            if math.isinf(value) and all(math.isfinite(k) for k in kids):
                if isinstance(e, A.BinOp) and e.op == "/" and kids[1] == 0:
                    return f"divides by zero ('{_short(e)}' has the divisor 0)", _DIVIDE_HINT
                return f"overflows float64 ('{_short(e)}' is {value})", _HINT
    values = [memo[id(t)] for t in node.terms]
    for lhs, rhs in itertools.pairwise(values):
        with np.errstate(all="ignore"):
            margin = np.float64(lhs) - np.float64(rhs)
        if math.isinf(margin):
            return f"overflows float64 (its margin {_num(lhs)} - {_num(rhs)} is {margin})", _HINT
    return None, ""


def _value(e: A.Expr, memo: Mapping[int, float], sample: Mapping[str, float]) -> float:
    kids = [np.float64(memo[id(c)]) for c in A.expr_children(e)]
    with np.errstate(all="ignore"):
        match e:
            case A.Num(value=v):
                return float(v)
            case A.Var(name=n):
                return float(sample[n])
            case A.Neg():
                return float(-kids[0])
            case A.BinOp(op=op):
                x, y = kids
                if op == "+":
                    return float(x + y)
                if op == "-":
                    return float(x - y)
                return float(x * y if op == "*" else x / y)
            case A.Call(func="abs"):
                return float(abs(kids[0]))
            case A.Call(func=func):
                return float((np.minimum if func == "min" else np.maximum)(kids[0], kids[1]))
    raise TypeError(f"not an expression: {e!r}")


def _short(e: A.Expr) -> str:
    text = to_text(e)
    return text if len(text) <= 80 else text[:77] + "..."


def _num(x: float) -> str:
    return f"({x:.4g})" if x < 0 else f"{x:.4g}"


def leaf_error(text: str, sample: Mapping[str, float], where: int) -> TraceError:
    """`undefined_error` of the comparison written `text` (the online monitor keeps its leaves
    as text, which parses back to the same formula)."""
    node = parse(text)
    if not isinstance(node, A.Compare):
        return TraceError(f"'{text}' is undefined (NaN) at sample {where}")
    return undefined_error(node, sample, where)
