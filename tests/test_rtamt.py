"""Differential test against rtamt's discrete-time offline monitor where conventions overlap.

rtamt intervals are closed ([a,b-1] for our [a,b)), its until is the same strict until as the
paper's, and it truncates windows at the end of the trace where stlc holds the last sample: the
values are compared only at instants whose whole horizon lies inside the trace. rtamt's `iff`
has a different robustness (-|a - b|), so `<->` is left out. Its past-time operators `once`,
`historically` and `since` truncate windows at the start of the trace where stlc holds the first
sample: values are compared from the first instant whose bounded past lies inside the trace,
and an unbounded operator over a formula that reads the future (whose values before the trace
rtamt never computes) is left out. `abs` is rtamt's; min and max are written with it.
"""

import math

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.syntax import ast as A
from stlc.syntax import horizon
from stlc.syntax.horizon import hrz
from stlc.syntax.parser import parse
from stlc.syntax.printer import number_text

rtamt = pytest.importorskip("rtamt")


def to_rtamt(phi: A.Formula) -> str:
    match phi:
        case A.Atom(name=n):
            return n
        case A.Compare(terms=terms, ops=ops):
            parts = [
                f"({_expr(a)} {op} {_expr(b)})"
                for op, a, b in zip(ops, terms, terms[1:], strict=False)
            ]
            return "(" + " and ".join(parts) + ")"
        case A.Not(arg=a):
            return f"(not {to_rtamt(a)})"
        case A.And(left=l, right=r):
            return f"({to_rtamt(l)} and {to_rtamt(r)})"
        case A.Or(left=l, right=r):
            return f"({to_rtamt(l)} or {to_rtamt(r)})"
        case A.Implies(left=l, right=r):
            return f"({to_rtamt(l)} implies {to_rtamt(r)})"
        case A.Eventually(interval=i, arg=a):
            return f"(eventually[{i.start},{i.end - 1}] {to_rtamt(a)})"
        case A.Always(interval=i, arg=a):
            return f"(always[{i.start},{i.end - 1}] {to_rtamt(a)})"
        case A.Until(interval=i, left=l, right=r):
            return f"({to_rtamt(l)} until[{i.start},{i.end - 1}] {to_rtamt(r)})"
        case A.Once(interval=i, arg=a) | A.Historically(interval=i, arg=a):
            word = "once" if isinstance(phi, A.Once) else "historically"
            return f"({word}{_closed(i)} {to_rtamt(a)})"
        case A.Since(interval=i, left=l, right=r):
            return f"({to_rtamt(l)} since{_closed(i)} {to_rtamt(r)})"
    raise ValueError(f"no rtamt counterpart for {phi!r}")


def _closed(interval: A.Interval | None) -> str:
    return "" if interval is None else f"[{interval.start},{interval.end - 1}]"


def _expr(e: A.Expr) -> str:
    match e:
        case A.Num(value=v):
            return number_text(v)
        case A.Var(name=n):
            return n
        case A.Neg(arg=a):
            return f"(0 - {_expr(a)})"
        case A.BinOp(op=op, left=l, right=r):
            return f"({_expr(l)} {op} {_expr(r)})"
        case A.Call(func="abs", args=(a,)):
            return f"abs({_expr(a)})"
        case A.Call(func=func, args=(a, b)):  # min or max, exact on quarter values
            sign = "-" if func == "min" else "+"
            return f"((({_expr(a)}) + ({_expr(b)}) {sign} abs(({_expr(a)}) - ({_expr(b)}))) / 2)"
    raise ValueError(e)


def rtamt_robustness(phi: A.Formula, trace: dict) -> list[float]:
    spec = rtamt.StlDiscreteTimeSpecification()
    for name in trace:
        spec.declare_var(name, "float")
    spec.spec = to_rtamt(phi)
    spec.parse()
    n = len(next(iter(trace.values())))
    data = {"time": list(range(n)), **{k: [float(v) for v in vals] for k, vals in trace.items()}}
    return [value for _, value in spec.evaluate(data)]


def _no_iff(phi: A.Formula) -> bool:
    return not any(isinstance(node, A.Iff) for node in A.walk(phi))


@given(  # no past: rtamt truncates the past where stlc holds it (the test below compares them)
    sst.formulas(("x", "y"), atoms=("x",), max_leaves=6, max_bound=4, constants=False, past=False),
    st.data(),
)
def test_rho_agrees_with_rtamt(phi, data):
    assume(_no_iff(phi))
    n = data.draw(st.integers(max(hrz(phi), 2), hrz(phi) + 10))  # rtamt fails on 1 sample
    trace = data.draw(sst.traces(("x", "y"), min_length=n, max_length=n))
    ours = stlc.robustness_signal(phi, trace)
    theirs = rtamt_robustness(phi, trace)
    for t in range(n - hrz(phi) + 1):
        assert math.isclose(ours[t], theirs[t], abs_tol=1e-9), (t, ours[t], theirs[t])


def test_case_studies_agree_with_rtamt():
    reach = stlc.load_spec("specs/reach.stl")["reach"].expanded
    cells = [(1, 1), (2, 2), (3, 3), (4, 4), (4, 4), (5, 5), (4, 4)] + [(3, 4)] * 6
    trace = {"x": [c[0] + 0.5 for c in cells], "y": [c[1] + 0.5 for c in cells]}
    assert stlc.robustness(reach, trace) == rtamt_robustness(reach, trace)[0]


def _rtamt_start(phi: A.Formula) -> int | None:
    """The first instant at which rtamt's truncated past agrees with stlc's held one, or None
    when an unbounded past-time operator reads a formula that reads the future."""
    for node in A.walk(phi):
        unbounded = isinstance(node, A.PAST_TYPES) and node.interval is None
        if unbounded and any(hrz(c) > 1 for c in A.children(node)):
            return None
    return horizon._depths(phi, 0)[id(phi)]


@given(
    sst.formulas(
        ("x", "y"),
        atoms=("x",),
        max_leaves=5,
        max_bound=4,
        constants=False,
        past=True,
        functions=True,
    ),
    st.data(),
)
def test_past_operators_and_functions_agree_with_rtamt(phi, data):
    start = _rtamt_start(phi)
    assume(_no_iff(phi) and start is not None)
    n = data.draw(st.integers(max(hrz(phi) + start, 2), hrz(phi) + start + 8))
    trace = data.draw(sst.traces(("x", "y"), min_length=n, max_length=n))
    ours = stlc.robustness_signal(phi, trace)
    theirs = rtamt_robustness(phi, trace)
    for t in range(start, n - hrz(phi) + 1):
        assert math.isclose(ours[t], theirs[t], abs_tol=1e-9), (t, ours[t], theirs[t])


def test_golden_past_operators_agree_with_rtamt():
    trace = {"x": [0.0, 1.0, 2.0, 3.0, 2.0, 1.0, 0.0], "y": [0.0] * 7}
    for text in ["O[0,3) x > 0", "x > 0 S x > 2", "x > 0.5 S[0,3) x > 1.5", "H x > 1"]:
        phi = parse(text)
        assert stlc.robustness_signal(phi, trace)[3:].tolist() == rtamt_robustness(phi, trace)[3:]
