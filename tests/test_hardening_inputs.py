"""Hostile inputs to the trace functions and the online monitor: every malformed value or
shape is a precise StlcError that names it briefly, and nothing is allocated past the budget."""

import re
from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest

import stlc
from stlc.errors import StlcError, TraceError
from stlc.semantics import api
from tests.cli_helpers import run

HUGE = 10**400


@pytest.mark.parametrize("value", [HUGE, -HUGE, Fraction(HUGE, 3)])
@pytest.mark.parametrize("how", ["push", "push_values", "second push", "eager"])
def test_a_pushed_number_too_large_for_float64_is_named_by_its_size(value, how):
    if how == "eager":
        spec = stlc.loads_spec("signal x in [-1, 1]\nspec s := F[0,3) x > 0")["s"]
        m = stlc.Monitor(spec, eager=True)
    else:
        m = stlc.Monitor("F[0,3) x > 0")
    if how == "second push":
        m.push({"x": 1.0})
    with pytest.raises(TraceError, match="signal 'x' is too large for a float64") as info:
        if how == "push_values":
            m.push_values(value)
        else:
            m.push({"x": value})
    assert len(str(info.value)) < 150  # never the 401 digits
    if isinstance(value, int):
        assert "an integer of about" in str(info.value)


NOT_NUMBERS = [
    np.timedelta64(3),  # has __float__ (3.0): a duration is still not a sample value
    np.timedelta64(3, "s"),
    np.datetime64("2020-01-01"),
    np.complex128(1 + 2j),  # its __float__ drops the imaginary part
    1 + 2j,
    Decimal("1.5"),
    "0.5",
    b"1",
    None,
    np.array([0.5]),
]


def _monitor(how):
    if how == "eager":
        spec = stlc.loads_spec("signal x in [-1, 1]\nspec s := F[0,3) x > 0")["s"]
        return stlc.Monitor(spec, eager=True)
    return stlc.Monitor("F[0,3) x > 0")


@pytest.mark.parametrize("value", NOT_NUMBERS, ids=repr)
@pytest.mark.parametrize("how", ["push", "push_values", "second push", "eager", "push_many"])
def test_a_pushed_value_that_is_not_a_real_number_is_refused_as_in_a_chunk(value, how):
    m = _monitor(how)
    if how != "push":
        m.push({"x": 0.5})
    with pytest.raises(TraceError, match=r"signal 'x' (is not|must be)") as info:
        if how == "push_values":
            m.push_values(value)
        elif how == "push_many":
            m.push_many({"x": [value]})
        else:
            m.push({"x": value})
    if how != "push_many":  # a single value is named
        assert f"signal 'x' is not a number: {value!r:.20}" in str(info.value)
    assert m.samples == (0 if how == "push" else 1)  # nothing was taken
    m.push({"x": -0.5})
    assert m.finish().robustness.tolist() == ([0.5, -0.5] if how != "push" else [-0.5])


REALS = [True, np.True_, Fraction(1, 4), np.float32(0.25), np.int8(1), np.array(0.25)]


@pytest.mark.parametrize("value", REALS, ids=repr)
@pytest.mark.parametrize("how", ["push", "push_values", "eager"])
def test_every_real_number_a_chunk_takes_is_pushed_as_its_float(value, how):
    m, chunk = _monitor(how), _monitor(how)
    m.push({"x": 0.5})
    if how == "push_values":
        m.push_values(value)
    else:
        m.push({"x": value})
    chunk.push_many({"x": [0.5, value]})
    assert m.finish().robustness.tolist() == chunk.finish().robustness.tolist()


def test_a_sample_that_cannot_be_read_is_shown_briefly():
    m = stlc.Monitor("F[0,3) x > 0")
    with pytest.raises(TraceError, match="is not a number: 'aaaa") as info:
        m.push({"x": "a" * 1000})
    assert len(str(info.value)) < 150


TRACES = {
    "a broadcast view of 10^10 samples": {"x": np.broadcast_to(0.0, (10**5, 10**5))},
    "10^10 samples not yet float64": {"x": np.broadcast_to(np.int8(1), (10**5, 10**5))},
}


@pytest.mark.parametrize("name", list(TRACES))
@pytest.mark.parametrize(
    "call",
    [
        lambda t: api.robustness_signal("x > 0", t),
        lambda t: api.satisfied_signal("x > 0", t),
        lambda t: api.temporal_robustness_signal("x > 0", t),
        lambda t: api.delayed_robustness_signal("x > 0", t, 2),
        lambda t: api.robustness("x > 0", t),
        lambda t: api.robustness_signal("true", t),
        lambda t: stlc.Monitor("x > 0").push_many(t),
    ],
)
def test_a_trace_too_large_for_the_budget_is_refused_before_it_is_read(name, call, monkeypatch):
    monkeypatch.setenv("STLC_MAX_MEMORY", "1G")
    with pytest.raises(StlcError, match=re.escape("10000000000 samples would need about")):
        call(TRACES[name])


