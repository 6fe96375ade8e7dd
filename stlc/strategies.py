"""Hypothesis strategies for stlc formulas, traces and spec text: fuzz your own monitors.

    from hypothesis import given
    from stlc import strategies as sst

    @given(sst.formulas(signals=("x", "y")), sst.traces(("x", "y"), min_length=30))
    def test_my_monitor(phi, trace): ...

Formulas cover the whole language by default: past-time operators (`past=False` leaves them
out) and the functions abs/min/max (`functions=False`), so that a monitor that lacks them can
fuzz on the rest. `fragment_formulas` and `spec_texts` draw the reward fragment, whose phi has
no past-time operator unless asked for.

Formulas are bounded (`max_leaves`, `max_bound`) so that their horizon stays small; every
generated AST obeys the parser's invariants, so `parse(to_text(phi)) == phi`. Every pair of
precedence levels, on both sides (SHAPES: `a U (b & c)` as well as `(a U b) & c`), can be drawn
at any level of a formula, and `shaped(shape)` draws formulas of one of them, for a test that
meets each pair in every run. Trace values are multiples of 1/4 by default, and expressions
divide only by constant powers of two: arithmetic on them is exact, which makes differential
tests against other monitors meaningful. This module needs `hypothesis` (a test dependency).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence

import numpy as np
from hypothesis import strategies as st

from stlc.syntax import ast as A
from stlc.syntax.printer import to_text

__all__ = [
    "SHAPES",
    "expressions",
    "formulas",
    "fragment_formulas",
    "intervals",
    "shaped",
    "spec_texts",
    "traces",
]

BINARY = ("<->", "->", "|", "&", "U", "S")  # the binary formula operators, loosest first
PREFIX = ("!", "F", "G", "O", "H")
FUTURE = ("U", "F", "G")
PAST = ("S", "O", "H")
OPERANDS = (*BINARY, *PREFIX, "compare")  # every kind of operand a formula operator can have
ARITHMETIC = ("+", "-", "*", "/")
EXPR_OPERANDS = (*ARITHMETIC, "neg")
SIDES = ("left", "right")

#: Every (operator, operand kind, side) where a printer must put parentheses or must not: each
#: binary operator with an operand of every kind on either side (`a U (b & c)`, `(a U b) & c`),
#: each prefix operator over every kind, and the same for arithmetic. `formulas` reaches them
#: all; `shaped` gives formulas of one of them, for a test per pair of precedence levels.
SHAPES: tuple[tuple[str, str, str], ...] = (
    *((op, kind, side) for op in BINARY for kind in OPERANDS for side in SIDES),
    *((op, kind, "arg") for op in PREFIX for kind in OPERANDS),
    *((op, kind, side) for op in ARITHMETIC for kind in EXPR_OPERANDS for side in SIDES),
    *(("neg", kind, "arg") for kind in EXPR_OPERANDS),
)

Maker = Callable[[A.Formula, A.Formula, A.Interval, "A.Interval | None"], A.Formula]
_NODES: dict[str, Maker] = {
    "<->": lambda a, b, i, p: A.Iff(a, b),
    "->": lambda a, b, i, p: A.Implies(a, b),
    "|": lambda a, b, i, p: A.Or(a, b),
    "&": lambda a, b, i, p: A.And(a, b),
    "U": lambda a, b, i, p: A.Until(i, a, b),
    "S": lambda a, b, i, p: A.Since(p, a, b),
    "!": lambda a, b, i, p: A.Not(a),
    "F": lambda a, b, i, p: A.Eventually(i, a),
    "G": lambda a, b, i, p: A.Always(i, a),
    "O": lambda a, b, i, p: A.Once(p, a),
    "H": lambda a, b, i, p: A.Historically(p, a),
}


def _build(
    kind: str,
    left: st.SearchStrategy[A.Formula],
    right: st.SearchStrategy[A.Formula],
    iv: st.SearchStrategy[A.Interval],
) -> st.SearchStrategy[A.Formula]:
    """A node of `kind` over operands drawn from `left` and `right`; a past-time operator's
    interval is None (unbounded) a third of the time."""
    past = st.one_of(iv, iv, st.none())
    return st.builds(_NODES[kind], left, right, iv, past)


def intervals(max_bound: int = 4) -> st.SearchStrategy[A.Interval]:
    """Intervals [a, b) with 0 <= a < b <= max_bound."""
    return st.integers(0, max_bound - 1).flatmap(
        functools.cache(lambda a: st.integers(a + 1, max_bound).map(lambda b: A.Interval(a, b)))
    )


def _numbers() -> st.SearchStrategy[A.Num]:
    return st.integers(0, 16).map(lambda k: A.Num(k / 4))


def _divisors(kind: str | None = None) -> st.SearchStrategy[A.Expr]:
    """Constant expressions (of `kind`, or any) whose value is +-2^k: never 0, exact to divide."""
    power: st.SearchStrategy[A.Expr] = st.sampled_from([0.25, 0.5, 1.0, 2.0, 4.0]).map(A.Num)
    nodes: dict[str, st.SearchStrategy[A.Expr]] = {
        "+": power.map(lambda d: A.BinOp("+", d, d)),  # 2d
        "-": power.map(lambda d: A.BinOp("-", A.BinOp("+", d, d), d)),  # d
        "*": st.builds(lambda d, e: A.BinOp("*", d, e), power, power),
        "/": st.builds(lambda d, e: A.BinOp("/", d, e), power, power),
        "neg": power.map(A.Neg),
    }
    return nodes[kind] if kind is not None else st.one_of(power, *nodes.values())


def _calls(inner: st.SearchStrategy[A.Expr]) -> st.SearchStrategy[A.Expr]:
    """abs(e), min(e1, e2) and max(e1, e2) over `inner`."""
    return st.one_of(
        inner.map(lambda e: A.Call("abs", (e,))),
        st.builds(lambda f, a, b: A.Call(f, (a, b)), st.sampled_from(["min", "max"]), inner, inner),
    )


def _expr_node(kind: str, inner: st.SearchStrategy[A.Expr]) -> st.SearchStrategy[A.Expr]:
    """An expression of `kind` over `inner`: products by a number, quotients by a power of two."""
    if kind == "neg":
        return inner.map(A.Neg)
    if kind == "*":
        return st.one_of(
            st.builds(lambda n, e: A.BinOp("*", n, e), _numbers(), inner),
            st.builds(lambda e, n: A.BinOp("*", e, n), inner, _numbers()),
        )
    if kind == "/":
        return st.builds(lambda e, d: A.BinOp("/", e, d), inner, _divisors())
    return st.builds(lambda a, b: A.BinOp(kind, a, b), inner, inner)


def _expr_shape(
    shape: tuple[str, str, str], inner: st.SearchStrategy[A.Expr]
) -> st.SearchStrategy[A.Expr]:
    op, kind, side = shape
    child = _expr_node(kind, inner)
    if op == "neg":
        return child.map(A.Neg)
    if op == "/":  # the right operand is a constant power of two, of the kind asked for
        left, right = (child, _divisors()) if side == "left" else (inner, _divisors(kind))
    else:
        other = _numbers() if op == "*" else inner
        left, right = (child, other) if side == "left" else (other, child)
    return st.builds(lambda a, b: A.BinOp(op, a, b), left, right)


def expressions(
    signals: Sequence[str], max_leaves: int = 4, functions: bool = True
) -> st.SearchStrategy[A.Expr]:
    """Arithmetic over the signals and quarter numbers: +, -, unary minus, products by a number
    and quotients by a power of two (so that the values stay exact), in every shape of SHAPES;
    with `functions` (the default), also abs, min and max."""
    leaves: st.SearchStrategy[A.Expr] = st.one_of(
        st.sampled_from(list(signals)).map(A.Var), _numbers()
    )
    shapes = [s for s in SHAPES if s[0] in (*ARITHMETIC, "neg")]

    def grow(inner: st.SearchStrategy[A.Expr]) -> st.SearchStrategy[A.Expr]:
        shape = st.sampled_from(shapes).flatmap(functools.cache(lambda s: _expr_shape(s, inner)))
        nodes = [_expr_node(kind, inner) for kind in EXPR_OPERANDS]
        return st.one_of(*nodes, shape, *([_calls(inner)] if functions else []))

    return st.recursive(leaves, grow, max_leaves=max_leaves)


def _comparisons(signals: Sequence[str], functions: bool = False) -> st.SearchStrategy[A.Formula]:
    ops = st.sampled_from(["<", "<=", ">", ">="])
    simple = st.builds(
        lambda name, op, num: A.Compare((A.Var(name), num), (op,)),
        st.sampled_from(list(signals)),
        ops,
        _numbers(),
    )
    linear = st.builds(
        lambda lhs, op, num: A.Compare((lhs, num), (op,)),
        expressions(signals, 3, functions),
        ops,
        _numbers(),
    )
    chain = st.builds(
        lambda lo, name, hi: A.Compare((lo, A.Var(name), hi), ("<", "<")),
        _numbers(),
        st.sampled_from(list(signals)),
        _numbers(),
    )
    if not functions:
        return st.one_of(simple, simple, linear, chain)
    called = st.builds(  # abs/min/max at the top: a function nested in `linear` is rare
        lambda call, op, num: A.Compare((call, num), (op,)),
        _calls(expressions(signals, 2, functions)),
        ops,
        _numbers(),
    )
    return st.one_of(simple, simple, linear, chain, called)


def _shape(
    shape: tuple[str, str, str],
    inner: st.SearchStrategy[A.Formula],
    comparisons: st.SearchStrategy[A.Formula],
    iv: st.SearchStrategy[A.Interval],
) -> st.SearchStrategy[A.Formula]:
    """op(child, other), op(other, child) or op(child), the child an operator of `kind`."""
    op, kind, side = shape
    child = comparisons if kind == "compare" else _build(kind, inner, inner, iv)
    if side == "arg":
        return _build(op, child, child, iv)
    left, right = (child, inner) if side == "left" else (inner, child)
    return _build(op, left, right, iv)


def shaped(
    shape: tuple[str, str, str],
    signals: Sequence[str] = ("x", "y"),
    atoms: Sequence[str] = (),
    max_bound: int = 4,
    max_leaves: int = 3,
) -> st.SearchStrategy[A.Formula]:
    """Formulas of one shape of SHAPES at the top, over random operands of up to `max_leaves`
    leaves each; an arithmetic shape is the left side of a comparison with a number."""
    if shape[0] in (*ARITHMETIC, "neg"):
        number = _numbers()
        expr = _expr_shape(shape, expressions(signals, max_leaves))
        return st.builds(lambda e, n: A.Compare((e, n), (">",)), expr, number)
    small = formulas(signals, atoms, max_leaves=max_leaves, max_bound=max_bound)
    return _shape(shape, small, _comparisons(signals), intervals(max_bound))


def formulas(
    signals: Sequence[str] = ("x", "y"),
    atoms: Sequence[str] = (),
    max_leaves: int = 6,
    max_bound: int = 4,
    temporal: bool = True,
    constants: bool = True,
    past: bool = True,
    functions: bool = True,
) -> st.SearchStrategy[A.Formula]:
    """Random formulas over comparisons of `signals` and bare `atoms`, in every shape of SHAPES:
    the Boolean operators, the future-time ones (unless `temporal` is false), the past-time ones
    O, H, S (bounded or not) with `past`, and abs/min/max in comparisons with `functions`.

    Equal arguments give the same strategy object: tests that draw from `formulas(...)` inside
    a composite would otherwise pay for a fresh recursive strategy on every example."""
    return _formulas(
        tuple(signals), tuple(atoms), max_leaves, max_bound, temporal, constants, past, functions
    )


@functools.lru_cache(maxsize=256)
def _formulas(
    signals: tuple[str, ...],
    atoms: tuple[str, ...],
    max_leaves: int,
    max_bound: int,
    temporal: bool,
    constants: bool,
    past: bool,
    functions: bool,
) -> st.SearchStrategy[A.Formula]:
    comparisons = _comparisons(signals, functions)
    leaf_options = [comparisons]
    if atoms:
        leaf_options.append(st.sampled_from(list(atoms)).map(A.Atom))
    if constants:
        leaf_options.append(st.booleans().map(A.Const))
    leaves = st.one_of(*leaf_options)
    kinds = [k for k in _NODES if (temporal or k not in FUTURE) and (past or k not in PAST)]
    shapes = [s for s in SHAPES if s[0] in kinds and (s[1] in kinds or s[1] == "compare")]
    iv = intervals(max_bound)

    def grow(inner: st.SearchStrategy[A.Formula]) -> st.SearchStrategy[A.Formula]:
        @functools.cache  # a strategy `flatmap` draws is validated once, not at every draw
        def make(s: tuple[str, str, str]) -> st.SearchStrategy[A.Formula]:
            return _shape(s, inner, comparisons, iv)

        shape = st.sampled_from(shapes).flatmap(make)
        return st.one_of(*(_build(kind, inner, inner, iv) for kind in kinds), shape)

    return st.recursive(leaves, grow, max_leaves=max_leaves)


def fragment_formulas(
    signals: Sequence[str] = ("x", "y"), max_horizon: int = 6, **kwargs: object
) -> st.SearchStrategy[A.Formula]:
    """Formulas of the compiler's fragment: F[0,H) phi or G[0,H) phi. phi has no past-time
    operator unless `past=True` is passed: the fragment accepts one only where it reads
    nothing before the window, which a random past operator rarely does."""
    kwargs.setdefault("past", False)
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
    return _traces(tuple(signals), min_length, max_length, lo, hi)


@functools.lru_cache(maxsize=256)
def _traces(
    signals: tuple[str, ...], min_length: int, max_length: int, lo: int, hi: int
) -> st.SearchStrategy[dict[str, np.ndarray]]:
    @functools.cache
    def build(n: int) -> st.SearchStrategy[dict[str, np.ndarray]]:
        column = st.lists(st.integers(lo, hi), min_size=n, max_size=n).map(
            lambda ks: np.asarray(ks, dtype=np.float64) / 4
        )
        return st.fixed_dictionaries({name: column for name in signals})

    return st.integers(min_length, max_length).flatmap(build)


def spec_texts(signals: Sequence[str] = ("x", "y"), max_specs: int = 3) -> st.SearchStrategy[str]:
    """Whole spec files: signal declarations, a predicate, and named fragment formulas (the
    predicate without temporal operators, past ones included: it is read inside phi)."""
    # built once: a recursive strategy costs far more to construct than to draw from
    preds = formulas(signals, temporal=False, max_leaves=3, past=False)
    bodies = fragment_formulas(signals, atoms=("P",), max_leaves=4)

    @st.composite
    def build(draw: st.DrawFn) -> str:
        pred = draw(preds)
        count = draw(st.integers(1, max_specs))
        lines = [f"# generated spec\nsignal {', '.join(signals)}", f"pred P := {to_text(pred)}"]
        for k in range(count):
            body = draw(bodies)
            lines.append(f"spec s{k} := {to_text(body)}")
        return "\n".join(lines) + "\n"

    return build()
