"""stlc.strategies: the generated formulas reach every pair of precedence levels on both sides,
and the printer's round trip holds on each of them.

A printer bug that drops the parentheses of one pair, e.g. `a U[0,2) (b & c)` printed as
`a U[0,2) b & c`, fails `test_round_trip_of_every_shape` for that pair, whatever the seed.
"""

import pytest
from hypothesis import HealthCheck, given, settings

from stlc import strategies as sst
from stlc.syntax import ast as A
from stlc.syntax.parser import parse
from stlc.syntax.printer import to_text
from tests import reference as ref

_KIND = {
    A.Iff: "<->",
    A.Implies: "->",
    A.Or: "|",
    A.And: "&",
    A.Until: "U",
    A.Not: "!",
    A.Eventually: "F",
    A.Always: "G",
    A.Since: "S",
    A.Once: "O",
    A.Historically: "H",
    A.Compare: "compare",
    A.Neg: "neg",
}


def _kind(node):
    if isinstance(node, A.BinOp):
        return node.op
    return _KIND.get(type(node))


def shapes(phi):
    """The (operator, operand kind, side) triples of SHAPES that occur in a formula."""
    found = set()
    stack = [phi]
    while stack:
        node = stack.pop()
        match node:
            case A.Not(arg=arg) | A.Temporal(arg=arg) | A.PastTemporal(arg=arg) | A.Neg(arg=arg):
                pairs = [(arg, "arg")]
            case A.Compare(terms=terms):
                pairs = [(term, None) for term in terms]
            case A.Binary() | A.Until() | A.Since() | A.BinOp():
                pairs = [(node.left, "left"), (node.right, "right")]
            case _:
                pairs = []
        for child, side in pairs:
            if side is not None and _kind(child) is not None:
                found.add((_kind(node), _kind(child), side))
            stack.append(child)
    return found


def test_shapes_are_every_operator_pair():
    binary, prefix = len(sst.BINARY), len(sst.PREFIX)
    operands, arithmetic = len(sst.OPERANDS), len(sst.EXPR_OPERANDS)
    expected = (2 * binary + prefix) * operands + (2 * len(sst.ARITHMETIC) + 1) * arithmetic
    assert len(set(sst.SHAPES)) == len(sst.SHAPES) == expected == 249
    assert ("U", "&", "right") in sst.SHAPES and ("&", "U", "left") in sst.SHAPES
    assert ("S", "U", "left") in sst.SHAPES and ("O", "S", "arg") in sst.SHAPES
    x, y = A.Var("x"), A.Var("y")
    phi = parse("a U[0,2) (b & c) | !(x - (y + 1) > 0)")
    assert shapes(phi) == {
        ("|", "U", "left"),
        ("|", "!", "right"),
        ("U", "&", "right"),
        ("!", "compare", "arg"),
        ("-", "+", "right"),
    }
    assert shapes(A.Compare((A.Neg(A.BinOp("*", x, y)), x), (">",))) == {("neg", "*", "arg")}


@pytest.mark.parametrize("shape", sst.SHAPES, ids=" ".join)
def test_round_trip_of_every_shape(shape):
    """Every pair of precedence levels, both sides, is checked in every run, not only in a lucky
    one: one small property per shape (one tuple of all 162 strategies overruns Hypothesis's
    buffer and spends minutes on retries)."""

    @settings(max_examples=8, deadline=None, database=None, suppress_health_check=list(HealthCheck))
    @given(sst.shaped(shape, atoms=("A", "B"), max_bound=20))
    def check(phi):
        assert shape in shapes(phi)
        assert parse(to_text(phi)) == phi, (shape, to_text(phi))

    check()


def test_formulas_meet_the_shapes_that_escaped_before():
    """The round-trip strategy of test_parser now meets U over & (a printer bug once hid there)
    and many other pairs within an ordinary run."""
    met: set = set()

    @settings(max_examples=300, derandomize=True, database=None, deadline=None)
    @given(
        sst.formulas(("x", "y"), atoms=("A", "B"), max_leaves=12, max_bound=20),
        sst.formulas(("x", "y"), atoms=("A", "B"), max_leaves=12, max_bound=20, past=True),
    )
    def draw(phi, psi):
        met.update(shapes(phi) | shapes(psi))

    draw()
    assert {("U", "&", "right"), ("&", "U", "left"), ("U", "U", "left")} <= met
    assert len(met) > len(sst.SHAPES) // 2


def test_formulas_without_temporal_operators_have_none():
    @settings(max_examples=100, derandomize=True, database=None, deadline=None)
    @given(sst.formulas(temporal=False, max_leaves=8))
    def check(phi):
        assert not any(isinstance(n, A.Eventually | A.Always | A.Until) for n in A.walk(phi))

    check()


def test_divisions_are_by_nonzero_powers_of_two():
    @settings(max_examples=300, deadline=None, database=None, derandomize=True)
    @given(sst.expressions(("x", "y"), max_leaves=6))
    def check(e):
        for node in A.walk_expr(e):
            if isinstance(node, A.BinOp) and node.op == "/":
                assert not any(isinstance(n, A.Var) for n in A.walk_expr(node.right))
                value = abs(ref.expr(node.right, lambda name, k: 0.0, 0))  # numbers only
                assert value > 0 and value.hex().startswith("0x1.0000000000000p")

    check()


def test_past_operators_and_functions_are_opt_in():
    """By default no past-time operator and no function (monitors that lack them can fuzz on);
    with past= and functions= both, bounded and unbounded, and they round trip."""
    seen: set = set()

    @settings(max_examples=400, derandomize=True, database=None, deadline=None)
    @given(sst.formulas(max_leaves=8), sst.formulas(max_leaves=12, past=True, functions=True))
    def check(plain, rich):
        nodes = [*A.walk(plain)]
        assert not any(isinstance(n, A.PAST_TYPES) for n in nodes)
        for node in A.walk(rich):
            if isinstance(node, A.PAST_TYPES):
                seen.add((type(node).__name__, node.interval is None))
            if isinstance(node, A.Compare):
                for term in node.terms:
                    seen.update(e.func for e in A.walk_expr(term) if isinstance(e, A.Call))
        assert parse(to_text(rich)) == rich

    check()
    kinds = {(k, unbounded) for k in ("Once", "Historically", "Since") for unbounded in (0, 1)}
    assert kinds | {"abs", "min", "max"} <= seen
