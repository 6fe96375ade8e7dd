"""The online monitor on the whole language: past-time operators (O, H, S, bounded and not) and
the functions abs/min/max, against stlc's offline semantics on every prefix of a stream."""

import copy
import pickle
import tracemalloc

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from stlc import strategies as sst
from stlc.errors import StlcError
from stlc.monitor.nodes import shown_nodes
from stlc.monitor.online import Monitor, Verdicts
from stlc.semantics.api import robustness_signal, satisfied_signal
from stlc.syntax import ast as A
from stlc.syntax.horizon import hrz
from stlc.syntax.parser import parse
from tests.test_online import assert_equals_offline, rows

SIGNALS = ("x", "y")


FORMULAS = sst.formulas(SIGNALS, atoms=("x",), max_leaves=6, max_bound=4, past=True, functions=True)


@st.composite
def cases(draw, extra=10):
    """A formula with past-time operators and functions, a trace, a delay bound."""
    phi = draw(FORMULAS)
    n = draw(st.integers(1, hrz(phi) + extra))
    trace = draw(sst.traces(SIGNALS, min_length=n, max_length=n))
    delta = draw(st.none() | st.integers(0, 4))
    return phi, trace, delta


def _prefix(trace, k):
    return {name: v[:k] for name, v in trace.items()}


@given(cases())
def test_every_prefix_finished_equals_offline_on_that_prefix(case):
    """After each sample, a copy of the monitor is finished: its verdicts with those so far are
    rho, the Boolean semantics, theta- and rho_delta of the prefix, at every t."""
    phi, trace, delta = case
    monitor, parts, h = Monitor(phi, delta), [], hrz(phi)
    for k, sample in enumerate(rows(trace), 1):
        got = monitor.push(sample)
        assert got.t.tolist() == ([k - h] if k >= h else [])  # latency hrz - 1, 0 if purely past
        parts.append(got)
        twin = copy.deepcopy(monitor)
        assert_equals_offline(
            Verdicts.concat([*parts, twin.finish()]), phi, _prefix(trace, k), delta
        )


@given(cases(extra=25), st.lists(st.integers(1, 9), min_size=1, max_size=6))
def test_push_push_values_and_push_many_agree(case, sizes):
    phi, trace, delta = case
    one, positional, many = Monitor(phi, delta), Monitor(phi, delta), Monitor(phi, delta)
    a = [one.push(sample) for sample in rows(trace)]
    order = one.signals
    b = [positional.push_values(*(s[name] for name in order)) for s in rows(trace)]
    c, start, k, n = [], 0, 0, len(trace["x"])
    while start < n:
        size, k = sizes[k % len(sizes)], k + 1
        c.append(many.push_many({name: v[start : start + size] for name, v in trace.items()}))
        start += size
    for parts, m in ((a, one), (b, positional), (c, many)):
        parts.append(m.finish())
        assert_equals_offline(Verdicts.concat(parts), phi, trace, delta)


@pytest.mark.parametrize(
    "text",
    [
        "O[0,3) x > 0",
        "H x > 0",
        "(x > 0) S[2,5) (y > 0)",
        "(x > 0) S (y > 0.5)",
        "F[0,3) O[2,5) (abs(x) > min(x, y))",
        "H[3,6) F[0,2) max(x, 2 * y) - 1 > 0",
        "G[0,4) ((x > 0) S[0,7) (y > 0)) | O (abs(x - y) < 0.25)",
    ],
)
def test_golden_formulas_equal_offline_in_odd_chunks(text):
    rng = np.random.default_rng(3)
    trace = {name: np.round(rng.uniform(-2, 2, 300) * 4) / 4 for name in SIGNALS}
    phi = parse(text)
    monitor, parts, start = Monitor(phi, delta=3, nodes="all"), [], 0
    while start < 300:
        size = int(rng.integers(1, 40))
        parts.append(monitor.push_many({k: v[start : start + size] for k, v in trace.items()}))
        start += size
    parts.append(monitor.finish())
    whole = Verdicts.concat(parts)
    assert_equals_offline(whole, phi, trace, 3, every=7)
    names, subs = shown_nodes(phi, phi, "all")
    for name, sub in zip(names, subs, strict=True):  # every sub-formula, past ones too
        assert np.array_equal(whole.nodes[name], robustness_signal(sub, trace)), name


def test_a_purely_past_formula_is_decided_at_the_sample_itself():
    monitor = Monitor("(x > 0) S[0,4) (y > 0)")
    assert monitor.hrz == 1
    got = monitor.push({"x": 1.0, "y": 2.0})
    assert got.t.tolist() == [0] and got.robustness.tolist() == [2.0]
    got = monitor.push({"x": -1.0, "y": -3.0})
    assert got.t.tolist() == [1] and got.robustness.tolist() == [-1.0]
    assert len(monitor.finish()) == 0


