"""Parser: golden parses for every construct, precedence, located errors, round trip, fuzz."""

import contextlib

import pytest
from hypothesis import given
from hypothesis import strategies as st

from stlc import strategies as sst
from stlc.errors import SpecSyntaxError, StlcError
from stlc.syntax import ast as A
from stlc.syntax.parser import MAX_DEPTH, parse, parse_module
from stlc.syntax.printer import to_text

a, b, c, d = (A.Atom(n) for n in "abcd")
x, y = A.Var("x"), A.Var("y")
I03, I0_12 = A.Interval(0, 3), A.Interval(0, 12)


def num(v):
    return A.Num(float(v))


GOLDEN = [
    ("a", a),
    ("true", A.Const(True)),
    ("false", A.Const(False)),
    ("x > 3", A.Compare((x, num(3)), (">",))),
    ("x >= 0.5", A.Compare((x, num(0.5)), (">=",))),
    ("x < -1", A.Compare((x, A.Neg(num(1))), ("<",))),
    ("x <= 1e3", A.Compare((x, num(1000)), ("<=",))),
    ("3 < x < 6", A.Compare((num(3), x, num(6)), ("<", "<"))),
    (
        "2*x - y + 1 <= 0",
        A.Compare(
            (A.BinOp("+", A.BinOp("-", A.BinOp("*", num(2), x), y), num(1)), num(0)), ("<=",)
        ),
    ),
    ("(x + 1) / 2 > y", A.Compare((A.BinOp("/", A.BinOp("+", x, num(1)), num(2)), y), (">",))),
    ("!a", A.Not(a)),
    ("not a", A.Not(a)),
    ("a & b", A.And(a, b)),
    ("a and b", A.And(a, b)),
    ("a | b", A.Or(a, b)),
    ("a or b", A.Or(a, b)),
    ("a -> b", A.Implies(a, b)),
    ("a implies b", A.Implies(a, b)),
    ("a <-> b", A.Iff(a, b)),
    ("a iff b", A.Iff(a, b)),
    ("F[0,3) a", A.Eventually(I03, a)),
    ("eventually[0,3) a", A.Eventually(I03, a)),
    ("G[0,3) a", A.Always(I03, a)),
    ("always[0,2] a", A.Always(I03, a)),
    ("a U[1,4) b", A.Until(A.Interval(1, 4), a, b)),
    ("a until[1,3] b", A.Until(A.Interval(1, 4), a, b)),
    # precedence: unary temporal operators bind like negation
    ("F[0,3) a & F[0,3) b", A.And(A.Eventually(I03, a), A.Eventually(I03, b))),
    (
        "G[0,12)(F[0,3) A & F[0,3) B)",
        A.Always(I0_12, A.And(A.Eventually(I03, A.Atom("A")), A.Eventually(I03, A.Atom("B")))),
    ),
    ("!a & b", A.And(A.Not(a), b)),
    ("a & b | c", A.Or(A.And(a, b), c)),
    ("a | b & c", A.Or(a, A.And(b, c))),
    ("a -> b -> c", A.Implies(a, A.Implies(b, c))),
    ("a | b -> c", A.Implies(A.Or(a, b), c)),
    ("a <-> b -> c", A.Iff(a, A.Implies(b, c))),
    ("a <-> b <-> c", A.Iff(A.Iff(a, b), c)),
    ("a & b & c", A.And(A.And(a, b), c)),
    ("a U[0,3) b & c", A.And(A.Until(I03, a, b), c)),
    ("a U[0,3) b U[0,3) c", A.Until(I03, a, A.Until(I03, b, c))),
    ("F[0,3) a U[0,3) b", A.Until(I03, A.Eventually(I03, a), b)),
    ("!x > 1", A.Not(A.Compare((x, num(1)), (">",)))),
    ("((a))", a),
    ("a # a comment\n & b", A.And(a, b)),
]


@pytest.mark.parametrize(("text", "expected"), GOLDEN)
def test_golden_parse(text, expected):
    assert parse(text) == expected


@pytest.mark.parametrize(("text", "_"), GOLDEN)
def test_golden_round_trip(text, _):
    phi = parse(text)
    assert parse(to_text(phi)) == phi


def test_module_with_declarations():
    m = parse_module(
        "signal x in [0, 6], y\npred A := 1 < x < 2  # region\n"
        "spec s := G[0,3) A\nspec t := F[0,2) A\n"
    )
    assert [(s.name, s.low, s.high) for s in m.signals] == [("x", 0.0, 6.0), ("y", None, None)]
    assert [(dd.kind, dd.name) for dd in m.definitions] == [
        ("pred", "A"),
        ("spec", "s"),
        ("spec", "t"),
    ]
    assert m.bare is None
    assert m.definitions[1].span.line == 3


