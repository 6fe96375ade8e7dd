"""Online monitor: online == offline at every t, latency, memory, errors, follow()."""

import io
import json
import math
import tracemalloc

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.errors import StlcError, TraceError
from stlc.monitor.follow import follow
from stlc.monitor.online import Monitor, Verdict, Verdicts
from stlc.report import verdict_lines
from stlc.semantics.api import (
    delayed_robustness_batch,
    robustness_signal,
    satisfied_signal,
    temporal_robustness_signal,
)
from stlc.syntax import ast as A
from stlc.syntax.horizon import hrz

BENCH = "G[0,100) (F[0,10) (x > 0.5) & y < 0.8)"


def _hold(trace, extra):
    return {k: np.concatenate([v, np.repeat(v[-1:], extra)]) for k, v in trace.items()}


def offline(phi, trace, delta, every=1):
    """What the offline semantics say at every t of the trace (held past its end if short);
    rho_delta from the offline point function at every `every`-th t (NaN elsewhere)."""
    n = len(next(iter(trace.values())))
    padded = _hold(trace, max(hrz(phi) - n, 0))
    rho = robustness_signal(phi, padded)[:n]
    sat = satisfied_signal(phi, padded)[:n]
    theta = temporal_robustness_signal(phi, padded, side="left")[:n]
    delayed = None
    if delta is not None:  # the point function, defined where t + hrz <= n: hold hrz more
        longer = _hold(trace, hrz(phi))
        delayed = np.full(n, np.nan)
        for t in [*range(0, n, every), n - 1]:
            delayed[t] = delayed_robustness_batch(phi, longer, delta, t)
    return rho, sat, theta, delayed