def test_a_trace_within_the_budget_is_read_as_before(monkeypatch):
    """9 bytes a sample for the result and the checks, 8 more for each column converted."""
    monkeypatch.setenv("STLC_MAX_MEMORY", "100K")
    trace = {"x": np.broadcast_to(1.0, (100, 100))}  # 10^4 samples: 87.9 KiB
    assert api.robustness_signal("x > 0", trace).shape == (100, 100)
    with pytest.raises(StlcError, match=re.escape("10000 samples would need about 166.0 KiB")):
        api.robustness_signal("x > 0", {"x": np.ones((100, 100), dtype=np.int64)})


@pytest.mark.parametrize(
    ("cell", "message"),
    [
        ("9" * 400, "is 9999999999999999999999999999999999999... (400 characters) (too large"),
        ("a" * 500, "is not a number: 'aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa... (500 characters)'"),
        ("nan", "is nan (NaN or infinite)"),
    ],
)
@pytest.mark.parametrize("follow", [False, True])
def test_a_csv_cell_that_is_no_float64_is_named_briefly(cell, message, follow, capsys, tmp_path):
    (tmp_path / "s.stl").write_text("spec s := F[0,2) x > 0\n")
    (tmp_path / "t.csv").write_text(f"x\n1\n{cell}\n2\n")
    flags = ["--follow"] if follow else []
    code, _, err = run(capsys, "monitor", tmp_path / "s.stl", tmp_path / "t.csv", *flags)
    assert code == 1 and f"t.csv:3: column 'x' {message}" in err and len(err) < 200


def test_theta_plus_under_a_past_bound_of_a_billion_is_refused_by_the_budget(capsys, tmp_path):
    """After the end of the trace, O[0,10^9) keeps changing for 10^9 samples: theta+ would hold
    the trace that long, so it is estimated and refused; rho and theta- need no such thing."""
    trace = {"x": [1.0, -1.0, -1.0]}
    f = "O[0,1000000000) x > 0"
    assert api.robustness(f, trace, 2) == 1.0
    assert api.temporal_robustness(f, trace, 2) == np.inf
    with pytest.raises(StlcError, match=r"theta\+ of 'O\[0,1000000000\) x > 0', whose past-time"):
        api.temporal_robustness(f, trace, 0, side="right")
    (tmp_path / "s.stl").write_text(f"spec s := {f}\n")
    (tmp_path / "t.csv").write_text("x\n1\n-1\n-1\n")
    code, _, err = run(capsys, "monitor", tmp_path / "s.stl", tmp_path / "t.csv")
    assert code == 1 and "held for 999999999 samples past its end" in err


@pytest.mark.parametrize(
    "text", ["F[0,200000) x > 0", "G[0,200000) x > 0", "x > -1 U[0,200000) x > 0"]
)
def test_eager_intervals_over_a_wide_window_are_linear_in_it(text):
    """200000 pending samples: the windows by the offline kernels (the sliding views they
    replaced took 4 x 10^10 steps, minutes, per call), with the same intervals."""
    spec = stlc.loads_spec(f"signal x in [-1, 1]\nspec s := {text}")["s"]
    m = stlc.Monitor(spec, eager=True)
    m.push_many({"x": np.full(1000, 0.5)})
    pending = m.pending
    assert len(pending) == 1000
    if text.startswith("G"):  # x may still fall to -1: undecided, rho in [-1, 0.5]
        assert np.all(pending.low == -1.0) and np.all(pending.high == 0.5)
    else:  # x > 0 already held at every pending sample: satisfied, rho in [0.5, 1]
        assert np.all(pending.low == 0.5) and np.all(pending.high == 1.0)


@pytest.mark.parametrize(
    ("value", "why"),
    [
        ("0.5", "text is never read as a number"),
        (b"1", "text is never read as a number"),
        (Decimal("1.5"), "a Decimal is not read as one"),
        (1 + 2j, "a complex is not read as one"),
    ],
)
def test_a_chunk_column_that_is_not_numeric_says_why_for_its_kind(value, why):
    m = stlc.Monitor("F[0,3) x > 0")
    with pytest.raises(TraceError) as info:
        m.push_many({"x": np.array([0.5, value], dtype=object)})
    assert info.value.hint == f"convert it to numbers first ({why})"
