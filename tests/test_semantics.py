"""Semantics: golden tables by hand, the literal reference, laws, and brute-force definitions."""

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.errors import StlcError, TraceError
from stlc.semantics.api import satisfied_signal
from stlc.syntax import ast as A
from stlc.syntax.horizon import hrz
from tests import reference as ref

X = {"x": np.array([3, 1, 4, 1, 5, 9, 2, 6], dtype=float)}  # rho(x > 2) = [1,-1,2,-1,3,7,0,4]

GOLDEN = [
    ("x > 2", [1, -1, 2, -1, 3, 7, 0, 4]),
    ("x < 2", [-1, 1, -2, 1, -3, -7, 0, -4]),
    ("!(x > 2)", [-1, 1, -2, 1, -3, -7, 0, -4]),
    ("F[0,2) x > 2", [1, 2, 2, 3, 7, 7, 4, 4]),
    ("G[0,2) x > 2", [-1, -1, -1, -1, 3, 0, 0, 4]),
    ("F[1,3) x > 2", [2, 2, 3, 7, 7, 4, 4, 4]),
    ("G[2,5) x > 2", [-1, -1, 0, 0, 0, 4, 4, 4]),
    ("G[2,4] x > 2", [-1, -1, 0, 0, 0, 4, 4, 4]),  # closed: same as [2,5)
    ("(x > 0) U[1,3) (x > 4)", [0, 0, 1, 1, 5, 2, 2, 2]),
    ("x > 2 & x < 5", [1, -1, 1, -1, 0, -4, 0, -1]),
    ("x > 2 | x < 5", [2, 4, 2, 4, 3, 7, 3, 4]),
    ("x > 2 -> x > 4", [-1, 1, 0, 1, 1, 5, 0, 2]),
    ("2 < x < 5", [1, -1, 1, -1, 0, -4, 0, -1]),
    ("2 * x - 1 > 5", [0, -4, 2, -4, 4, 12, -2, 6]),
    ("true", [math.inf] * 8),
    ("false", [-math.inf] * 8),
    # rows for what only the properties caught. Over X:
    #   a = rho(x > 2) = x - 2 = [1, -1, 2, -1, 3, 7, 0, 4]
    #   b = rho(x < 5) = 5 - x = [2, 4, 1, 4, 0, -4, 3, -1]
    #   c = rho(x > 4) = x - 4 = [-1, -3, 0, -3, 1, 5, -2, 2]
    #   d = rho(x > 5) = x - 5 = [-2, -4, -1, -4, 0, 4, -3, 1]
    #   e = rho(x < 2) = 2 - x = [-1, 1, -2, 1, -3, -7, 0, -4]
    # the >= margin is lhs - rhs like >, the <= margin rhs - lhs like <
    ("x >= 2", [1, -1, 2, -1, 3, 7, 0, 4]),
    ("x <= 2", [-1, 1, -2, 1, -3, -7, 0, -4]),
    ("5 >= x", [2, 4, 1, 4, 0, -4, 3, -1]),  # = b
    # iff = max(min(p, q), min(-p, -q)); with p = a, q = b:
    #   t0 max(min(1, 2), min(-1, -2)) = 1   t1 max(-1, -4) = -1   t2 max(1, -2) = 1
    #   t4 max(min(3, 0), min(-3, 0)) = 0    t5 max(-4, -7) = -4   t7 max(-1, -4) = -1
    ("x > 2 <-> x < 5", [1, -1, 1, -1, 0, -4, 0, -1]),
    # here both sides are often false, so min(-p, -q) decides; with p = d, q = e:
    #   t0 max(min(-2, -1), min(2, 1)) = 1   t1 max(-4, min(4, -1)) = -1   t2 max(-2, 1) = 1
    #   t4 max(min(0, -3), min(0, 3)) = 0    t5 max(-7, min(-4, 7)) = -4   t7 max(-4, -1) = -1
    ("x > 5 <-> x < 2", [1, -1, 1, -1, 0, -4, 0, -1]),
    # l U[s,e) r = max over t' in [t+s, t+e) of min(r(t'), min of l over [t, t')): strict, the
    # left side is not needed at t' itself. l = b, r = c, [0,3):
    #   t0 max(c0=-1, min(c1=-3, b0), min(c2=0, b0..b1=2)) = 0
    #   t2 max(c2=0, min(c3=-3, b2), min(c4=1, b2..b3=1)) = 1
    #   t5 max(c5=5, ...) = 5: x = 9 fails x < 5, but the left side is not read at t' = t
    #   t6 max(c6=-2, min(c7=2, b6=3), min(c7=2 held, b6..b7=-1)) = 2
    ("(x < 5) U[0,3) (x > 4)", [0, 0, 1, 1, 1, 5, 2, 2]),
    # with s = 2 the left side must hold from t on, not from t + 2:
    #   t1 max(min(c3=-3, ...), min(c4=1, b1..b3=1)) = 1
    #   t2 max(min(c4=1, b2..b3=1), min(c5=5, b2..b4=0)) = 1
    #   t4 max(min(c6=-2, b4..b5=-4), min(c7=2, b4..b6=-4)) = -4: b5 = -4 blocks c7
    #   t6 max(min(c8=2 held, b6..b7=-1), min(c9=2, b6..b8=-1)) = -1
    ("(x < 5) U[2,4) (x > 4)", [0, 1, 1, 0, -4, -4, -1, -1]),
    # a window of 4 is joined from two of 2: the second half's left side is b over [t+2, t')
    # and the first half's must cover b(t), b(t+1). With r = rho(x > 8) = [-5,-7,-4,-7,-3,1,-6,-2]:
    #   t3 max(r3=-7, min(r4=-3, b3=4), min(r5=1, b3..b4=0), min(r6=-6, ...)) = 0, not 1
    #   t2 max(r2=-4, min(r3, b2), min(r4=-3, b2..b3=1), min(r5=1, b2..b4=0)) = 0
    ("(x < 5) U[0,4) (x > 8)", [-4, -3, 0, 0, 0, 1, -2, -2]),
]


