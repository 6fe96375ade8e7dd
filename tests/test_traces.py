"""Traces as users hold them and per-sample output.

Every form of trace (a mapping, a data frame, a dict of Series, a structured array, a 2-D array
with signals=) gives what the dict gives, in every function that takes a trace; bad input is a
TraceError that says what is wrong. pandas is optional: the data-frame path is exercised by a
minimal duck-typed stand-in always, and by pandas itself when it is installed.
`delayed_robustness_signal` equals the point function at every t. `stlc monitor --all` and
`--plot` through the CLI.
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.cli import main
from stlc.errors import StlcError, TraceError
from stlc.report import SAMPLE_COLUMNS, sample_lines
from stlc.semantics.api import satisfied_signal
from stlc.semantics.measures import MeasureSignals, measure_signals, measures
from stlc.syntax.horizon import hrz

ROOT = Path(__file__).resolve().parents[1]
PNG = b"\x89PNG\r\n\x1a\n"
PHI = "G[0,3) (F[0,2) x > 0.5 & y < 0.8)"
X = np.array([0.0, 1.0, 0.25, 0.75, 1.0, 0.0, 0.5, 1.0, 0.0, 0.75])
Y = np.array([0.5, 0.25, 1.0, 0.0, 0.5, 0.75, 0.25, 0.5, 1.0, 0.0])
TRACE = {"x": X, "y": Y}


class Column:
    """The least a Series offers: to_numpy(), and an index to compare (no shape, no len)."""

    def __init__(self, values, index=None):
        self._values = np.asarray(values)
        self.index = Index(range(len(self._values))) if index is None else index

    def to_numpy(self):
        return self._values


class Index:
    def __init__(self, labels):
        self.labels = list(labels)

    def __len__(self):
        return len(self.labels)

    def equals(self, other):
        return self.labels == other.labels


class Frame:
    """The least a data frame offers stlc: `.columns`, and `frame[name]` gives a column."""

    def __init__(self, data):
        self._data = dict(data)

    @property
    def columns(self):
        return list(self._data)

    def __getitem__(self, name):
        return Column(self._data[name])


def structured(trace, extra=()):
    fields = [(name, np.float64) for name in trace] + list(extra)
    out = np.zeros(len(next(iter(trace.values()))), dtype=fields)
    for name, values in trace.items():
        out[name] = values
    return out


def forms(trace):
    """(trace, signals=) of every form, holding the samples of `trace`."""
    names = list(trace)
    array = np.column_stack([trace[n] for n in names])
    return {
        "dict": (trace, None),
        "lists": ({k: v.tolist() for k, v in trace.items()}, None),
        "frame": (Frame(trace), None),
        "series": ({k: Column(v) for k, v in trace.items()}, None),
        "structured": (structured(trace), None),
        "array": (array, names),
        "nested lists": (array.tolist(), names),
    }


def every_measure(trace, signals):
    """Every public function that takes a trace, at a few instants and at every sample."""
    kw = {"signals": signals}
    last = len(X) - hrz(stlc.parse(PHI))
    monitor = stlc.Monitor(PHI, delta=2)
    online = stlc.Verdicts.concat([monitor.push_many(trace, **kw), monitor.finish()])
    return {
        "rho": [stlc.robustness(PHI, trace, t, **kw) for t in range(last + 1)],
        "sat": [stlc.satisfied(PHI, trace, t, **kw) for t in range(last + 1)],
        "theta": [stlc.temporal_robustness(PHI, trace, t, side="right", **kw) for t in (0, 2)],
        "delayed": [stlc.delayed_robustness(PHI, trace, 2, t, **kw) for t in (0, last)],
        "rho signal": stlc.robustness_signal(PHI, trace, **kw).tolist(),
        "sat signal": satisfied_signal(PHI, trace, **kw).tolist(),
        "theta signal": stlc.temporal_robustness_signal(PHI, trace, **kw).tolist(),
        "delayed signal": stlc.delayed_robustness_signal(PHI, trace, 2, **kw).tolist(),
        "online rho": online.robustness.tolist(),
        "online delayed": online.delayed_robustness.tolist(),
    }


# ---------------------------------------------------------------- the forms of a trace


@pytest.mark.parametrize("form", list(forms(TRACE)))
def test_every_form_gives_what_the_dict_gives(form):
    trace, signals = forms(TRACE)[form]
    assert every_measure(trace, signals) == every_measure(TRACE, None)


def test_the_other_columns_are_neither_converted_nor_checked():
    text = np.array(["a", "b"] * 5)
    frame = Frame({"label": text, **TRACE, "when": np.arange(10).astype("datetime64[s]")})
    assert (
        stlc.robustness_signal(PHI, frame).tolist() == stlc.robustness_signal(PHI, TRACE).tolist()
    )
    record = structured(TRACE, [("label", "U3")])
    assert stlc.robustness(PHI, record) == stlc.robustness(PHI, TRACE)
    with pytest.raises(TraceError, match="signal 'label' is not numeric: its dtype is <U1"):
        stlc.robustness("label > 0", frame)


def test_column_names_and_booleans():
    from stlc.semantics.trace import as_trace

    frame = Frame({1: [1.0, -1.0], "ok": np.array([True, False])})
    assert list(as_trace(frame)) == ["1", "ok"]  # names are read as text
    assert as_trace(frame)["ok"].tolist() == [1.0, 0.0]
    assert satisfied_signal("ok", frame).tolist() == [True, False]


def test_a_formula_over_constants_takes_its_length_from_any_form():
    assert (
        stlc.robustness_signal("true", np.zeros((3, 2)), signals=["a", "b"]).tolist()
        == [math.inf] * 3
    )
    assert len(stlc.robustness_signal("false", Frame({"a": [1.0, 2.0]}))) == 2


def test_batched_arrays_with_signals():
    from stlc.semantics.api import robustness_batch

    rollouts = np.stack([np.column_stack([X, Y]), np.column_stack([Y, X])])  # (2, n, 2)
    rho = robustness_batch(PHI, rollouts, signals=["x", "y"])
    assert rho.tolist() == [stlc.robustness(PHI, TRACE), stlc.robustness(PHI, {"x": Y, "y": X})]


@pytest.mark.parametrize(
    ("trace", "signals", "message"),
    [
        # bad shapes
        (np.zeros(10), ["x"], r"signals= needs a 2-D array .* got shape \(10,\)"),
        (np.zeros((10, 2)), None, "a trace is a mapping .* a 2-D array with signals="),
        ("x,y", None, "got str"),
        (Frame({"x": np.zeros((10, 2)), "y": Y}), None, r"signal 'x' must be a 1-D array"),
        ({"x": 1.0, "y": Y}, None, "signal 'x' must be a 1-D array, got a single value"),
        (Frame({"x": [], "y": []}), None, "signal 'x' has no samples"),
        (np.zeros((0, 2)), ["x", "y"], "has no samples"),
        # missing signals
        (Frame({"x": X}), None, r"the trace has no signal 'y' \(it has: x\)"),
        (structured({"x": X, "yy": Y}), None, "has no signal 'y'"),
        (np.zeros((10, 2)), ["x", "z"], "has no signal 'y'"),
        (Frame({}), None, "no signals: it needs at least one column"),
        # non-numeric dtypes
        (Frame({"x": X.astype(str), "y": Y}), None, "'x' is not numeric: its dtype is <U"),
        ({"x": np.arange(10).astype("datetime64[D]"), "y": Y}, None, "dtype is datetime64"),
        ({"x": X + 1j, "y": Y}, None, "'x' is not numeric: its dtype is complex128"),
        ({"x": [1.0, "2"] * 5, "y": Y}, None, "'x' is not numeric"),
        ({"x": np.array([*X[:9], object()], dtype=object), "y": Y}, None, "it holds <object"),
        (structured({"x": X}, [("y", "U2")]), None, "'y' is not numeric"),
        # lengths and names
        ({"x": X, "y": Y[:4]}, None, "unequal lengths: 'x' has 10 samples, 'y' has 4"),
        (np.zeros((10, 3)), ["x", "y"], "the array has 3 columns but signals= names 2 signals"),
        (np.zeros((10, 2)), "xy", "signals= is a list of signal names"),
        (np.zeros((10, 2)), ["x", "x"], "signals= names 'x' twice"),
        (TRACE, ["x", "y"], "signals= names the columns of a 2-D array; this trace is a mapping"),
        (Frame(TRACE), ["x", "y"], "this trace is a Frame"),
        # values
        (Frame({"x": [*X[:9], math.nan], "y": Y}), None, "'x' has a non-finite value nan at"),
        (np.column_stack([X, [math.inf, *Y[1:]]]), ["x", "y"], "'y' has a non-finite value inf"),
    ],
)
def test_bad_traces_say_what_is_wrong(trace, signals, message):
    with pytest.raises(TraceError, match=message):
        stlc.robustness(PHI, trace, signals=signals)


@pytest.mark.parametrize(
    ("trace", "signals", "hint"),
    [
        (np.zeros((2, 10)), ["x", "y"], "rows are samples and columns signals: pass array.T"),
        (np.zeros((10, 2)), None, "a 2-D array needs names: signals=[...]"),
        (Column(X), None, "a Series is one signal: pass {name: series}, or a DataFrame"),
        (Frame({"x": X, "yy": Y}), None, "did you mean 'yy'?"),
        ({"x": [math.nan] * 10, "y": Y}, None, "NaN is a missing value: fill or drop it first"),
    ],
)
def test_hints(trace, signals, hint):
    with pytest.raises(TraceError) as err:
        stlc.robustness(PHI, trace, signals=signals)
    assert hint in err.value.hint


def test_series_with_different_indexes_are_refused():
    shifted = Column(Y, Index(range(1, 11)))
    with pytest.raises(TraceError, match="the Series 'x' and 'y' have different indexes") as err:
        stlc.robustness(PHI, {"x": Column(X), "y": shifted})
    assert "DataFrame" in err.value.hint
    same = {"x": Column(X, Index("abcdefghij")), "y": Column(Y, Index("abcdefghij"))}
    assert stlc.robustness(PHI, same) == stlc.robustness(PHI, TRACE)


def test_a_frame_with_two_columns_of_one_name():
    class Twice(Frame):
        @property
        def columns(self):
            return ["x", "y", "x"]

    with pytest.raises(TraceError, match="the trace has two columns named 'x'"):
        stlc.robustness(PHI, Twice(TRACE))


def test_monitor_chunks_in_every_form():  # each form's verdicts: in every_measure above
    monitor = stlc.Monitor(PHI)
    with pytest.raises(TraceError, match="the chunk has no signal 'y'"):
        monitor.push_many(Frame({"x": X}))
    with pytest.raises(TraceError, match="a chunk is a mapping"):
        monitor.push_many(np.zeros((3, 2)))
    assert len(monitor.push_many(np.zeros((0, 2)), signals=["x", "y"])) == 0
    with pytest.raises(TraceError, match="'y' has a non-finite value nan at sample 1"):
        monitor.push_many(np.array([[1.0, 0.0], [1.0, math.nan]]), signals=["x", "y"])
    assert monitor.samples == 1  # the sample before the bad one is kept, as for a dict


# ---------------------------------------------------------------- pandas itself


def test_pandas_frames_and_series():
    pd = pytest.importorskip("pandas")
    frame = pd.DataFrame({"time": pd.date_range("2024", periods=10, freq="s"), **TRACE})
    frame.index = range(100, 110)  # never read: samples are taken by position
    assert every_measure(frame, None) == every_measure(TRACE, None)
    assert every_measure(dict(frame.items()), None) == every_measure(TRACE, None)
    with pytest.raises(TraceError, match="different indexes"):
        stlc.robustness(PHI, {"x": pd.Series(X), "y": pd.Series(Y, index=range(1, 11))})
    with pytest.raises(TraceError, match="'time' is not numeric"):
        stlc.robustness("time > 0", frame)
    nullable = pd.DataFrame({"x": pd.array([1, None, 3] * 3 + [1], dtype="Float64"), "y": Y})
    with pytest.raises(TraceError, match=r"'x' is not numeric|'x' has a non-finite value"):
        stlc.robustness(PHI, nullable)


# ---------------------------------------------------------------- rho_delta at every t


@st.composite
def formula_trace_delta(draw):
    phi = draw(sst.formulas(("x", "y"), atoms=("x",), max_leaves=5, max_bound=4))
    n = draw(st.integers(hrz(phi), hrz(phi) + 10))
    trace = draw(sst.traces(("x", "y"), min_length=n, max_length=n))
    return phi, trace, draw(st.integers(0, 6))


@given(formula_trace_delta())
def test_delayed_robustness_signal_is_the_point_function_at_every_t(case):
    phi, trace, delta = case
    signal = stlc.delayed_robustness_signal(phi, trace, delta)
    n = len(trace["x"])
    assert signal.shape == (n,)
    valid = range(n - hrz(phi) + 1)  # the instants the point function accepts
    assert signal[list(valid)].tolist() == [
        stlc.delayed_robustness(phi, trace, delta, t) for t in valid
    ]
    # every t, past the end too, is the online monitor's (it holds the last sample at the end)
    monitor = stlc.Monitor(phi, delta)
    online = stlc.Verdicts.concat([monitor.push_many(trace), monitor.finish()])
    assert online.delayed_robustness.tolist() == signal.tolist()


def test_delayed_robustness_signal_golden_and_options():
    x = {"x": np.array([3, 1, 4, 1, 5, 9, 2, 6], dtype=float)}  # rho(x > 2) = x - 2
    # rho(F[0,2) x > 2) = [1, 2, 2, 3, 7, 7, 4, 4], held before t = 0: min over t-2..t
    assert stlc.delayed_robustness_signal("F[0,2) x > 2", x, 2).tolist() == [1, 1, 1, 2, 2, 3, 4, 4]
    assert stlc.delayed_robustness_signal("x > 2", x, 0).tolist() == (x["x"] - 2).tolist()
    assert "delayed_robustness_signal" in stlc.__all__
    for delta in (-1, 1.5, True, None):
        with pytest.raises(StlcError, match="delta must be an integer >= 0"):
            stlc.delayed_robustness_signal("x > 2", x, delta)
    with pytest.raises(TraceError, match="too short"):
        stlc.delayed_robustness_signal("F[0,9) x > 2", x, 1)
    batch = {"x": np.stack([x["x"], x["x"][::-1]])}  # leading batch axes, as the signals take
    rows = stlc.delayed_robustness_signal("F[0,2) x > 2", batch, 3)
    assert (
        rows[1].tolist()
        == stlc.delayed_robustness_signal("F[0,2) x > 2", {"x": x["x"][::-1]}, 3).tolist()
    )


def test_measure_signals_are_the_point_measures():
    spec = stlc.loads_spec(f"spec phi := {PHI}")
    every = measure_signals(spec["phi"], np.column_stack([X, Y]), 1, signals=["x", "y"])
    assert every.signals == ("x", "y") and len(every) == 10
    for t in range(len(X) - hrz(stlc.parse(PHI)) + 1):
        m = measures(spec["phi"], TRACE, t, 1)
        got = (every.satisfied[t], every.robustness[t], every.theta_left[t], every.theta_right[t])
        assert got == (m.satisfied, m.robustness, m.theta_left, m.theta_right)
        assert every.delayed_robustness[t] == m.delayed_robustness


def test_sample_lines_write_non_finite_values():
    columns = [[True, False], [math.inf, -0.5], [-math.inf, 2.0], [math.nan, 1.0]]
    m = MeasureSignals("phi", ("x",), *map(np.array, columns), None)
    assert list(sample_lines([m], json_lines=False)) == [
        "name,t,satisfied,robustness,theta_left,theta_right",
        "phi,0,true,inf,-inf,nan",
        "phi,1,false,-0.5,2.0,1.0",
    ]
    first = json.loads(next(iter(sample_lines([m], json_lines=True))))
    assert list(first) == ["name", "t", "satisfied", "robustness", "theta_left", "theta_right"]
    assert list(first.values()) == ["phi", 0, True, "inf", "-inf", "nan"]


# ---------------------------------------------------------------- stlc monitor --all, --plot


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def files(tmp_path):
    spec = tmp_path / "two.stl"
    spec.write_text(f"spec phi := {PHI}\nspec top := true\n")
    trace = tmp_path / "trace.csv"
    rows = [f"{t},{x},{y}" for t, (x, y) in enumerate(zip(X, Y, strict=True))]
    trace.write_text("time,x,y\n" + "\n".join(rows) + "\n")
    return spec, trace


def test_monitor_all_csv(capsys, files):
    spec, trace = files
    code, out, err = run(capsys, "monitor", spec, trace, "--all", "--delta", "2")
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0] == "name,t,satisfied,robustness,theta_left,theta_right,delayed_robustness"
    assert len(lines) == 1 + 2 * len(X)  # one row per formula and sample
    rows = [line.split(",") for line in lines[1:]]
    phi = [r for r in rows if r[0] == "phi"]
    assert [int(r[1]) for r in phi] == list(range(len(X)))
    assert [r[2] == "true" for r in phi] == satisfied_signal(PHI, TRACE).tolist()
    assert [float(r[3]) for r in phi] == stlc.robustness_signal(PHI, TRACE).tolist()
    assert [float(r[4]) for r in phi] == stlc.temporal_robustness_signal(PHI, TRACE).tolist()
    right = stlc.temporal_robustness_signal(PHI, TRACE, side="right")
    assert [float(r[5]) for r in phi] == right.tolist()
    assert [float(r[6]) for r in phi] == stlc.delayed_robustness_signal(PHI, TRACE, 2).tolist()
    assert rows[len(X)] == ["top", "0", "true", "inf", "inf", "inf", "inf"]


def test_monitor_all_json_lines_match_follow(capsys, files):
    spec, trace = files
    code, out, err = run(capsys, "monitor", spec, trace, "--all", "--json", "--delta", "1")
    assert code == 0, err
    every = [json.loads(line) for line in out.splitlines()]
    assert list(every[-1]) == [*SAMPLE_COLUMNS, "delayed_robustness"]
    assert list(every[-1].values()) == ["top", 9, True, *["inf"] * 4]
    code, out, _ = run(capsys, "monitor", spec, trace, "--follow", "--json", "--delta", "1")
    followed = [json.loads(line) for line in out.splitlines()]
    key = lambda r: (r["name"], r["t"])  # noqa: E731
    assert sorted(followed, key=key) == [
        {k: v for k, v in r.items() if k != "theta_right"} for r in sorted(every, key=key)
    ]


def test_monitor_all_output_file(capsys, files, tmp_path):
    spec, trace = files
    code, shown, _ = run(capsys, "monitor", spec, trace, "--all", "--spec", "phi")
    out = tmp_path / "out.csv"
    out.write_text("old\n")
    code, printed, err = run(capsys, "monitor", spec, trace, "--all", "--spec", "phi", "-o", out)
    assert code == 0, err
    assert printed == ""
    assert out.read_text() == shown
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv", "trace.csv", "two.stl"]
    code, _, err = run(capsys, "monitor", spec, trace, "--json", "-o", out)  # the report too
    assert code == 0, err
    assert json.loads(out.read_text())["specs"][0]["name"] == "phi"


def test_monitor_plot(capsys, files, tmp_path):
    spec, trace = files
    png = tmp_path / "plots" / "monitor.png"
    png.parent.mkdir()
    code, out, err = run(capsys, "monitor", spec, trace, "--plot", png, "--delta", "1")
    assert code == 0, err
    assert out.startswith("phi: ")  # --plot alone prints the usual report as well
    data = png.read_bytes()
    assert data.startswith(PNG) and len(data) > 20_000  # four panels, not an empty figure
    assert [p.name for p in png.parent.iterdir()] == ["monitor.png"]  # no temporary left
    code, out, err = run(capsys, "monitor", spec, trace, "--all", "--plot", png, "--json")
    assert code == 0, err
    assert len(out.splitlines()) == 2 * len(X)


@pytest.mark.parametrize(
    ("extra", "code", "message"),
    [
        (["--all", "--follow"], 2, "--all does not apply with --follow"),
        (["--plot", "x.png", "--follow"], 2, "--plot does not apply with --follow"),
        (["-o", "x.csv", "--follow"], 2, "-o does not apply with --follow"),
        (["--all", "--at", "2"], 2, "--at does not apply with --all"),
        (["--all", "-o", "same.png", "--plot", "same.png"], 2, "-o and --plot name the same"),
        (["--all", "-o", "TRACE"], 1, "it is the trace file"),
        (["--plot", "SPEC"], 1, "it is the spec file"),
        (["--all", "-o", "missing/out.csv"], 1, "the directory missing does not exist"),
    ],
)
def test_monitor_all_bad_options(capsys, files, extra, code, message, monkeypatch):
    spec, trace = files
    monkeypatch.chdir(trace.parent)
    extra = [{"TRACE": trace, "SPEC": spec}.get(e, e) for e in extra]
    before = trace.read_text()
    got, out, err = run(capsys, "monitor", spec, trace, *extra)
    assert (got, out) == (code, "")
    assert message in err
    assert trace.read_text() == before


def test_monitor_all_in_a_process(tmp_path):
    out = tmp_path / "every.jsonl"
    argv = ["monitor", "specs/patrol.stl", "examples/patrol_trace.csv", "--all", "--json"]
    done = subprocess.run(
        [sys.executable, "-m", "stlc.cli", *argv, "--delta", "1", "-o", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert (done.returncode, done.stdout, done.stderr) == (0, "", "")
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    trace = stlc.load_csv(ROOT / "examples/patrol_trace.csv")
    spec = stlc.load_spec(ROOT / "specs/patrol.stl")
    assert [r["delayed_robustness"] for r in rows] == (
        stlc.delayed_robustness_signal(spec["patrol"], trace, 1).tolist()
    )
