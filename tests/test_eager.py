"""Eager verdicts (robust satisfaction intervals): checked by brute force over every
continuation of the stream on a grid of values within the declared ranges."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.errors import StlcError
from stlc.monitor.online import Monitor
from stlc.semantics.api import robustness_signal
from stlc.syntax.horizon import hrz, past_depth

GRID = (-1.0, 0.25, 1.0)  # the ends of the declared range [-1, 1] and a point inside


def _spec(text):
    return stlc.loads_spec(f"signal x in [-1, 1], y in [-1, 1]\nspec s := {text}\n")["s"]


def _reachable(phi, known, t, h):
    """min and max of rho at t over every continuation of the known samples on GRID."""
    n = len(known["x"])
    missing = t + h - n
    values = []
    for tail in itertools.product(GRID, repeat=2 * max(missing, 0)):
        xs = np.concatenate([known["x"], np.array(tail[0::2])])
        ys = np.concatenate([known["y"], np.array(tail[1::2])])
        values.append(robustness_signal(phi, {"x": xs, "y": ys})[t])
    return min(values), max(values)


def _check(text, trace, exact):
    spec = _spec(text)
    h = hrz(spec.expanded)
    monitor = Monitor(spec, eager=True)
    for k in range(len(trace["x"])):
        monitor.push({"x": trace["x"][k], "y": trace["y"][k]})
        p = monitor.pending
        assert p.t.tolist() == list(range(max(k - h + 2, 0), k + 1))
        known = {name: v[: k + 1] for name, v in trace.items()}
        for t, lo, hi in zip(p.t.tolist(), p.low.tolist(), p.high.tolist(), strict=True):
            low, high = _reachable(spec.expanded, known, t, h)
            assert lo <= low and high <= hi, (text, k, t, (lo, hi), (low, high))
            if exact:
                assert (lo, hi) == (low, high), (text, k, t)
        decided = p.decided
        assert (p.satisfied[decided] == (p.low[decided] > 0)).all()
    monitor.finish()
    assert len(monitor.pending) == 0


@pytest.mark.parametrize(
    "text",
    ["F[0,3) x > 0.5", "G[0,2) (x > 0 | y < 0)", "x > 0 U[1,3) y > 0.5", "!F[0,2) x >= 0.25"],
)
def test_intervals_are_exactly_what_the_stream_can_reach(text):
    rng = np.random.default_rng(len(text))
    trace = {"x": rng.choice(GRID, 6), "y": rng.choice(GRID, 6)}
    _check(text, trace, exact=True)


@pytest.mark.parametrize(
    "text",
    [
        "O[0,2) x > 0.5 & F[0,2) y > 0",
        "F[0,3) ((x > 0) S[1,3) (y > 0.5))",
        "G[0,2) H[1,3) abs(x) < 0.5",
        "x > 0 U[0,2) O y > 0",  # hrz 2 but the unbounded O is known at every sample
    ],
)
def test_intervals_with_past_operators_are_exact(text):
    rng = np.random.default_rng(len(text))
    if "O y" in text:
        with pytest.raises(StlcError, match="bounded past"):
            Monitor(_spec(text), eager=True)
        return
    trace = {"x": rng.choice(GRID, 7), "y": rng.choice(GRID, 7)}
    _check(text, trace, exact=True)


def test_an_eager_purely_past_formula_has_nothing_pending():
    monitor = Monitor(_spec("(x > 0) S (y > 0)"), eager=True)
    for k in range(5):
        assert monitor.push({"x": 1.0, "y": k - 2.0}).t.tolist() == [k]
        assert len(monitor.pending) == 0


@settings(max_examples=25)
@given(
    sst.formulas(("x", "y"), max_leaves=4, max_bound=2, past=True, functions=True),
    st.integers(1, 5),
    st.integers(0, 99),
)
def test_intervals_are_sound(phi, n, seed):
    if hrz(phi) > 3:  # the continuations are enumerated: keep them few
        return
    if hrz(phi) > 1 and past_depth(phi) is None:  # refused (test above)
        return
    rng = np.random.default_rng(seed)
    trace = {"x": rng.choice(GRID, n), "y": rng.choice(GRID, n)}
    _check(stlc.to_text(phi), trace, exact=False)


def test_a_verdict_is_given_as_soon_as_it_is_known():
    monitor = Monitor(_spec("F[0,50) x > 0.5"), eager=True)
    monitor.push({"x": 0.0, "y": 0.0})
    assert not monitor.pending.decided.any()  # x may still exceed 0.5 within the window
    monitor.push({"x": 0.9, "y": 0.0})
    p = monitor.pending
    assert p.decided.tolist() == [True, True] and p.satisfied.tolist() == [True, True]
    assert p.low.tolist() == [0.4, 0.4] and p.high.tolist() == [0.5, 0.5]
    undeclared = Monitor("G[0,3) x > 0", eager=True)
    undeclared.push({"x": 1.0})
    assert undeclared.pending.low.tolist() == [-np.inf]  # no range: anything can follow
    with pytest.raises(StlcError, match="eager=True"):
        Monitor("x > 0").pending  # noqa: B018
