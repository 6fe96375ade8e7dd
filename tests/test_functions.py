"""abs(e), min(e1, e2), max(e1, e2) in expressions: syntax and located errors, semantics against
the reference, bounds by interval arithmetic (sound everywhere, exact on affine expressions),
and the plug-in emitter."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.compiler.bounds import expr_bounds, linear_form, rho_bounds
from stlc.compiler.emit import emit_plugin
from stlc.compiler.plugin import load_plugin, write_plugin
from stlc.errors import SpecSyntaxError
from stlc.semantics.api import satisfied_signal
from stlc.syntax import ast as A
from stlc.syntax.horizon import hrz
from stlc.syntax.parser import parse
from stlc.syntax.printer import to_text
from tests import reference as ref

# ---------------------------------------------------------------- syntax


def test_calls_parse_and_print():
    phi = parse("abs(x - 2) < 0.5 & max(x, y) > 1")
    left, right = phi.left, phi.right
    assert left.terms[0] == A.Call("abs", (A.BinOp("-", A.Var("x"), A.Num(2.0)),))
    assert right.terms[0] == A.Call("max", (A.Var("x"), A.Var("y")))
    for text in ["min(abs(x), -y) * 2 >= 1", "abs(abs(x)) < 1", "max(x + 1, y / 2) > 0"]:
        assert to_text(parse(text)) == text
        assert parse(to_text(parse(text))) == parse(text)
    # spans are not compared; the function's name is
    assert A.Call("abs", (A.Var("x"),), span=A.Span(1, 1)) == A.Call("abs", (A.Var("x"),))
    assert A.Call("abs", (A.Var("x"),)) != A.Call("min", (A.Var("x"), A.Var("x")))
    # function names are not keywords: a signal may be called max
    assert parse("max > 1") == A.Compare((A.Var("max"), A.Num(1.0)), (">",))
    with pytest.raises(ValueError, match="unknown function"):
        A.Call("sqrt", (A.Var("x"),))
    with pytest.raises(ValueError, match="takes 2 arguments"):
        A.Call("min", (A.Var("x"),))


@pytest.mark.parametrize(
    ("text", "message", "column"),
    [
        ("x + foo(x) > 1", "unknown function 'foo'", 5),
        ("abs(x, y) > 1", r"abs\(\) takes 1 argument, got 2 arguments", 1),
        ("1 < min(x) ", r"min\(\) takes 2 arguments, got 1 argument", 5),
        ("max() > 0", r"max\(\) takes 2 arguments, got 0 arguments", 1),
        ("abs(x > 1) > 0", "a formula cannot be used as a number", 5),
        ("abs(x) & y > 0", "an arithmetic expression is not a formula", 1),
    ],
)
def test_located_errors(text, message, column):
    with pytest.raises(SpecSyntaxError, match=message) as info:
        parse(text)
    assert (info.value.location.line, info.value.location.column) == (1, column)
    assert "^" in str(info.value)


def test_a_parenthesis_that_starts_a_line_is_not_a_call():
    text = "signal x, y\npred P := x > 0 & A\n(y > 1)\n"
    with pytest.raises(SpecSyntaxError, match="this '\\(' starts a line") as info:
        stlc.loads_spec(text)
    assert (info.value.location.line, info.value.location.column) == (3, 1)


# ---------------------------------------------------------------- semantics

X = [0.0, 1.0, 2.0, 3.0, 2.0]
Y = [1.0, -1.0, 0.5, 4.0, -2.0]


def test_golden():
    trace = {"x": X, "y": Y}
    assert stlc.robustness_signal("abs(x - 2) < 0.5", trace).tolist() == [
        -1.5,
        -0.5,
        0.5,
        -0.5,
        0.5,
    ]
    assert stlc.robustness_signal("max(x, y) > 1", trace).tolist() == [0, 0, 1, 3, 1]
    assert stlc.robustness_signal("min(x, y) >= 0", trace).tolist() == [0, -1, 0.5, 3, -2]
    assert satisfied_signal("abs(y) <= 1", trace).tolist() == [1, 1, 1, 0, 0]
    assert stlc.robustness("G[0,5) abs(y) < 5", trace) == 1.0


@st.composite
def formula_and_trace(draw):
    phi = draw(sst.formulas(("x", "y"), max_leaves=4, max_bound=3, functions=True))
    n = draw(st.integers(hrz(phi), hrz(phi) + 6))
    return phi, draw(sst.traces(("x", "y"), min_length=n, max_length=n))


@given(formula_and_trace())
def test_rho_and_sat_match_reference(case):
    phi, trace = case
    s, n = ref.hold(trace), len(trace["x"])
    assert stlc.robustness_signal(phi, trace).tolist() == [ref.rho(phi, s, t) for t in range(n)]
    assert satisfied_signal(phi, trace).tolist() == [ref.sat(phi, s, t) for t in range(n)]


# ---------------------------------------------------------------- bounds

RANGES = st.tuples(st.integers(-8, 8), st.integers(0, 8)).map(
    lambda p: (p[0] / 2, (p[0] + p[1]) / 2)
)


def _value(e, point):
    return ref.expr(e, lambda name, k: point[name], 0)


@given(
    sst.expressions(("x", "y", "z"), max_leaves=6, functions=True),
    st.fixed_dictionaries({"x": RANGES, "y": RANGES, "z": RANGES}),
    st.lists(st.tuples(*[st.floats(0, 1)] * 3), min_size=1, max_size=20),
)
def test_expression_bounds_are_sound(e, ranges, fractions):
    """Every value the expression takes over the ranges (corners, and points inside) lies
    within its bounds."""
    lo, hi = expr_bounds(e, ranges)
    corners = itertools.product(*[ranges[k] for k in "xyz"])
    inside = [
        [a + f * (b - a) for f, (a, b) in zip(fs, (ranges[k] for k in "xyz"), strict=True)]
        for fs in fractions
    ]
    for values in [*corners, *inside]:
        v = _value(e, dict(zip("xyz", values, strict=True)))
        tol = 1e-9 * max(1.0, abs(v))
        assert lo - tol <= v <= hi + tol, (to_text(e), ranges, values, v, (lo, hi))


@given(
    sst.expressions(("x", "y"), max_leaves=6),
    st.fixed_dictionaries({"x": RANGES, "y": RANGES}),
)
def test_affine_expression_bounds_are_tight(e, ranges):
    """An affine expression takes its bounds at corners of the ranges: the bounds are exact."""
    form = linear_form(e)
    if form is None:
        return
    lo, hi = expr_bounds(e, ranges)
    values = [_value(e, {"x": a, "y": b}) for a, b in itertools.product(ranges["x"], ranges["y"])]
    assert math.isclose(lo, min(values), abs_tol=1e-9) and math.isclose(
        hi, max(values), abs_tol=1e-9
    )


def test_bounds_by_hand():
    r = {"x": (-4.0, 4.0), "y": (0.0, 2.0), "z": (-4.0, 4.0)}
    table = [
        ("abs(x - 2) < 0.5", (-5.5, 0.5)),  # |x - 2| in [0, 6]
        ("abs(y + 1) > 0", (1.0, 3.0)),  # y + 1 >= 0: abs is the identity
        ("abs(y - 3) > 0", (1.0, 3.0)),  # y - 3 <= 0: abs flips it
        ("max(x, y) > 1", (-1.0, 3.0)),
        ("min(x, y) < 0", (-2.0, 4.0)),
        ("x - x > 0", (0.0, 0.0)),  # affine: exact, not [-8, 8]
        ("x + y - x > 0", (0.0, 2.0)),
        ("x < x + 1", (1.0, 1.0)),  # the margin is one affine expression
        ("x * y > 1", (-9.0, 7.0)),
        ("x / y > 0", (-math.inf, math.inf)),  # y may be 0
        ("2 * x + y <= 1", (-9.0, 9.0)),
        ("false U[0,2) z > 0", (-4.0, 4.0)),  # the term at t' = t is z alone
        ("false U[1,2) z > 0", (-math.inf, -math.inf)),
        ("true U[1,3) z > 0", (-4.0, 4.0)),
        ("x > 0 S z > 0", (-4.0, 4.0)),
        ("O[0,3) abs(x) > 1", (-1.0, 3.0)),
    ]
    for text, expected in table:
        assert rho_bounds(parse(text), r) == expected, text


# ---------------------------------------------------------------- compiler and plug-ins

SPEC = """
signal x in [0, 4], y in [-2, 2]
pred Near := abs(x - 2) < 0.5 & max(x, y) > 1
spec s := G[0,6) (Near | F[1,3) min(abs(y), x) > 1 | F[2,4) O[0,3) y > 0)
"""


def test_reward_and_plugin_agree_and_bounds_follow_the_functions(tmp_path):
    spec = stlc.loads_spec(SPEC)
    reward = stlc.compile_reward(spec, "2A", 2)
    assert (reward.rho_low, reward.rho_high) == (-1.0, 2.0)
    source = emit_plugin(reward)
    assert "np.minimum(np.abs(c[1]), c[0])" in source  # min(abs(y), x), signals by column
    plugin = load_plugin(write_plugin(reward, tmp_path / "s.py"))
    windows = np.random.default_rng(7).uniform([0, -2], [4, 2], (50, reward.tau, 2))
    assert np.array_equal(plugin.rho_delayed_batch(windows), reward.rho_delayed_batch(windows))
    assert np.array_equal(plugin.reward_batch(windows), reward.reward_batch(windows))
    assert np.array_equal(plugin.rb_batch(windows), reward.rb_batch(windows))


def test_a_batch_function_refuses_one_window_and_the_single_ones_take_it(tmp_path):
    reward = stlc.compile_reward(stlc.loads_spec(SPEC), "2A", 2)
    plugin = load_plugin(write_plugin(reward, tmp_path / "s.py"))
    window = np.random.default_rng(3).uniform([0, -2], [4, 2], (reward.tau, 2))
    for fn in (reward, plugin):
        for name in ("reward", "rb", "rho_delayed"):
            with pytest.raises(stlc.StlcError, match=r"3 axes \(n, TAU, len\(SIGNALS\)\)"):
                getattr(fn, f"{name}_batch")(window)
            one = getattr(fn, name)(window)
            assert one == getattr(fn, f"{name}_batch")(window[None])[0]
