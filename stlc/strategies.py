"""Hypothesis strategies for stlc formulas, traces and spec text: fuzz your own monitors.

    from hypothesis import given
    from stlc import strategies as sst

    @given(sst.formulas(signals=("x", "y")), sst.traces(("x", "y"), min_length=30))
    def test_my_monitor(phi, trace): ...

Formulas are bounded (`max_leaves`, `max_bound`) so that their horizon stays small; every
generated AST obeys the parser's invariants, so `parse(to_text(phi)) == phi`. Trace values are
multiples of 1/4 by default: arithmetic on them is exact, which makes differential tests against
other monitors meaningful. This module needs `hypothesis` (a test dependency).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from hypothesis import strategies as st

from stlc.syntax import ast as A
from stlc.syntax.printer import to_text

__all__ = ["expressions", "formulas", "fragment_formulas", "intervals", "spec_texts", "traces"]


def intervals(max_bound: int = 4) -> st.SearchStrategy[A.Interval]:
    """Intervals [a, b) with 0 <= a < b <= max_bound."""
    return st.integers(0, max_bound - 1).flatmap(
        lambda a: st.integers(a + 1, max_bound).map(lambda b: A.Interval(a, b))
    )


def _numbers() -> st.SearchStrategy[A.Num]:
    return st.integers(0, 16).map(lambda k: A.Num(k / 4))


def expressions(signals: Sequence[str], max_leaves: int = 4) -> st.SearchStrategy[A.Expr]:
    """Arithmetic over the signals and quarter numbers (+, -, * by numbers, unary minus)."""
    leaves: st.SearchStrategy[A.Expr] = st.one_of(
        st.sampled_from(list(signals)).map(A.Var), _numbers()
    )

    def grow(inner: st.SearchStrategy[A.Expr]) -> st.SearchStrategy[A.Expr]:
        return st.one_of(
            st.builds(A.Neg, inner),
            st.builds(A.BinOp, st.sampled_from(["+", "-"]), inner, inner),
            st.builds(A.BinOp, st.just("*"), _numbers(), inner),
        )

    return st.recursive(leaves, grow, max_leaves=max_leaves)


def _comparisons(signals: Sequence[str]) -> st.SearchStrategy[A.Formula]:
    ops = st.sampled_from(["<", "<=", ">", ">="])
    simple = st.builds(
        lambda name, op, num: A.Compare((A.Var(name), num), (op,)),
        st.sampled_from(list(signals)),
        ops,
        _numbers(),
    )
    linear = st.builds(
        lambda lhs, op, num: A.Compare((lhs, num), (op,)), expressions(signals, 3), ops, _numbers()
    )
    chain = st.builds(
        lambda lo, name, hi: A.Compare((lo, A.Var(name), hi), ("<", "<")),
        _numbers(),
        st.sampled_from(list(signals)),
        _numbers(),
    )
    return st.one_of(simple, simple, linear, chain)


def formulas(
    signals: Sequence[str] = ("x", "y"),
    atoms: Sequence[str] = (),
    max_leaves: int = 6,
    max_bound: int = 4,
    temporal: bool = True,
    constants: bool = True,
) -> st.SearchStrategy[A.Formula]:
    """Random formulas over comparisons of `signals` and bare `atoms`, all operators."""
    leaf_options = [_comparisons(signals)]
    if atoms:
        leaf_options.append(st.sampled_from(list(atoms)).map(A.Atom))
    if constants:
        leaf_options.append(st.booleans().map(A.Const))
    leaves = st.one_of(*leaf_options)

    def grow(inner: st.SearchStrategy[A.Formula]) -> st.SearchStrategy[A.Formula]:
        options = [
            st.builds(A.Not, inner),
            st.builds(A.And, inner, inner),
            st.builds(A.Or, inner, inner),
            st.builds(A.Implies, inner, inner),
            st.builds(A.Iff, inner, inner),
        ]
        if temporal:
            iv = intervals(max_bound)
            options += [
                st.builds(A.Eventually, iv, inner),
                st.builds(A.Always, iv, inner),
                st.builds(A.Until, iv, inner, inner),
            ]
        return st.one_of(*options)

    return st.recursive(leaves, grow, max_leaves=max_leaves)


def fragment_formulas(
    signals: Sequence[str] = ("x", "y"), max_horizon: int = 6, **kwargs: object
) -> st.SearchStrategy[A.Formula]:
    """Formulas of the compiler's fragment: F[0,H) phi or G[0,H) phi."""
    inner = formulas(signals, **kwargs)  # type: ignore[arg-type]
    h = st.integers(1, max_horizon)
    return st.one_of(
        st.builds(lambda n, phi: A.Eventually(A.Interval(0, n), phi), h, inner),
        st.builds(lambda n, phi: A.Always(A.Interval(0, n), phi), h, inner),
    )


def traces(
    signals: Sequence[str] = ("x", "y"),
    min_length: int = 1,
    max_length: int = 40,
    low: float = -4.0,
    high: float = 4.0,
) -> st.SearchStrategy[dict[str, np.ndarray]]:
    """Traces {signal: samples} of one random length; values are multiples of 1/4."""
    lo, hi = int(np.ceil(low * 4)), int(np.floor(high * 4))

    def build(n: int) -> st.SearchStrategy[dict[str, np.ndarray]]:
        column = st.lists(st.integers(lo, hi), min_size=n, max_size=n).map(
            lambda ks: np.asarray(ks, dtype=np.float64) / 4
        )
        return st.fixed_dictionaries({name: column for name in signals})

    return st.integers(min_length, max_length).flatmap(build)


def spec_texts(signals: Sequence[str] = ("x", "y"), max_specs: int = 3) -> st.SearchStrategy[str]:
    """Whole spec files: signal declarations, a predicate, and named fragment formulas."""

    @st.composite
    def build(draw: st.DrawFn) -> str:
        pred = draw(formulas(signals, temporal=False, max_leaves=3))
        count = draw(st.integers(1, max_specs))
        lines = [f"# generated spec\nsignal {', '.join(signals)}", f"pred P := {to_text(pred)}"]
        for k in range(count):
            body = draw(fragment_formulas(signals, atoms=("P",), max_leaves=4))
            lines.append(f"spec s{k} := {to_text(body)}")
        return "\n".join(lines) + "\n"

    return build()