@pytest.mark.parametrize(("text", "expected"), GOLDEN)
def test_golden_rho(text, expected):
    assert stlc.robustness_signal(text, X).tolist() == expected


# the Boolean semantics by hand, where it differs from the sign of rho. X holds
# x = 2 at t6, where x > 2 is false but x >= 2 true (rho = 0 for both).
GOLDEN_SAT = [
    ("x > 2", [1, 0, 1, 0, 1, 1, 0, 1]),
    ("x >= 2", [1, 0, 1, 0, 1, 1, 1, 1]),  # holds at equality (t6)
    ("x <= 2", [0, 1, 0, 1, 0, 0, 1, 0]),
    ("!(x > 2)", [0, 1, 0, 1, 0, 0, 1, 0]),  # not (x > 2) holds at x = 2, though rho = -0
    ("!(x >= 2)", [0, 1, 0, 1, 0, 0, 0, 0]),
    ("!!(x > 2)", [1, 0, 1, 0, 1, 1, 0, 1]),
    ("!(x > 2 & x < 5)", [0, 1, 0, 1, 1, 1, 1, 1]),  # t4: x = 5 fails x < 5; t6 fails x > 2
    ("!F[0,2) (x > 4)", [1, 1, 1, 0, 0, 0, 0, 0]),  # x > 4 at t4 (x = 5) first
    # iff is true where both sides agree: both true at t0, t2; both false at none here
    ("x > 2 <-> x < 5", [1, 0, 1, 0, 0, 0, 0, 0]),
    ("x > 5 <-> x < 2", [1, 0, 1, 0, 1, 0, 1, 0]),  # both false at t0, t2, t4 (x = 5), t6
    ("x > 2 <-> x >= 2", [1, 1, 1, 1, 1, 1, 0, 1]),  # they disagree only at x = 2
    ("!(x > 2) <-> x >= 2", [0, 0, 0, 0, 0, 0, 1, 0]),
    # strict until: at t5 (x = 9) x > 4 holds at t' = t, so x < 5 is not needed
    ("(x < 5) U[0,3) (x > 4)", [0, 0, 1, 1, 1, 1, 1, 1]),
    ("(x < 5) U[2,4) (x > 4)", [0, 1, 1, 0, 0, 0, 0, 0]),
    ("(x < 5) U[0,4) (x > 8)", [0, 0, 0, 0, 0, 1, 0, 0]),  # x = 5 at t4 blocks t2..t4
]


@pytest.mark.parametrize(("text", "expected"), GOLDEN_SAT)
def test_golden_sat(text, expected):
    assert satisfied_signal(text, X).astype(int).tolist() == expected


