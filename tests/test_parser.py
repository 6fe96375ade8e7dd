"""Parser: golden parses for every construct, precedence, located errors, round trip, fuzz."""

import contextlib
import time

import lark
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stlc import strategies as sst
from stlc.errors import SpecSyntaxError, StlcError
from stlc.syntax import ast as A
from stlc.syntax import parser
from stlc.syntax.parser import MAX_BOUND, MAX_DEPTH, parse, parse_module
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


def _spine(phi, kind):
    """The operands of a left-nested chain of `kind`, counted without recursion."""
    count = 1
    while isinstance(phi, kind):
        count, phi = count + 1, phi.left
    return count


def _chain(op, n):
    return f" {op} ".join(f"p{k}" for k in range(n))


@pytest.mark.parametrize(("op", "kind"), [("&", A.And), ("|", A.Or)])
def test_long_flat_chains_are_one_level_and_parse_in_linear_time(op, kind):
    def best_of(runs, n):
        text = _chain(op, n)
        times = []
        for _ in range(runs):
            start = time.perf_counter()
            phi = parse(text)
            times.append(time.perf_counter() - start)
        return phi, min(times)

    small, baseline = best_of(3, 625)
    # two runs of the large chain: a busy machine only makes its best time larger, so the
    # assertion below fails no less often on a quadratic parser than with three runs
    phi, large = best_of(2, 5000)
    assert _spine(small, kind) == 625 and _spine(phi, kind) == 5000
    assert phi.right == A.Atom("p4999")
    # 8 times the operands: about 8 times the time when linear, 64 times when quadratic. The
    # ratio, not a time, is asserted, with a margin for a busy machine.
    assert large < 30 * baseline, f"8x the operands took {large / baseline:.1f}x the time"


def test_a_long_chain_of_the_keyword_and_is_one_level():
    phi = parse(_chain("and", 1000))  # the same chain as `&` (its time is measured above)
    assert _spine(phi, A.And) == 1000 and phi == parse(_chain("&", 1000))


DEEP = [
    ("!" * 5000 + "a", 1, 4701),  # the innermost node more than 300 levels deep
    ("F[0,1) " * 5000 + "a", 1, 32901),
    ("a & (" * 5000 + "a" + ")" * 5000, 1, 23503),  # a right operand is a level of its own
    ("a | (" * 5000 + "a" + ")" * 5000, 1, 23503),
    ("-" * 5000 + "x > 0", 1, 4701),  # arithmetic counts too
    ("x" + " - x" * 400 + " > 0", 1, 1),  # a chain of - is not a chain of & or |
    ("\n" * 3 + "!" * 400 + "a", 4, 101),
]


@pytest.mark.parametrize(("text", "line", "column"), DEEP)
def test_deep_nesting_is_a_located_error(text, line, column):
    with pytest.raises(SpecSyntaxError, match="nested too deeply") as info:
        parse(text, "deep.stl")
    err = info.value
    assert err.message == f"formula nested too deeply (more than {MAX_DEPTH} levels)"
    assert err.hint == "split it into named predicates (pred NAME := ...)"
    where = (err.location.filename, err.location.line, err.location.column)
    assert where == ("deep.stl", line, column)


def test_depth_limit_is_exact_and_parentheses_add_nothing():
    assert parse("(" * 5000 + "a" + ")" * 5000) == a
    assert _spine(parse("(" * 2000 + "a & b" + ") & c" * 2000), A.And) == 2002
    deepest = parse("!" * (MAX_DEPTH - 1) + "a")  # an atom is one level, each ! one more
    assert sum(isinstance(node, A.Not) for node in A.walk(deepest)) == MAX_DEPTH - 1
    with pytest.raises(SpecSyntaxError, match="nested too deeply"):
        parse("!" * MAX_DEPTH + "a")
    # a flat chain of 5000 conjuncts, each 298 levels deep, is 299 levels: fine
    assert parse(" & ".join(["!" * (MAX_DEPTH - 2) + "a"] * 20)).right == deepest.arg
    with pytest.raises(SpecSyntaxError, match="nested too deeply"):
        parse(" & ".join(["!" * (MAX_DEPTH - 1) + "a"] * 20))
    with pytest.raises(SpecSyntaxError, match="nested too deeply") as info:
        parse_module("pred P := " + "!" * 400 + "a\nspec s := F[0,2) P")
    assert info.value.location.line == 1


