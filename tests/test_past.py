"""Past-time operators O (once), H (historically), S (since): golden tables by hand, the literal
reference, the laws (O/H duality, the mirror of S and U on reversed traces), hrz and past depth,
and the reward fragment's rule for them."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.errors import FragmentError, SpecError, SpecSyntaxError
from stlc.semantics.api import satisfied_signal
from stlc.syntax import ast as A
from stlc.syntax.horizon import hrz, past_depth, settle
from stlc.syntax.parser import parse
from stlc.syntax.printer import to_text
from stlc.syntax.structure import postorder
from tests import reference as ref

X = [0.0, 1.0, 2.0, 3.0, 2.0, 1.0, 0.0]

# by hand: O[a,b) reads x over [t - b + 1, t - a], the first sample held before the trace
GOLDEN = [
    ("O[0,3) x > 0", [0, 1, 2, 3, 3, 3, 2]),
    ("H[1,3) x > 0", [0, 0, 0, 1, 2, 2, 1]),
    ("O x > 1", [-1, 0, 1, 2, 2, 2, 2]),
    ("H x > 1", [-1, -1, -1, -1, -1, -1, -1]),
    ("H[0,2] x >= 1", [-1, -1, -1, 0, 1, 0, -1]),
    # since: x > 2 at some t' with t - t' in [0, 2), x > 0 on (t', t]
    ("x > 0 S[0,2) x > 2", [-2, -1, 0, 1, 1, 0, -1]),
    ("x > 0 S x > 2", [-2, -1, 0, 1, 1, 1, 0]),  # at 5: t' = 3, x > 0 on (3, 5]
    ("x > 0.5 S x > 1.5", [-1.5, -0.5, 0.5, 1.5, 1.5, 0.5, -0.5]),
    # future over past: at the last sample O reads x6, x7 = x6 (held)
    ("F[0,2) O[0,2) x > 0", [1, 2, 3, 3, 3, 2, 1]),
    ("once[1,2] (x > 2.5)", [-2.5, -2.5, -1.5, -0.5, 0.5, 0.5, -0.5]),
]


@pytest.mark.parametrize(("text", "expected"), GOLDEN)
def test_golden_rho(text, expected):
    phi = parse(text)
    assert stlc.robustness_signal(phi, {"x": X}).tolist() == expected
    assert [ref.rho(phi, ref.hold({"x": X}), t) for t in range(len(X))] == expected


def test_golden_sat_and_temporal_robustness():
    trace = {"x": X}
    # O[0,2) x > 2: true at t = 3 and 4 only
    assert satisfied_signal("O[0,2) x > 2", trace).tolist() == [0, 0, 0, 1, 1, 0, 0]
    # H x < 3: true up to t = 2, false from t = 3 on, whatever comes after
    assert satisfied_signal("H x < 3", trace).tolist() == [1, 1, 1, 0, 0, 0, 0]
    assert stlc.temporal_robustness("H x < 3", trace, 2) == math.inf  # unbounded to the left
    assert stlc.temporal_robustness("H x < 3", trace, 2, side="right") == 0
    assert stlc.temporal_robustness("H x < 3", trace, 4, side="right") == -math.inf
    # the verdict of O[0,2) x > 2 at 4 survives shifts of 1, not 2: sat at 3 and 4
    assert stlc.temporal_robustness("O[0,2) x > 2", trace, 4) == 1


def test_purely_past_formula_decides_at_the_sample_itself():
    phi = parse("H[0,5) x < 3 & O x > 1")
    assert hrz(phi) == 1 and past_depth(phi) is None
    # a one-sample trace is enough at t = 0, and every instant is decided
    assert stlc.robustness(phi, {"x": [2.0]}) == 1.0
    assert stlc.robustness(phi, {"x": X}, 6) == 0.0  # 3 - max of x over [2, 6]


def test_hrz_and_past_depth():
    table = [
        ("x > 0", 1, 0),
        ("O[0,3) x > 0", 1, 2),
        ("H[2,5] x > 0", 1, 5),
        ("a S[1,4) b", 1, 3),
        ("O x > 0", 1, None),
        ("a S b", 1, None),
        ("F[2,5) O[0,3) x > 0", 5, 0),
        ("F[1,5) O[0,3) x > 0", 5, 1),
        ("O[0,3) F[0,4) x > 0", 4, 2),
        ("G[0,3) (a | H[0,2) b)", 3, 1),
        ("a U[2,4) O[0,3) b", 4, 0),
    ]
    for text, h, depth in table:
        phi = parse(text)
        assert (hrz(phi), past_depth(phi)) == (h, depth), text
    assert settle(parse("x > 0")) == 0 and settle(parse("O x")) == 1
    assert settle(parse("F[0,9) O[0,3) x")) == 2


# ---------------------------------------------------------------- syntax


def test_parse_print_and_keywords():
    for text in ["O[0,3) a", "H a", "a S[1,2) b", "a S b", "once a", "historically[0,2) a"]:
        phi = parse(text)
        assert isinstance(phi, A.PAST_TYPES)
        assert parse(to_text(phi)) == phi
    assert parse("a since b") == A.Since(None, A.Atom("a"), A.Atom("b"))
    assert to_text(parse("O (a & b) S[0,2) H !c")) == "O (a & b) S[0,2) H !c"
    assert parse("a U[0,2) b S c") == parse("a U[0,2) (b S c)")  # right associative, one level
    for word in ["O", "H", "S", "once", "since", "historically"]:
        with pytest.raises(SpecError, match="is a keyword"):
            stlc.loads_spec(f"signal {word}, x\nspec s := G[0,2) x > 0\n")
    with pytest.raises(SpecSyntaxError, match="unbounded 'F'"):
        parse("F a")  # the future stays bounded


# ---------------------------------------------------------------- against the reference


@st.composite
def formula_and_trace(draw, max_leaves=5, max_bound=4, extra=8):
    phi = draw(
        sst.formulas(
            ("x", "y"), atoms=("x",), max_leaves=max_leaves, max_bound=max_bound, past=True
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


@given(formula_and_trace(max_leaves=4, max_bound=3, extra=5), st.sampled_from(["left", "right"]))
def test_theta_matches_reference(case, side):
    phi, trace = case
    s = ref.hold(trace)
    n, h = len(trace["x"]), hrz(phi)
    for t in range(n - h + 1):
        # chi is constant before 1 - hrz and from n - 1 + settle on
        limit = t + h + 1 if side == "left" else n - t + settle(phi) + 1
        assert stlc.temporal_robustness(phi, trace, t, side=side) == ref.theta(
            phi, s, t, side, limit
        )


@settings(max_examples=40)
@given(formula_and_trace(max_leaves=3, max_bound=3, extra=4), st.sampled_from(["left", "right"]))
def test_synchronous_and_first_change_theta_match_reference(case, side):
    """The recursive variant reads its atoms' theta before the trace (theta+ grows there, one
    per sample, to +-inf under an unbounded past); the first-change variant pads with zeros
    in front as well as behind."""
    phi, trace = case
    s, z = ref.hold(trace), ref.zero_padded(trace)
    n, h = len(trace["x"]), hrz(phi)
    signal = stlc.temporal_robustness_signal(phi, trace, side=side, variant="synchronous")
    assert signal.tolist() == [ref.synchronous(phi, s, t, side, n + h + 2) for t in range(n)]
    for t in range(n - h + 1):
        limit = t + h + 1 if side == "left" else n - t + 1
        fc = stlc.temporal_robustness(phi, trace, t, side=side, variant="first_change")
        assert fc == ref.first_change(phi, z, t, side, limit + h + 1)


@given(formula_and_trace(extra=30), st.integers(1, 7))
def test_chunked_evaluation_matches_one_block(case, chunk):
    from stlc.semantics import robustness

    phi, trace = case
    whole = stlc.robustness_signal(phi, trace)
    saved = robustness.CHUNK
    robustness.CHUNK = chunk
    try:
        assert np.array_equal(stlc.robustness_signal(phi, trace), whole)
    finally:
        robustness.CHUNK = saved


# ---------------------------------------------------------------- laws

_MIRROR = {
    A.Eventually: A.Once,
    A.Always: A.Historically,
    A.Once: A.Eventually,
    A.Historically: A.Always,
}


def mirror(phi):
    """F <-> O, G <-> H, U <-> S, intervals kept: the formula read backwards in time."""
    done = {}
    for node in postorder(phi):
        kids = [done[id(c)] for c in A.children(node)]
        kind = type(node)
        if kind in _MIRROR:
            new = _MIRROR[kind](node.interval, kids[0])
        elif kind in (A.Until, A.Since):
            new = (A.Since if kind is A.Until else A.Until)(node.interval, *kids)
        elif kind is A.Not:
            new = A.Not(kids[0])
        elif kids:
            new = kind(*kids)
        else:
            new = node
        done[id(node)] = new
    return done[id(phi)]


@given(  # future-only: the mirror of an unbounded past operator would be an unbounded future one
    sst.formulas(("x", "y"), max_leaves=5, max_bound=4, past=False),
    st.data(),
)
def test_since_and_until_mirror_on_reversed_traces(phi, data):
    """rho(psi, s, t) = rho(mirror(psi), reversed s, n - 1 - t): U on a trace is S on the
    reversed trace, F is O, G is H (both ends hold their sample, so the mirror is exact)."""
    n = data.draw(st.integers(hrz(phi), hrz(phi) + 10))
    trace = data.draw(sst.traces(("x", "y"), min_length=n, max_length=n))
    backwards = {k: v[::-1].copy() for k, v in trace.items()}
    forward = stlc.robustness_signal(phi, trace)
    mirrored = stlc.robustness_signal(mirror(phi), backwards)
    assert forward.tolist() == mirrored[::-1].tolist()


@given(formula_and_trace(max_leaves=4), st.sampled_from([None, A.Interval(0, 3), A.Interval(1, 4)]))
def test_once_historically_duality_and_since_laws(case, interval):
    phi, trace = case
    rho = lambda f: stlc.robustness_signal(f, trace)  # noqa: E731
    once, hist = A.Once(interval, phi), A.Historically(interval, A.Not(phi))
    assert rho(once).tolist() == (-rho(hist)).tolist()  # O phi = !H !phi
    assert rho(A.Since(interval, A.Const(True), phi)).tolist() == rho(once).tolist()  # true S
    if interval is None or interval.start == 0:
        # phi S psi >= psi where the window starts at the instant itself
        assert np.all(rho(A.Since(interval, A.Atom("y"), phi)) >= rho(phi))


# ---------------------------------------------------------------- the reward fragment


def test_fragment_accepts_past_inside_the_window_and_refuses_the_rest():
    text = "signal x in [0, 4]\nspec ok := G[0,10) (x < 3 | F[2,5) O[0,3) x > 1)\n"
    f = stlc.loads_spec(text)["ok"]
    assert f.require_fragment().hrz_inner == 5
    for body, reads, operator in [
        ("G[0,10) (x < 3 & O[0,3) x > 1)", "2 samples", "O"),
        ("F[0,10) H x > 1", "the whole past", "H"),
        ("G[0,10) (x > 0 S[0,2) x > 1)", "1 sample", "S"),
    ]:
        f = stlc.loads_spec(f"signal x in [0, 4]\nspec bad := {body}\n")["bad"]
        with pytest.raises(FragmentError, match=f"phi reads {reads} before") as info:
            f.require_fragment()
        column = len("spec bad := ") + body.index(operator) + 1  # located at the operator
        assert (info.value.location.line, info.value.location.column) == (2, column)


def test_reward_with_past_inside_the_window_matches_offline_rho():
    spec = stlc.loads_spec("signal x in [0, 4]\nspec s := F[0,6) F[2,4) O[0,3) x > 2\n")
    reward = stlc.compile_reward(spec["s"], "2A", 1)
    rng = np.random.default_rng(0)
    windows = rng.uniform(0, 4, (20, reward.tau, 1))
    inner = spec["s"].require_fragment().inner_expanded
    for w, value in zip(windows, reward.rho_delayed_batch(windows), strict=True):
        # the sub-window of delay d ends d samples before the newest and is hrz(phi) long
        h = hrz(inner)
        offline = [stlc.robustness(inner, {"x": w[reward.tau - h - d :, 0]}) for d in (0, 1)]
        assert value == min(offline)


def test_the_online_monitor_runs_them_as_offline():
    trace = {"x": np.array([0.5, -1.0, 2.0, -0.25, 1.0])}
    for text in ["O[0,3) x > 0", "abs(x) < 1", "H x > -2", "(x > 0) S[1,3) (x < 0)"]:
        monitor = stlc.Monitor(text)
        got = np.concatenate([v.robustness for v in (monitor.push_many(trace), monitor.finish())])
        assert np.array_equal(got, stlc.robustness_signal(text, trace)), text
