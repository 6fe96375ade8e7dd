"""Past-time operators with wide bounds, and what an until reads before the instant: no bound
makes samples of its own, and every value equals the one computed on the whole trace."""

import tracemalloc

import numpy as np
import pytest

from stlc.errors import StlcError
from stlc.semantics import api
from stlc.syntax.horizon import past_depth
from stlc.syntax.parser import parse

WIDE = 10**9


def _peak(call):
    tracemalloc.start()
    try:
        value = call()
        return value, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize(
    "wide, narrow",
    [
        (f"O[0,{WIDE}) x > 0", "O x > 0"),
        (f"H[0,{WIDE}) x > 0", "H x > 0"),
        (f"x > -5 S[0,{WIDE}) x > 1", "x > -5 S x > 1"),
        (f"F[0,3) O[1,{WIDE}) x > 0", "F[0,3) O[1,9) x > 0"),
    ],
)
def test_a_past_bound_of_a_billion_allocates_no_billion_samples(wide, narrow, monkeypatch):
    """The trace has 6 samples, so a window of 10^9 before the instant is the whole past."""
    monkeypatch.setenv("STLC_MAX_MEMORY", "64M")
    trace = {"x": [0.5, -1.0, 2.0, -3.0, 1.0, 0.0]}
    expected = api.robustness_signal(narrow, trace)
    rho, peak = _peak(lambda: api.robustness_signal(wide, trace))
    assert peak < 4 << 20  # 10^9 samples are 8 GB
    assert np.array_equal(rho, expected)
    assert api.robustness(wide, trace, 2) == rho[2]


def test_a_wide_bound_under_an_unbounded_past_is_refused_by_the_budget(monkeypatch):
    """O (F[0,b) ...) needs b - 1 held samples before the trace (and one behind): estimated
    first, then refused."""
    monkeypatch.setenv("STLC_MAX_MEMORY", "128M")  # room for the trace (86 MiB) itself
    trace = {"x": np.zeros(10**7)}
    _, peak = _peak(lambda: api.robustness_signal("O F[0,1000) x > 0", {"x": np.zeros(2000)}))
    assert peak < 8 << 20
    with pytest.raises(StlcError, match=r"extended by 2000000 held samples would need about"):
        api.robustness_signal("O F[0,2000000) x > 0", trace)


def test_an_until_reads_its_left_operand_from_the_instant_on():
    """`l U[a,b) r` reads l on [t, t'), not from t + a: its past depth is l's own."""
    assert past_depth(parse("(O[0,5) x > 0) U[2,4) x > 1")) == 4
    assert past_depth(parse("x > 0 U[2,4) O[0,5) x > 1")) == 2
    assert past_depth(parse("F[2,4) O[0,5) x > 1")) == 2


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_an_until_over_a_past_operand_has_the_same_value_at_one_instant(seed):
    f = "(O[0,5) x > 0) U[2,4) x > 1"
    trace = {"x": np.random.default_rng(seed).normal(size=40)}
    whole = api.robustness_signal(f, trace)
    one = [api.robustness(f, trace, t) for t in range(37)]
    assert np.array_equal(whole[:37], one)
    delayed = api.delayed_robustness_signal(f, trace, 3)
    assert np.array_equal(delayed[:30], [api.delayed_robustness(f, trace, 3, t) for t in range(30)])