def assert_bits(a, b):
    """The same float64 values, infinities included: the same bits except maybe the sign of a
    zero, which offline depends on the evaluation order (test_offline_sign_of_zero_...)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    assert a.shape == b.shape
    assert np.array_equal(a, b), (a, b)
    nonzero = a != 0
    assert np.array_equal(a[nonzero].view(np.int64), b[nonzero].view(np.int64))


def assert_equals_offline(verdicts, phi, trace, delta, every=1):
    rho, sat, theta, delayed = offline(phi, trace, delta, every)
    n = len(rho)
    assert verdicts.t.tolist() == list(range(n))
    assert_bits(verdicts.robustness, rho)
    assert verdicts.satisfied.tolist() == sat.tolist()
    assert_bits(verdicts.theta_left, theta)
    if delta is None:
        assert verdicts.delayed_robustness is None
    else:
        known = ~np.isnan(delayed)
        assert_bits(verdicts.delayed_robustness[known], delayed[known])


def rows(trace):
    n = len(next(iter(trace.values())))
    return [{k: float(v[i]) for k, v in trace.items()} for i in range(n)]


FORMULAS = sst.formulas(("x", "y"), atoms=("x",), max_leaves=6, max_bound=4)


@st.composite
def cases(draw, extra=12):
    phi = draw(FORMULAS)
    n = draw(st.integers(1, hrz(phi) + extra))
    trace = draw(sst.traces(("x", "y"), min_length=n, max_length=n))
    delta = draw(st.none() | st.integers(0, 5))
    return phi, trace, delta


# ---------------------------------------------------------------- online == offline


@given(cases(extra=20))
def test_pushes_one_at_a_time_equal_offline_and_arrive_hrz_minus_1_samples_late(case):
    phi, trace, delta = case
    monitor, h, n = Monitor(phi, delta), hrz(phi), len(trace["x"])
    parts = [monitor.push(sample) for sample in rows(trace)]
    for k, got in enumerate(parts):  # latency: the verdict for t comes with sample t + h - 1
        assert got.t.tolist() == ([k - h + 1] if k >= h - 1 else [])
    parts.append(monitor.finish())
    assert parts[-1].t.tolist() == list(range(max(n - h + 1, 0), n))
    assert_equals_offline(Verdicts.concat(parts), phi, trace, delta)


@given(cases(extra=30), st.lists(st.integers(0, 9), min_size=1, max_size=12))
def test_random_chunks_and_single_pushes_equal_offline(case, sizes):
    phi, trace, delta = case
    monitor = Monitor(stlc.to_text(phi), delta)  # as text, too
    parts, start, k = [], 0, 0
    while start < len(trace["x"]):
        size, k = sizes[k % len(sizes)], k + 1
        chunk = {name: v[start : start + max(size, 1)] for name, v in trace.items()}
        if size == 0:  # an empty chunk, then one sample
            parts.append(monitor.push_many({name: v[:0] for name, v in chunk.items()}))
        if size <= 1:
            parts.append(monitor.push({name: v[0] for name, v in chunk.items()}))
        else:
            parts.append(monitor.push_many(chunk))
        start += max(size, 1)
    parts.append(monitor.finish())
    assert_equals_offline(Verdicts.concat(parts), phi, trace, delta)


def test_latency_of_a_chunk():
    monitor = Monitor(BENCH)  # hrz 109
    rng = np.random.default_rng(0)
    chunk = {"x": rng.random(150), "y": rng.random(150)}
    assert monitor.push_many(chunk).t.tolist() == list(range(150 - 108))
    assert monitor.push_many(chunk).t.tolist() == list(range(42, 192))
    assert len(monitor.finish()) == 108


def test_long_until_and_windows_in_random_chunks():
    phi = "((x > 0) U[3,40) (y > 0.5)) | G[5,60) (x < 0.9) & F[0,25) (x - y > 0.2)"
    rng = np.random.default_rng(7)
    trace = {"x": rng.random(3000) * 2 - 0.1, "y": rng.random(3000)}
    monitor, parts, start = Monitor(phi, delta=7), [], 0
    while start < 3000:
        size = int(rng.integers(1, 300))
        parts.append(monitor.push_many({k: v[start : start + size] for k, v in trace.items()}))
        start += size
    parts.append(monitor.finish())
    assert_equals_offline(Verdicts.concat(parts), stlc.parse(phi), trace, 7, every=29)


def test_the_papers_specs_online():
    spec = stlc.load_spec("specs/patrol.stl")["patrol"]
    cells = [(2, 2) if k % 2 == 0 else (1, 3) for k in range(14)]
    trace = {"x": np.array([c[0] + 0.5 for c in cells]), "y": np.array([c[1] + 0.5 for c in cells])}
    monitor = Monitor(spec, delta=1)
    v = Verdicts.concat([monitor.push_many(trace), monitor.finish()])
    assert (v.robustness[0], v.theta_left[0], v.delayed_robustness[0]) == (0.5, 1.0, 0.5)
    assert_equals_offline(v, spec.expanded, trace, 1)


def test_short_stream_is_held_like_the_offline_tail():
    phi = "F[0,5) x > 2"
    monitor = Monitor(phi)
    assert len(monitor.push({"x": 1.0})) == len(monitor.push({"x": 3.0})) == 0
    v = monitor.finish()  # offline refuses this 2-sample trace; online holds x = 3
    assert v.t.tolist() == [0, 1] and v.robustness.tolist() == [1.0, 1.0]
    with pytest.raises(TraceError, match="too short"):
        stlc.robustness_signal(phi, {"x": [1.0, 3.0]})
    assert len(Monitor(phi).finish()) == 0  # no sample, no verdict


def test_constant_formula_and_extra_signals():
    monitor = Monitor("true & !false")
    assert monitor.signals == ()
    assert monitor.push({}).robustness.tolist() == [math.inf]
    assert monitor.push_many({"anything": np.zeros(3)}).satisfied.tolist() == [True] * 3
    assert Monitor("x > 0").push({"x": 1.0, "unused": "ignored"}).robustness.tolist() == [1.0]


def test_offline_sign_of_zero_is_not_defined():
    """Why online == offline is checked as float64 values: the sign of a zero rho depends on
    the offline evaluation order; shifting the trace by one sample changes it."""
    x, y = np.array([-1.0, -1.0, 1.0, 1.0, -1.0, 1.0]), np.array([1.0, 1.0, 1.0, 0.0, 0.0, 1.0])
    phi = "F[0,3) (0 * x > y)"  # the margins are -1, +0.0 and -0.0
    whole = robustness_signal(phi, {"x": x, "y": y})
    shifted = robustness_signal(phi, {"x": np.r_[5.0, x], "y": np.r_[5.0, y]})[1:]
    assert np.array_equal(whole, shifted)
    assert not np.array_equal(np.signbit(whole), np.signbit(shifted))


# ---------------------------------------------------------------- memory


def _peak(monitor, total, chunk):
    tracemalloc.start()
    tracemalloc.reset_peak()
    for _ in range(total // len(chunk["x"])):
        monitor.push_many(chunk)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def test_memory_is_flat_over_ten_million_samples():
    rng = np.random.default_rng(1)
    chunk = {"x": rng.random(10_000), "y": rng.random(10_000)}
    first, second = Monitor(BENCH, delta=3), Monitor(BENCH, delta=3)
    first.push_many(chunk), second.push_many(chunk)  # warm up (state and the first padding)
    small = _peak(first, 10**6, chunk)
    large = _peak(second, 10**7, chunk)
    assert second.samples == 10**7 + 10_000
    assert large <= small * 1.05 + 4096, (small, large)
    assert second._ints.nbytes + second._floats.nbytes < 20_000  # O(hrz): a few kB
    for w in (100, 1000, 10_000):  # the state grows with the window: a deque and a ring
        assert Monitor(f"G[0,{w}) x > 0")._floats.nbytes <= 64 * w + 256


# ---------------------------------------------------------------- errors


def test_missing_signal_and_bad_values_leave_the_monitor_usable():
    monitor = Monitor("x > 0 & y > 0")
    with pytest.raises(TraceError, match="no signal 'y'") as err:
        monitor.push({"x": 1.0, "yy": 2.0})
    assert "did you mean 'yy'" in err.value.hint
    with pytest.raises(TraceError, match="signal 'x' is not a number: 'abc'"):
        monitor.push({"x": "abc", "y": 1.0})
    with pytest.raises(TraceError, match="mapping"):
        monitor.push([1.0, 2.0])
    with pytest.raises(TraceError, match=r"signal 'y' has a non-finite value nan at sample 0"):
        monitor.push({"x": 1.0, "y": math.nan})
    assert monitor.push({"x": 1.0, "y": 2.0}).robustness.tolist() == [1.0]
    with pytest.raises(TraceError, match="non-finite value inf at sample 1"):
        monitor.push({"x": math.inf, "y": 2.0})
    assert monitor.samples == 1


@pytest.mark.parametrize("value", ["a", None, 1 + 2j])
@pytest.mark.parametrize("how", ["push", "push_values"])
def test_a_value_that_is_no_number_names_its_sample(value, how):
    monitor = Monitor("F[0,3) x > 0")
    for _ in range(5):
        monitor.push({"x": 1.0})
    with pytest.raises(TraceError, match=r"signal 'x' is not a number: .* at sample 5$"):
        if how == "push":
            monitor.push({"x": value})
        else:
            monitor.push_values(value)
    with pytest.raises(TraceError, match=r"too large for a float64: .* at sample 5"):
        monitor.push({"x": 10**400})
    assert monitor.samples == 5


def test_bad_chunks():
    monitor = Monitor("x > y")
    for chunk, message in [
        ({"x": [1.0, 2.0], "y": [1.0]}, "unequal lengths"),
        ({"x": [[1.0]], "y": [[1.0]]}, "1-D"),
        ({"x": ["a"], "y": [1.0]}, "not numeric"),
        ({"x": [1.0]}, "chunk has no signal 'y'"),
        ([[1.0]], "mapping"),
    ]:
        with pytest.raises(TraceError, match=message):
            monitor.push_many(chunk)
    with pytest.raises(TraceError, match="at least one column"):
        Monitor("true").push_many({})
    assert len(monitor.push_many({"x": [], "y": []})) == 0


def test_division_by_zero_is_the_offline_trace_error_and_the_monitor_goes_on():
    with pytest.raises(TraceError, match="undefined"):
        stlc.robustness("x / y > 0", {"x": [0.0], "y": [0.0]})
    with pytest.raises(TraceError, match=r"'x / y > 0' divides by zero .* at sample 0"):
        Monitor("x / y > 0").push({"x": 1.0, "y": 0.0})  # 1 / 0 is no robustness either
    monitor = Monitor("G[0,4) x / y > 0", delta=6)
    with pytest.raises(TraceError, match=r"'x / y > 0' is undefined \(NaN\) at sample 0"):
        monitor.push({"x": 0.0, "y": 0.0})  # the first sample: nothing is kept
    trace = {"x": np.array([1.0, 2.0, -1.0, 3.0]), "y": np.ones(4)}
    v = Verdicts.concat([monitor.push_many(trace), monitor.finish()])
    assert_equals_offline(v, stlc.parse("G[0,4) x / y > 0"), trace, 6)


def test_a_rejected_sample_mid_chunk_keeps_the_prefix_and_its_verdicts():
    phi = "F[0,3) (x / y > 0)"
    x, y = np.arange(10.0), np.ones(10)
    x[6] = y[6] = 0.0  # 0 / 0 at sample 6
    monitor = Monitor(phi)
    with pytest.raises(TraceError, match="at sample 6"):
        monitor.push_many({"x": x, "y": y})
    assert monitor.samples == 6
    y[6] = 1.0  # the corrected sample, then the rest
    rest = monitor.push_many({"x": x[6:], "y": y[6:]})
    assert rest.t[0] == 0  # the verdicts made final by samples 0..5 come first
    v = Verdicts.concat([rest, monitor.finish()])
    assert_equals_offline(v, stlc.parse(phi), {"x": x, "y": y}, None)


def test_after_finish_and_bad_arguments():
    monitor = Monitor("x > 0")
    monitor.push({"x": 1.0})
    monitor.finish()
    assert monitor.finished
    for call in (lambda: monitor.push({"x": 1.0}), lambda: monitor.push_many({"x": [1.0]})):
        with pytest.raises(StlcError, match="the stream has ended"):
            call()
    with pytest.raises(StlcError, match="the stream has ended"):
        monitor.finish()
    for delta in (-1, True, 1.5):
        with pytest.raises(StlcError, match="delta"):
            Monitor("x > 0", delta=delta)
    with pytest.raises(StlcError, match="expected a formula"):
        Monitor(3)
    with pytest.raises(StlcError):
        Monitor("F x > 0")  # unbounded


# ---------------------------------------------------------------- Verdicts


def test_verdicts_rows_immutability_and_concat():
    monitor = Monitor("x > 1", delta=1)
    v = monitor.push_many({"x": np.array([0.0, 2.0])})
    assert list(v) == [Verdict(0, -1.0, False, -math.inf, -1.0), Verdict(1, 1.0, True, 0.0, -1.0)]
    assert len(v) == 2 and v.t.dtype == np.int64 and "t=0..1" in repr(v)
    with pytest.raises(AttributeError):
        v.t = None
    with pytest.raises(ValueError):
        v.robustness[0] = 5.0
    later = monitor.push({"x": 3.0})
    assert Verdicts.concat([v, Verdicts.empty(), later]).t.tolist() == [0, 1, 2]
    with pytest.raises(StlcError, match="do not follow"):
        Verdicts.concat([later, v])
    assert next(iter(Monitor("x > 1").push({"x": 0.0}))).delayed_robustness is None


def test_spec_formula_and_ast_inputs():
    spec = stlc.loads_spec("signal x\npred P := x > 1\nspec s := F[0,2) P\n")["s"]
    for formula in (spec, spec.expanded, "signal x\npred P := x > 1\nspec s := F[0,2) P"):
        monitor = Monitor(formula)
        assert monitor.hrz == 2 and monitor.signals == ("x",)
        v = Verdicts.concat([monitor.push_many({"x": [0.0, 3.0]}), monitor.finish()])
        assert v.robustness.tolist() == [2.0, 2.0]
    assert isinstance(Monitor(A.Const(True)).formula, A.Const)


# ---------------------------------------------------------------- follow()


def writer(out, json_lines=False):
    """What the CLI does with each formula's new verdicts: render them, a line each."""

    def write(name, verdicts):
        for line in verdict_lines(name, verdicts, json_lines):
            out.write(line + "\n")

    return write