def test_golden_boolean_and_temporal_robustness():
    # chi(x > 2) = [+, -, +, -, +, +, -, +]
    assert satisfied_signal("x > 2", X).tolist() == [1, 0, 1, 0, 1, 1, 0, 1]
    left = [stlc.temporal_robustness("x > 2", X, t) for t in range(8)]
    right = [stlc.temporal_robustness("x > 2", X, t, side="right") for t in range(8)]
    assert left == [math.inf, 0, 0, 0, 0, 1, 0, 0]
    assert right == [0, 0, 0, 0, 1, 0, 0, math.inf]
    capped = [stlc.temporal_robustness("x > 2", X, t, max_shift=3) for t in range(2)]
    assert capped == [3, 0]
    first = [stlc.temporal_robustness("x > 2", X, t, variant="first_change") for t in range(8)]
    assert first == [1, -1, 1, -1, 1, 2, -1, 1]  # zero padding makes x_{-1} = 0 < 2


def test_non_strict_comparison_holds_at_equality():
    tr = {"x": np.array([2.0, 2.0])}
    assert stlc.robustness("x >= 2", tr) == 0
    assert stlc.satisfied("x >= 2", tr)
    assert not stlc.satisfied("x > 2", tr)


def test_golden_delayed_robustness():
    assert stlc.delayed_robustness("F[0,2) x > 2", X, 2) == 1  # rho at t = -2, -1, 0: 1, 1, 1
    assert stlc.delayed_robustness("F[0,2) x > 2", X, 2, t=3) == 2  # rho at 1, 2, 3: 2, 2, 3
    assert stlc.delayed_robustness("x > 2", X, 0, t=4) == 3


# ---------------------------------------------------------------- the paper's case studies

REACH = stlc.load_spec("specs/reach.stl")["reach"]
PATROL = stlc.load_spec("specs/patrol.stl")["patrol"]


def _path(cells):
    return {"x": np.array([c[0] + 0.5 for c in cells]), "y": np.array([c[1] + 0.5 for c in cells])}


def test_reach_goal_at_step_3_and_stay():
    # Goal rho: s0 -1.5, s1 -1.5, s2 -0.5, s3 0.5, then 1.5 at the centre (4.5, 4.5)
    tr = _path([(1, 1), (2, 1), (2, 2), (3, 3)] + [(4, 4)] * 9)
    assert stlc.robustness(REACH, tr) == 1.5
    assert stlc.satisfied(REACH, tr)
    # delayed by d the goal window at t'' >= 3 must start by t'' = 11 - d: d <= 8
    assert stlc.temporal_robustness(REACH, tr) == 8
    assert stlc.temporal_robustness(REACH, tr, variant="first_change") == 9
    assert stlc.temporal_robustness(REACH, tr, side="right") == math.inf
    assert stlc.delayed_robustness(REACH, tr, 2) == 1.5


def test_reach_never_arriving_violates():
    tr = _path([(1, 1)] * 13)
    assert stlc.robustness(REACH, tr) == -1.5
    assert stlc.temporal_robustness(REACH, tr) == -math.inf


def test_patrol_alternating_b_and_a():
    tr = _path([(2, 2) if k % 2 == 0 else (1, 3) for k in range(14)])
    assert stlc.robustness(PATROL, tr) == 0.5
    # delay 1: B B A B ... still patrols; delay 2: B B B A ... the first window misses A
    assert stlc.temporal_robustness(PATROL, tr) == 1
    assert stlc.temporal_robustness(PATROL, tr, side="right") == 1
    assert stlc.delayed_robustness(PATROL, tr, 1) == 0.5


def test_patrol_staying_at_b_violates():
    tr = _path([(2, 2)] * 14)
    # A's rho at (2.5, 2.5) is min(1.5, -0.5, -0.5, 1.5) = -0.5
    assert stlc.robustness(PATROL, tr) == -0.5
    assert stlc.temporal_robustness(PATROL, tr) == -math.inf


# ---------------------------------------------------------------- against the reference


@st.composite
def formula_and_trace(draw, max_leaves=6, max_bound=4, extra=12):
    # future-time formulas: the past-time operators have their own reference tests (test_past)
    phi = draw(
        sst.formulas(
            ("x", "y"), atoms=("x",), max_leaves=max_leaves, max_bound=max_bound, past=False
        )
    )
    n = draw(st.integers(hrz(phi), hrz(phi) + extra))
    trace = draw(sst.traces(("x", "y"), min_length=n, max_length=n))
    return phi, trace


@given(formula_and_trace())
def test_rho_and_sat_match_reference(case):
    phi, trace = case
    s = ref.hold(trace)
    n = len(trace["x"])
    assert stlc.robustness_signal(phi, trace).tolist() == [ref.rho(phi, s, t) for t in range(n)]
    assert satisfied_signal(phi, trace).tolist() == [ref.sat(phi, s, t) for t in range(n)]