def test_spans_point_at_the_source():
    phi = parse("a &\n  F[0,3) b")
    assert phi.span == A.Span(1, 3)  # binary operators are located at the operator
    assert phi.right.span == A.Span(2, 3)
    assert phi.right.arg.span == A.Span(2, 10)


def test_spans_do_not_affect_equality():
    assert parse("a & b") == parse("  a   &   b")
    assert hash(parse("a & b")) == hash(A.And(a, b))


ERRORS = [
    ("F[0,3) (x > ", 1, 12, "unexpected end of input", "expected a name"),
    ("a & & b", 1, 5, "unexpected '&'", "expected"),
    ("a @ b", 1, 3, "unexpected character '@'", ""),
    ("F a", 1, 1, "unbounded 'F'", "F[0,10)"),
    ("G a", 1, 1, "unbounded 'G'", ""),
    ("a U b", 1, 3, "unbounded 'U'", ""),
    ("F[0,inf) a", 1, 5, "infinite bound", ""),
    ("F[3,1) a", 1, 2, "empty interval [3,1)", ""),
    ("F[2,2) a", 1, 2, "empty interval", ""),
    ("F[0,1.5) a", 1, 5, "must be integers, got 1.5", "discrete"),
    ("F[-1,3) a", 1, 3, "must be >= 0", ""),
    ("x + 1", 1, 1, "arithmetic expression is not a formula", "compare"),
    ("3", 1, 1, "a number is not a formula", ""),
    ("(a & b) > 3", 1, 4, "a formula cannot be used as a number", ""),
    ("true + 1 > 0", 1, 1, "'true' cannot be used as a number", ""),
    ("spec s := a\nb", 2, 1, "bare formula cannot stand beside named specs", ""),
    ("signal x in [3, 1]", 1, 8, "low <= high", ""),
    ("spec := a", 1, 6, "unexpected ':='", "a name"),
    ("a &\n\n  (b |", 3, 7, "unexpected end of input", ""),
    ("x > 1e999", 1, 5, "too large", ""),
]


@pytest.mark.parametrize(("text", "line", "column", "message", "hint"), ERRORS)
def test_syntax_errors_are_located(text, line, column, message, hint):
    with pytest.raises(SpecSyntaxError) as info:
        parse_module(text, "spec.stl")
    err = info.value
    assert (err.location.line, err.location.column) == (line, column), err.format()
    assert message in err.message
    assert hint in err.hint
    shown = err.format()
    assert shown.startswith(f"spec.stl:{line}:{column}: error: ")
    assert shown.splitlines()[2].index("^") == column - 1 + 4


def test_parse_rejects_declarations():
    with pytest.raises(SpecSyntaxError, match="single formula"):
        parse("signal x\nspec s := x > 1")


def test_deep_nesting_is_a_clear_error_or_works():
    deep_parens = "(" * 5000 + "a" + ")" * 5000
    assert parse(deep_parens) == a  # parentheses alone add no depth
    for text in ("!" * 5000 + "a", " & ".join(["a"] * 5000), "F[0,1) " * 3000 + "a"):
        with pytest.raises(SpecSyntaxError, match="nested too deeply"):
            parse(text)
    ok = "!" * (MAX_DEPTH - 1) + "a"
    assert A.depth(parse(ok)) == MAX_DEPTH


def test_long_lines_are_shown_around_the_caret():
    text = "a & " * 200 + "@"
    with pytest.raises(SpecSyntaxError) as info:
        parse(text)
    source, caret = info.value.format().splitlines()[1:3]
    assert len(source) < 120
    assert source[caret.index("^")] == "@"


@given(sst.formulas(("x", "y"), atoms=("A", "B"), max_leaves=12, max_bound=20))
def test_round_trip_property(phi):
    assert parse(to_text(phi)) == phi


@given(st.text(alphabet="FGU!&|()[],.<>=-+*/ xyAB0123456789ntrufalse\n#", max_size=60))
def test_parser_fuzz_only_raises_stlc_errors(text):
    with contextlib.suppress(StlcError):  # anything else escaping fails the test
        parse_module(text)


@given(st.text(max_size=40))
def test_parser_fuzz_arbitrary_unicode(text):
    with contextlib.suppress(StlcError):  # anything else escaping fails the test
        parse_module(text)


@given(sst.spec_texts())
def test_generated_spec_texts_parse(text):
    module = parse_module(text)
    assert module.definitions