PATROL = stlc.load_spec("specs/patrol.stl")
CSV = "t,x,y\n" + "".join(
    f"{k},{2.5 if k % 2 == 0 else 1.5},{2.5 if k % 2 == 0 else 3.5}\n" for k in range(14)
)


def test_follow_prints_each_verdict_as_it_becomes_final():
    out = io.StringIO()
    lines = CSV.splitlines(keepends=True)

    def feed():
        for k, line in enumerate(lines):
            # before line k is read, data rows 0..k-2 are in: verdicts t <= k - 2 - 13 are out
            assert out.getvalue().count("\n") == max(k - 14, 0)
            yield line

    follow(PATROL.formulas, 1, feed(), writer(out))
    text = out.getvalue().splitlines()
    assert len(text) == 14
    assert text[0] == "patrol: t=0 satisfied rho=0.5 theta-=1.0 rho_delta=0.5"


def test_follow_json_lines_and_infinities():
    out = io.StringIO()
    follow({"f": "F[0,2) x > 0", "g": "true"}, None, ["x\n", "1\n", "-1\n"], writer(out, True))
    rows = [json.loads(line) for line in out.getvalue().splitlines()]
    assert [(r["name"], r["t"]) for r in rows] == [("g", 0), ("f", 0), ("g", 1), ("f", 1)]
    expected = {"t": 0, "name": "f", "satisfied": True, "robustness": 1.0, "theta_left": "inf"}
    assert rows[1] == expected
    assert rows[0]["robustness"] == "inf" and "delayed_robustness" not in rows[0]