@given(formula_and_trace(max_leaves=4, max_bound=3, extra=6), st.sampled_from(["left", "right"]))
def test_theta_matches_reference(case, side):
    phi, trace = case
    s, z = ref.hold(trace), ref.zero_padded(trace)
    n, h = len(trace["x"]), hrz(phi)
    for t in range(n - h + 1):
        limit = t + h + 1 if side == "left" else n - t + 1
        assert stlc.temporal_robustness(phi, trace, t, side=side) == ref.theta(
            phi, s, t, side, limit
        )
        fc = stlc.temporal_robustness(phi, trace, t, side=side, variant="first_change")
        assert fc == ref.first_change(phi, z, t, side, limit + h + 1)


@given(formula_and_trace(max_leaves=4, extra=6), st.integers(0, 4))
def test_theta_left_is_the_largest_delay_that_keeps_the_verdict(case, k):
    """Brute force: |theta-| >= k exactly when chi is unchanged for every delay 0..k."""
    phi, trace = case
    n = len(trace["x"])
    assume(k <= n)
    verdict = stlc.satisfied(phi, trace)
    kept = all(stlc.satisfied(phi, ref.delayed(trace, d)) == verdict for d in range(k + 1))
    assert (abs(stlc.temporal_robustness(phi, trace)) >= k) == kept


@given(formula_and_trace(max_leaves=4, extra=6), st.integers(0, 4))
def test_delayed_robustness_is_min_over_explicitly_delayed_traces(case, delta):
    phi, trace = case
    assume(delta <= len(trace["x"]))
    explicit = min(stlc.robustness(phi, ref.delayed(trace, d)) for d in range(delta + 1))
    assert stlc.delayed_robustness(phi, trace, delta) == explicit


# ---------------------------------------------------------------- laws


@given(formula_and_trace())
def test_soundness_rho_positive_implies_sat(case):
    phi, trace = case
    rho = stlc.robustness_signal(phi, trace)
    sat = satisfied_signal(phi, trace)
    assert np.all(sat[rho > 0]) and not np.any(sat[rho < 0])


@given(formula_and_trace())
def test_negation_flips_rho_and_de_morgan(case):
    phi, trace = case
    psi = A.Compare((A.Var("y"), A.Num(0.5)), (">",))
    rho = stlc.robustness_signal
    assert np.array_equal(rho(A.Not(phi), trace), -rho(phi, trace))
    assert np.array_equal(
        rho(A.Not(A.And(phi, psi)), trace), rho(A.Or(A.Not(phi), A.Not(psi)), trace)
    )
    assert np.array_equal(
        rho(A.Not(A.Or(phi, psi)), trace), rho(A.And(A.Not(phi), A.Not(psi)), trace)
    )


@given(formula_and_trace(max_leaves=4), sst.intervals(4))
def test_eventually_always_duality_and_monotonicity(case, iv):
    phi, trace = case
    assume(len(trace["x"]) >= hrz(phi) + iv.end)
    rho = stlc.robustness_signal
    f, g = rho(A.Eventually(iv, phi), trace), rho(A.Always(iv, phi), trace)
    assert np.array_equal(f, -rho(A.Always(iv, A.Not(phi)), trace))
    wider = A.Interval(iv.start, iv.end + 1)
    assert np.all(rho(A.Eventually(wider, phi), trace) >= f)
    assert np.all(rho(A.Always(wider, phi), trace) <= g)
    assert np.all(g <= f)


@given(formula_and_trace(max_leaves=4), st.sampled_from(["left", "right"]))
def test_theta_sign_agrees_with_satisfaction(case, side):
    phi, trace = case
    theta = stlc.temporal_robustness(phi, trace, side=side)
    if theta > 0:
        assert stlc.satisfied(phi, trace)
    if theta < 0:
        assert not stlc.satisfied(phi, trace)


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("trace", "message"),
    [
        ({"y": [1.0, 2.0]}, "no signal 'x'"),
        ({"x": [1.0, 2.0], "y": [1.0]}, "unequal lengths"),
        ({"x": [1.0, float("nan")]}, "non-finite"),
        ({"x": []}, "no samples"),
        ({"x": 1.0}, "1-D"),  # ([[1.0], [2.0]] is a batch of two one-sample traces)
        ({"x": ["a", "b"]}, "not numeric"),
        ({}, "no signals"),
        ("x", "mapping"),
    ],
)
def test_bad_traces(trace, message):
    with pytest.raises(TraceError, match=message):
        stlc.robustness("x > 0", trace)