# ---------------------------------------------------------------- interval bounds


def test_interval_bounds_are_exact_integers():
    big = parse(f"F[0,{MAX_BOUND}) a").interval
    assert (big.start, big.end) == (0, MAX_BOUND)
    assert type(big.start) is int and type(big.end) is int
    closed = parse(f"G[{MAX_BOUND - 1},{MAX_BOUND}] a").interval
    assert (closed.start, closed.end) == (MAX_BOUND - 1, MAX_BOUND + 1)
    assert parse("F[007,010) a").interval == A.Interval(7, 10)
    assert parse("F[-0,2) a").interval == A.Interval(0, 2)
    assert parse("a U[0,3] b").interval == A.Interval(0, 4)


BOUND_ERRORS = [
    ("F[0,9007199254740993) a", 5, "interval bound 9007199254740993 is too large", "MAX_BOUND"),
    (f"F[0,{MAX_BOUND + 1}) a", 5, f"too large (at most {MAX_BOUND})", "count samples"),
    (f"F[{MAX_BOUND + 1},{MAX_BOUND + 2}] a", 3, "too large", ""),
    ("F[0," + "9" * 5000 + ") a", 5, "interval bound 999999999999999999999999 is", ""),
    ("a U[0,1" + "0" * 30 + ") b", 7, "too large", ""),
    ("F[0,3.0) a", 5, "interval bounds must be integers, got 3.0", "digits"),
    ("F[0,1e2) a", 5, "interval bounds must be integers, got 1e2", "digits"),
    ("F[0.5,2) a", 3, "interval bounds must be integers, got 0.5", "discrete"),
    ("F[0,1e99999999999999999999) a", 5, "must be integers", ""),
    ("F[-1e999,2) a", 3, "must be >= 0, got -1e999", ""),
    ("F[0,-inf) a", 6, "unexpected 'inf'", "a number"),
]


@pytest.mark.parametrize(("text", "column", "message", "hint"), BOUND_ERRORS)
def test_bad_interval_bounds_are_located(text, column, message, hint):
    with pytest.raises(SpecSyntaxError) as info:
        parse(text)
    assert message in info.value.message
    assert hint in info.value.hint
    assert (info.value.location.line, info.value.location.column) == (1, column)


def test_the_bound_limit_is_the_module_constant(monkeypatch):
    monkeypatch.setattr(parser, "MAX_BOUND", 10)
    assert parse("F[0,10] a").interval == A.Interval(0, 11)
    with pytest.raises(SpecSyntaxError, match=r"interval bound 11 is too large \(at most 10\)"):
        parse("F[0,11) a")


def test_signal_ranges_stay_floats():
    (s,) = parse_module("signal x in [-1.5, 2.5e1]").signals
    assert (s.low, s.high) == (-1.5, 25.0)
    for text, message in [
        ("signal x in [0, 1e999]", "number 1e999 is too large"),
        ("signal x in [-1e999, 0]", "number -1e999 is too large"),
        ("signal x in [0, inf]", "infinite bound"),
    ]:
        with pytest.raises(SpecSyntaxError, match=message):
            parse_module(text)


# ---------------------------------------------------------------- a line that starts with '-'


MINUS_ERRORS = [
    ("pred P := x > 0\n-x > 1", 2, 1, "pred 'P'"),
    ("spec s := x > 0\n-x > 1", 2, 1, "spec 's'"),
    ("signal x\nspec s := G[0,2) x\n    - 1 > 0", 3, 5, "spec 's'"),
    ("pred P := x > 0\nspec s := F[0,2) P # comment\n-x > 1", 3, 1, "spec 's'"),
    ("spec s := (b\n - c > 0) & d\n - 1 > 0", 3, 2, "spec 's'"),  # the one outside ( )
    ("pred P := (x > 0)\n-x > 1", 2, 1, "pred 'P'"),  # before "a formula cannot be a number"
    ("pred P := x\n-y\n-z > 0", 2, 1, "pred 'P'"),  # the first of them
]


@pytest.mark.parametrize(("text", "line", "column", "name"), MINUS_ERRORS)
def test_a_line_starting_with_minus_after_a_declaration(text, line, column, name):
    with pytest.raises(SpecSyntaxError) as info:
        parse_module(text, "spec.stl")
    err = info.value
    assert err.message == f"this '-' starts a line, so it continues the {name} above"
    assert "parenthesise" in err.hint
    assert (err.location.line, err.location.column) == (line, column)
    assert err.format().splitlines()[2].index("^") == column - 1 + 4


