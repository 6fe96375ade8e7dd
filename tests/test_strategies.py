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
    buffer and spends minutes on retries). Every example of a shape has the pair at its top,
    so a printer that gets the pair wrong fails on the first; the other three vary the
    operands (four examples, not eight: the shapes were a tenth of the suite's time)."""

    @settings(max_examples=4, deadline=None, database=None, suppress_health_check=list(HealthCheck))
    @given(sst.shaped(shape, atoms=("A", "B"), max_bound=20))
    def check(phi):
        assert shape in shapes(phi)
        assert parse(to_text(phi)) == phi, (shape, to_text(phi))

    check()


def test_formulas_mix_temporal_and_boolean_operators_in_an_ordinary_run():
    """The round-trip strategy of test_parser (the defaults, past-time operators included) and
    its future-only variant meet more than a fifth of the pairs within an ordinary run: U with
    a Boolean connective (a printer bug once hid in U over &), past-time operators among
    others, arithmetic. (Thresholds that 16 seeds out of 16 meet; every pair, exactly, is
    test_round_trip_of_every_shape's job.)"""
    met: set = set()

    @settings(max_examples=100, derandomize=True, database=None, deadline=None)
    @given(
        sst.formulas(("x", "y"), atoms=("A", "B"), max_leaves=12, max_bound=20, past=False),
        sst.formulas(("x", "y"), atoms=("A", "B"), max_leaves=12, max_bound=20),
    )
    def draw(phi, psi):
        met.update(shapes(phi) | shapes(psi))

    draw()
    assert len(met) > len(sst.SHAPES) // 5
    boolean = {"<->", "->", "|", "&"}
    assert any("U" in pair[:2] and boolean & set(pair[:2]) for pair in met)
    assert len([pair for pair in met if {"S", "O", "H"} & set(pair[:2])]) >= 5
    assert any(pair[0] in (*sst.ARITHMETIC, "neg") for pair in met)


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


def test_past_operators_and_functions_are_drawn_by_default_and_can_be_left_out():
    """By default past-time operators (O, H and S, bounded and unbounded) and functions, and
    they round trip; with past=False and functions=False none (monitors that lack them fuzz
    on). The defaults are the same strategy as asking for them."""
    assert sst.formulas() is sst.formulas(past=True, functions=True)
    seen: set = set()

    @settings(max_examples=100, derandomize=True, database=None, deadline=None)
    @given(sst.formulas(max_leaves=8, past=False, functions=False), sst.formulas(max_leaves=12))
    def check(plain, rich):
        for node in A.walk(plain):
            assert not isinstance(node, A.PAST_TYPES)
            for term in getattr(node, "terms", ()):
                assert not any(isinstance(e, A.Call) for e in A.walk_expr(term))
        for node in A.walk(rich):
            if isinstance(node, A.PAST_TYPES):
                seen.update((type(node).__name__, node.interval is None))
            if isinstance(node, A.Compare):
                for term in node.terms:
                    seen.update("call" for e in A.walk_expr(term) if isinstance(e, A.Call))
        assert parse(to_text(rich)) == rich

    check()
    assert {"Once", "Historically", "Since", True, False, "call"} <= seen


@pytest.mark.parametrize("shape", [("O", "compare", "arg"), ("H", "!", "arg"), ("S", "&", "left")])
def test_past_operators_are_bounded_or_not(shape):
    """Each past-time operator is drawn with an interval and without one (a third of the time:
    30 draws miss one side with probability below 1e-5)."""
    unbounded: set = set()

    @settings(max_examples=30, derandomize=True, database=None, deadline=None)
    @given(sst.shaped(shape))
    def check(phi):
        unbounded.add(phi.interval is None)

    check()
    assert unbounded == {True, False}


def test_fragment_formulas_have_no_past_operator_unless_asked():
    @settings(max_examples=50, derandomize=True, database=None, deadline=None)
    @given(sst.fragment_formulas(max_leaves=6))
    def check(phi):
        assert not any(isinstance(n, A.PAST_TYPES) for n in A.walk(phi))

    check()