def test_short_trace_and_bad_time():
    with pytest.raises(TraceError, match="needs at least 5, but the trace has 3"):
        stlc.robustness("F[0,5) x > 0", {"x": [1.0, 2.0, 3.0]})
    with pytest.raises(TraceError, match="outside the trace"):
        stlc.robustness("x > 0", {"x": [1.0]}, t=3)
    with pytest.raises(TraceError, match="integer"):
        stlc.robustness("x > 0", {"x": [1.0]}, t=0.5)


def test_bad_options():
    tr = {"x": [1.0, 2.0]}
    with pytest.raises(StlcError, match="side"):
        stlc.temporal_robustness("x > 0", tr, side="up")
    with pytest.raises(StlcError, match="variant"):
        stlc.temporal_robustness("x > 0", tr, variant="nope")
    with pytest.raises(StlcError, match="max_shift"):
        stlc.temporal_robustness("x > 0", tr, max_shift=-1)
    with pytest.raises(StlcError, match="delta"):
        stlc.delayed_robustness("x > 0", tr, -1)
    with pytest.raises(StlcError, match="expected a formula"):
        stlc.robustness(3, tr)


def test_division_by_zero_is_a_trace_error():
    with pytest.raises(TraceError, match="undefined"):
        stlc.robustness("x / y > 0", {"x": [0.0], "y": [0.0]})


def test_spec_formula_with_predicates_binds_signals():
    spec = stlc.loads_spec("signal x\npred P := x > 1\nspec s := F[0,2) P\n")
    assert stlc.robustness(spec["s"], {"x": [0.0, 3.0]}) == 2
    assert stlc.robustness("signal x\npred P := x > 1\nspec s := F[0,2) P", {"x": [0.0, 3.0]}) == 2


@given(
    formula_and_trace(max_leaves=4),
    st.sampled_from(["left", "right"]),
    st.sampled_from(["definition2", "first_change"]),
)
def test_theta_signal_matches_pointwise_theta(case, side, variant):
    phi, trace = case
    n = len(trace["x"])
    signal = stlc.temporal_robustness_signal(phi, trace, side=side, variant=variant)
    for t in range(n - hrz(phi) + 1):
        assert signal[t] == stlc.temporal_robustness(phi, trace, t, side=side, variant=variant)


@given(formula_and_trace(extra=40), st.integers(1, 9))
def test_chunked_evaluation_matches_one_block(case, chunk):
    """Long traces are evaluated in overlapping blocks; tiny blocks must change nothing."""
    from stlc.semantics import robustness

    phi, trace = case
    whole = stlc.robustness_signal(phi, trace)
    whole_sat = satisfied_signal(phi, trace)
    saved = robustness.CHUNK
    robustness.CHUNK = chunk
    try:
        assert np.array_equal(stlc.robustness_signal(phi, trace), whole)
        assert np.array_equal(satisfied_signal(phi, trace), whole_sat)
    finally:
        robustness.CHUNK = saved


def test_chunked_nan_error_reports_the_global_sample(monkeypatch):
    from stlc.semantics import robustness

    monkeypatch.setattr(robustness, "CHUNK", 4)
    y = np.ones(30)
    y[21] = 0.0
    with pytest.raises(TraceError, match="at sample 21"):
        stlc.robustness_signal("x / y > 0", {"x": np.zeros(30), "y": y})


@given(formula_and_trace(max_leaves=4, max_bound=3, extra=5), st.sampled_from(["left", "right"]))
def test_synchronous_time_robustness_matches_reference(case, side):
    phi, trace = case
    s = ref.hold(trace)
    n, h = len(trace["x"]), hrz(phi)
    signal = stlc.temporal_robustness_signal(phi, trace, side=side, variant="synchronous")
    for t in range(n):
        assert signal[t] == ref.synchronous(phi, s, t, side, n + h + 2)


def test_synchronous_golden_and_difference_from_definition_2():
    # a single predicate: both variants agree
    assert stlc.temporal_robustness("x > 2", X, 5, variant="synchronous") == 1
    # F[0,2) over chi(x > 2) = [+, -, +, -, +, +, -, +]: Definition 2 shifts the whole formula,
    # which holds everywhere (theta- = inf); the synchronous one takes max of the predicate's
    # own theta over the window: at t = 1, max(theta-(1), theta-(2)) = max(0, 0) = 0
    assert stlc.temporal_robustness("F[0,2) x > 2", X, 1) == math.inf
    assert stlc.temporal_robustness("F[0,2) x > 2", X, 1, variant="synchronous") == 0