def test_formulas_broken_across_lines_still_parse():
    fa, fb = A.Eventually(I03, a), A.Eventually(I03, b)
    m = parse_module("spec s := F[0,3) a\n    & F[0,3) b\n    | c")
    assert m.definitions[0].body == A.Or(A.And(fa, fb), c)
    split = parse_module("spec s := G[0,3) (x\n   - y > 0)\nspec t := x -\n  y > 0")
    difference = A.Compare((A.BinOp("-", x, y), num(0)), (">",))
    assert [dd.body for dd in split.definitions] == [A.Always(I03, difference), difference]
    # a new formula starting with '-' is written in parentheses
    bare = parse_module("pred P := x > 0\n(-x > 1)").bare
    assert bare == A.Compare((A.Neg(x), num(1)), (">",))
    assert parse_module("pred P := x > 0\n(-x) > 1").bare == bare
    # a bare formula alone has nothing to be confused with: it is one formula
    assert parse("x > 0\n-x > 1") == A.Compare((x, A.BinOp("-", num(0), x), num(1)), (">", ">"))
    assert parse("a &\n -x > 1").right == A.Compare((A.Neg(x), num(1)), (">",))


# ---------------------------------------------------------------- lark stays inside


def test_lark_exceptions_never_escape():
    for text in ["x + 1", "F[0,inf) a", "F[3,1) a", "spec s := a\nb", "a @", "F[0,"]:
        with pytest.raises(SpecSyntaxError) as info:
            parse_module(text)
        assert type(info.value) is SpecSyntaxError
        assert not isinstance(info.value, lark.exceptions.LarkError)
        assert info.value.__cause__ is None and info.value.__suppress_context__


def test_source_lines_are_counted_like_lark():
    """A form feed is white space to the grammar, not a line break: the caret line is right."""
    text = "a\x0c& b @\r\nc"
    with pytest.raises(SpecSyntaxError) as info:
        parse_module(text)
    assert (info.value.location.line, info.value.location.column) == (1, 7)
    assert info.value.location.source_line == "a\x0c& b @"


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


@settings(max_examples=20)  # drawing a spec file is slow; its formulas round-trip above
@given(sst.spec_texts())
def test_generated_spec_texts_parse(text):
    module = parse_module(text)
    assert module.definitions


@pytest.mark.parametrize(
    ("line", "word", "keyword"),
    [
        ("spce s := x > 0", "spce", "spec"),
        ("sigal y", "sigal", "signal"),
        ("  prd A := x > 0", "prd", "pred"),
    ],
)
def test_a_misspelt_declaration_keyword_is_named_with_a_did_you_mean(line, word, keyword):
    with pytest.raises(SpecSyntaxError) as info:
        parser.parse_module(f"signal x\n{line}\nspec ok := x > 1\n", "f.stl")
    err = info.value
    assert err.message == f"unknown declaration '{word}'"
    assert err.hint == f"did you mean '{keyword}'?"
    assert (err.location.line, err.location.column) == (2, line.index(word) + 1)


def test_a_stray_token_after_a_declaration_is_not_taken_for_a_typo():
    with pytest.raises(SpecSyntaxError) as info:
        parser.parse_module("signal x\nspec s := x > 0 y\n", "f.stl")
    assert "declaration" not in info.value.message


def test_structure_is_remembered_per_formula_object_and_never_across_objects():
    from stlc.syntax import structure
    from stlc.syntax.horizon import hrz, past_depth
    from stlc.syntax.structure import postorder

    f = parse("G[0,5) (F[0,3) x > 0 & O[0,4) y > 1)")
    assert postorder(f) is postorder(f)  # walked once
    assert (hrz(f), past_depth(f)) == (5 + 2, 3)
    # more formulas than the cache holds: each keeps its own values, whatever ids are reused
    for width in range(2, structure.CACHE_SIZE + 40):
        g = parse(f"F[0,{width}) x > 0")
        assert hrz(g) == width and past_depth(g) == 0 and len(postorder(g)) == 2
    assert hrz(f) == 7 and postorder(f)[-1] is f