def test_follow_a_malformed_row_names_its_line_and_keeps_what_was_printed():
    out = io.StringIO()
    lines = ["time,x\n", "0,1\n", "1,2\n", "\n", "2,oops\n", "3,4\n"]
    with pytest.raises(TraceError, match=r"<stdin>:5: column 'x' is not a number: 'oops'"):
        follow({"p": "x > 0"}, 2, lines, writer(out))
    assert out.getvalue().splitlines() == [
        "p: t=0 satisfied rho=1.0 theta-=inf rho_delta=1.0",
        "p: t=1 satisfied rho=2.0 theta-=inf rho_delta=1.0",
    ]
    for bad, message in [
        (["x\n", "1,2\n"], "<stdin>:2: expected 1 values, got 2"),
        (["x\n", "nan\n"], "<stdin>:2: column 'x' is nan"),
        (["y\n", "1\n"], "<stdin>:1: the header has no column 'x'"),
        (["x,x\n"], "duplicate"),
        (["1.5\n"], "found the number"),
        ([], "empty"),
        (["x\n", '"1\n'], "malformed CSV"),
    ]:
        with pytest.raises(TraceError, match=message):
            follow({"p": "x > 0"}, None, bad, writer(io.StringIO()), source="<stdin>")


def test_follow_division_by_zero_names_the_line():
    out = io.StringIO()
    with pytest.raises(TraceError, match=r"in.csv:3: 'x / y > 0' is undefined \(NaN\) at sample 1"):
        follow({"p": "x / y > 0"}, None, ["x,y\n", "1,1\n", "0,0\n"], writer(out), source="in.csv")
    assert out.getvalue() == "p: t=0 satisfied rho=1.0 theta-=inf\n"


def test_follow_reads_a_time_column_that_is_a_signal():
    out = io.StringIO()
    follow({"p": "x > 1"}, None, ["time,x\n", "2024-01-01T00:00,2\n"], writer(out))
    assert out.getvalue() == "p: t=0 satisfied rho=1.0 theta-=inf\n"
    out = io.StringIO()
    follow({"p": "t > 1"}, None, ["t\n", "1\n", "2\n"], writer(out))
    assert out.getvalue().splitlines()[1] == "p: t=1 satisfied rho=1.0 theta-=0.0"
    with pytest.raises(StlcError, match="nothing to follow"):
        follow({}, None, ["x\n"], writer(io.StringIO()))