def test_past_inside_future_waits_for_the_future_only():
    monitor = Monitor("F[0,3) O[0,10) x > 0")  # hrz 3: two samples late, whatever the past
    out = [monitor.push({"x": float(v)}) for v in (-1, -1, -1, 2, -1)]
    assert [v.t.tolist() for v in out] == [[], [], [0], [1], [2]]
    rest = monitor.finish()
    expected = robustness_signal("F[0,3) O[0,10) x > 0", {"x": np.array([-1, -1, -1, 2, -1.0])})
    assert np.array_equal(Verdicts.concat([*out, rest]).robustness, expected)


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_copy_mid_stream_behaves_like_the_original(how):
    text = "((x > 0) S[1,50) (y > 0.5)) & H (abs(x) < 3) | O[5,20) min(x, y) > 1"
    rng = np.random.default_rng(5)
    trace = {name: rng.uniform(-2, 2, 400) for name in SIGNALS}
    original = Monitor(text, delta=2)
    head = [original.push_many(_prefix(trace, 130))]
    head += [original.push({k: float(v[i]) for k, v in trace.items()}) for i in range(130, 140)]
    twin = copy.deepcopy(original) if how == "deepcopy" else pickle.loads(pickle.dumps(original))
    mine, theirs = [], []
    for i in range(140, 400):
        sample = {k: float(v[i]) for k, v in trace.items()}
        mine.append(original.push(sample))
        theirs.append(twin.push(sample))
    mine.append(original.finish())
    theirs.append(twin.finish())
    a, b = Verdicts.concat([*head, *mine]), Verdicts.concat([*head, *theirs])
    assert np.array_equal(a.robustness, b.robustness)
    assert np.array_equal(a.delayed_robustness, b.delayed_robustness)
    assert np.array_equal(a.robustness, robustness_signal(text, trace))
    assert np.array_equal(a.satisfied, satisfied_signal(text, trace))


def test_unbounded_past_keeps_its_memory_constant_on_a_long_stream():
    text = "((x > 0) S (y > 0.9)) & H (x > -5) | O (y > 0.999)"
    monitor = Monitor(text)
    size = monitor._ints.size + monitor._floats.size
    rng = np.random.default_rng(2)
    chunk = {"x": rng.random(10_000), "y": rng.random(10_000)}
    monitor.push_many(chunk)
    tracemalloc.start()
    for _ in range(100):  # a million samples: nothing kept but the verdicts handed out
        monitor.push_many(chunk)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 4 * 10_000 * 8 * 4  # about one chunk's verdicts, not the stream
    assert monitor._ints.size + monitor._floats.size == size
    assert monitor.samples == 1_010_000


def test_a_bounded_past_window_state_is_linear_in_its_window():
    small, large = Monitor("O[0,10) x > 0"), Monitor("O[0,10000) x > 0")
    assert large._floats.size - small._floats.size < 2 * 16384 + 100
    assert large.hrz == 1


def test_functions_evaluate_as_numpy_does():
    trace = {"x": np.array([-2.0, -0.0, 0.0, 1.5, 3.0]), "y": np.array([0.0, -0.0, 1.0, -1.0, 3.0])}
    for text in [
        "abs(x) > 1",
        "min(x, y) >= 0",
        "max(x, -y) < 1",
        "abs(min(x, y) - max(y, 1)) > 2",
    ]:
        monitor = Monitor(text)
        got = Verdicts.concat([monitor.push_many(trace), monitor.finish()])
        assert np.array_equal(got.robustness, robustness_signal(text, trace)), text
        assert np.array_equal(got.satisfied, satisfied_signal(text, trace)), text


def test_nan_in_a_function_is_the_offline_error_and_the_stream_goes_on():
    monitor = Monitor("abs(x / y) > 1")
    assert len(monitor.push({"x": 2.0, "y": 1.0})) == 1
    with pytest.raises(StlcError, match="undefined"):
        monitor.push({"x": 0.0, "y": 0.0})
    assert monitor.push({"x": 1.0, "y": 4.0}).robustness.tolist() == [-0.75]


def test_an_ast_with_a_call_is_accepted():
    phi = A.Compare((A.Call("abs", (A.Var("x"),)), A.Num(1.0)), (">",))
    monitor = Monitor(phi)
    assert monitor.push({"x": -3.0}).robustness.tolist() == [2.0]
