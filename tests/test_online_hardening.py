"""The online monitor under hostile use: copies, memory budgets, rejected chunks, --follow on
bad input and full outputs, the offline --all/--plot budget, byte-order marks; and the paths
that make it fast (push_values, batched --follow output, until by blocks)."""

import copy
import io
import json
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

import stlc
from stlc.errors import StlcError, TraceError
from stlc.monitor import follow as F
from stlc.monitor.csvfile import load_csv
from stlc.monitor.online import Monitor
from stlc.monitor.verdicts import Verdicts
from stlc.report import verdict_lines
from stlc.semantics.api import robustness_signal, satisfied_signal

BENCH = "G[0,100) (F[0,10) (x > 0.5) & y < 0.8)"
SPEC = "signal x\nspec p := F[0,2) x > 0\n"


def _trace(n, seed=0):
    rng = np.random.default_rng(seed)
    return {"x": rng.random(n) - 0.3, "y": rng.random(n)}


def _all(monitor, trace, first=0):
    parts = [monitor.push_many({k: v[first:] for k, v in trace.items()}), monitor.finish()]
    return Verdicts.concat(parts)


# ---------------------------------------------------------------- copies


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
@pytest.mark.parametrize("delta", [None, 2])
def test_a_copy_behaves_exactly_like_the_original(how, delta):
    trace = _trace(400)
    original = Monitor(BENCH, delta, nodes=True)
    head = [original.push_many({k: v[:150] for k, v in trace.items()})]
    for i in range(150, 160):
        head.append(original.push({k: float(v[i]) for k, v in trace.items()}))
    twin = copy.deepcopy(original) if how == "deepcopy" else pickle.loads(pickle.dumps(original))
    assert twin.samples == original.samples == 160
    mine, theirs = [], []
    for i in range(160, 300):  # single pushes after the copy: the copy's own sample row
        sample = {k: float(v[i]) for k, v in trace.items()}
        mine.append(original.push(sample))
        theirs.append(twin.push(sample))
    rest = {k: v[300:] for k, v in trace.items()}
    mine += [original.push_many(rest), original.finish()]
    theirs += [twin.push_many(rest), twin.finish()]
    a, b = Verdicts.concat(mine), Verdicts.concat(theirs)
    assert np.array_equal(a.robustness, b.robustness) and np.array_equal(a.t, b.t)
    assert np.array_equal(a.nodes["formula"], b.nodes["formula"])
    whole = Verdicts.concat([*head, *mine])
    assert np.array_equal(whole.robustness, robustness_signal(BENCH, trace))
    v = pickle.loads(pickle.dumps(mine[0]))  # one verdict of a shared block pickles alone
    assert v.t.tolist() == mine[0].t.tolist() and len(pickle.dumps(mine[0])) < 1000


def test_the_product_tracker_copy_pays_like_the_original():
    from stlc.compiler.exact import compile_exact
    from stlc.monitor.product import ProductTracker

    objective = compile_exact(stlc.load_spec("specs/patrol.stl"), "2", 1, "patrol")
    one = ProductTracker(objective)
    rows = [{"x": 2.5, "y": 2.5}, {"x": 1.5, "y": 3.5}] * 20
    for r in rows[:3]:
        one.push(r)
    two = copy.deepcopy(one)
    for r in rows[3 : objective.last + 1]:
        one.push(r)
        two.push(r)
    assert one.value() == two.value()


# ---------------------------------------------------------------- memory


def test_a_monitor_that_would_not_fit_the_budget_is_refused_before_it_allocates(monkeypatch):
    monkeypatch.setenv("STLC_MAX_MEMORY", "256M")
    for formula in ("F[0,20000000) x > 0", "F[0,1000000000) x > 0", "x U[0,20000000) y > 0"):
        with pytest.raises(StlcError, match=r"online monitor .* would need about"):
            Monitor(formula)
    with pytest.raises(StlcError, match="would need about"):
        Monitor("x > 0", delta=100_000_000)
    assert Monitor("F[0,100000) x > 0").hrz == 100_000  # a large window that fits is fine


def test_follow_refuses_a_monitor_beyond_the_budget(tmp_path):
    spec = tmp_path / "big.stl"
    spec.write_text("signal x\nspec p := F[0,1000000000) x > 0\n")
    proc = _cli(["monitor", str(spec), "-", "--follow"], b"x\n1\n")
    assert proc.returncode == 1 and b"would need about" in proc.stderr, proc.stderr
    assert b"Traceback" not in proc.stderr


# ---------------------------------------------------------------- a rejected chunk


@pytest.mark.parametrize("bad", [1, 5, 37])
def test_finish_after_a_rejected_chunk_holds_the_last_accepted_sample(bad):
    trace = _trace(60, seed=bad)
    phi = "F[0,7) (x / y > 0.1) & G[0,3) y > 0.2"
    x, y = trace["x"].copy(), trace["y"].copy()
    x[bad] = y[bad] = 0.0  # 0 / 0: undefined at sample `bad`
    monitor = Monitor(phi)
    with pytest.raises(TraceError, match=f"at sample {bad}"):
        monitor.push_many({"x": x, "y": y})
    assert monitor.samples == bad
    got = Verdicts.concat([monitor.push_many({"x": x[:0], "y": y[:0]}), monitor.finish()])
    prefix = {"x": x[:bad], "y": y[:bad]}
    held = {k: np.concatenate([v, np.repeat(v[-1:], 7)]) for k, v in prefix.items()}
    assert np.array_equal(got.robustness, robustness_signal(phi, held)[:bad])
    assert got.satisfied.tolist() == satisfied_signal(phi, held)[:bad].tolist()


# ---------------------------------------------------------------- fast paths


def test_push_values_is_push_in_signal_order():
    trace = _trace(300)
    a, b = Monitor(BENCH, 3), Monitor(BENCH, 3)
    assert a.signals == ("x", "y")
    pa = [a.push({"x": float(x), "y": float(y)}) for x, y in zip(*trace.values(), strict=True)]
    pb = [b.push_values(float(x), float(y)) for x, y in zip(*trace.values(), strict=True)]
    va, vb = Verdicts.concat([*pa, a.finish()]), Verdicts.concat([*pb, b.finish()])
    assert list(va) == list(vb)
    with pytest.raises(TraceError, match="takes 2 values"):
        Monitor(BENCH).push_values(1.0)
    with pytest.raises(TraceError, match="takes 2 values"):
        Monitor(BENCH).push_values(1.0, 2.0, 3.0)
    with pytest.raises(TraceError, match="not a number"):
        Monitor(BENCH).push_values("0.7", 1.0)  # text is not taken as a number
    with pytest.raises(TraceError, match="not a number"):
        Monitor(BENCH).push({"x": "0.7", "y": 1.0})
    with pytest.raises(TraceError, match="too large"):
        Monitor(BENCH).push({"x": 10**400, "y": 1.0})


@pytest.mark.parametrize("window", [1, 2, 7, 64])
@pytest.mark.parametrize("start", [0, 3])
def test_until_by_blocks_equals_offline_across_block_ends(window, start):
    rng = np.random.default_rng(window)
    n = 5 * window + start + 40
    trace = {"x": rng.random(n) - 0.2, "y": rng.random(n) - 0.6}
    phi = f"x > 0 U[{start},{start + window}) y > 0"
    monitor, parts, at = Monitor(phi), [], 0
    while at < n:
        size = int(rng.integers(1, 2 * window + 2))
        if size == 1:
            parts.append(monitor.push({k: float(v[at]) for k, v in trace.items()}))
        else:
            parts.append(monitor.push_many({k: v[at : at + size] for k, v in trace.items()}))
        at += size
    got = Verdicts.concat([*parts, monitor.finish()])
    held = {k: np.concatenate([v, np.repeat(v[-1:], start + window)]) for k, v in trace.items()}
    assert np.array_equal(got.robustness, robustness_signal(phi, held)[:n])
    assert got.satisfied.tolist() == satisfied_signal(phi, held)[:n].tolist()


def test_the_until_state_is_linear_in_its_window():
    small, large = Monitor("x > 0 U[0,1000) y > 0"), Monitor("x > 0 U[0,100000) y > 0")
    assert large._floats.nbytes <= 100 * small._floats.nbytes + 4096


# ---------------------------------------------------------------- nodes


def test_nodes_give_rho_of_every_named_predicate_at_every_sample():
    text = (
        "signal x\nsignal y\npred P := x > 1\npred Q := P & y < 2\nspec s := F[0,2) Q | G[0,3) P\n"
    )
    spec = stlc.loads_spec(text)
    trace = _trace(50)
    trace["x"] = trace["x"] * 4
    named = Monitor(spec["s"], nodes=True)
    assert named.node_names == ("Q", "P", "s")
    v = _all(named, trace)
    held = {k: np.concatenate([a, np.repeat(a[-1:], 3)]) for k, a in trace.items()}
    for name in ("P", "Q"):
        assert np.array_equal(v.nodes[name], robustness_signal(spec.predicates[name], held)[:50])
    assert np.array_equal(v.nodes["s"], v.robustness)
    every = Monitor(spec["s"], nodes="all")
    assert every.node_names[3:] == tuple(f"node_{k}" for k in range(len(every.node_names) - 3))
    w = _all(every, trace)
    assert np.array_equal(w.nodes["P"], v.nodes["P"])
    mine = Monitor("F[0,2) x > 1", nodes={"inner": "x > 1"})
    assert _all(mine, trace).nodes["inner"].tolist() == (trace["x"] - 1).tolist()
    with pytest.raises(StlcError, match="not a sub-formula"):
        Monitor("F[0,2) x > 1", nodes={"other": "x > 2"})
    with pytest.raises(StlcError, match="nodes must be"):
        Monitor("x > 1", nodes="some")


# ---------------------------------------------------------------- --follow


def _cli(argv, stdin, stdout=subprocess.PIPE):
    entry = "from stlc.cli import entry; entry()"
    return subprocess.run(
        [sys.executable, "-c", entry, *argv],
        input=stdin,
        stdout=stdout,
        stderr=subprocess.PIPE,
        timeout=120,
    )


@pytest.fixture
def spec(tmp_path):
    path = tmp_path / "p.stl"
    path.write_text(SPEC)
    return str(path)


def test_follow_bad_input_closed_stdin_and_a_full_output(spec, tmp_path):
    bad = _cli(["monitor", spec, "-", "--follow"], b"x\n1\n-1\n\xff\xfe\n")
    assert bad.returncode == 1 and b"<stdin>:4: the input is not UTF-8" in bad.stderr
    assert bad.stdout.decode().startswith("p: t=0 satisfied"), bad.stdout  # kept
    closed = subprocess.run(
        [sys.executable, "-c", "from stlc.cli import entry; entry()", "monitor", spec, "-",
         "--follow"],
        stdin=subprocess.DEVNULL, capture_output=True, timeout=120,
        preexec_fn=lambda: os.close(0),
    )  # fmt: skip
    assert closed.returncode == 1 and b"standard input is closed" in closed.stderr
    trace = tmp_path / "t.csv"
    trace.write_text("x\n1\n-1\n2\n")
    for argv in (
        ["monitor", spec, str(trace), "--follow"],
        ["monitor", spec, str(trace), "--all"],
        ["monitor", spec, str(trace)],
        ["check", spec],
    ):
        with open("/dev/full", "wb") as full:
            proc = _cli(argv, b"", stdout=full)
        assert proc.returncode == 1, (argv, proc.stderr)
        assert b"cannot write the output: No space left" in proc.stderr, proc.stderr
        assert b"Traceback" not in proc.stderr and b"cannot read" not in proc.stderr


def test_a_byte_order_mark_does_not_hide_the_first_column(spec, tmp_path):
    trace = tmp_path / "bom.csv"
    trace.write_bytes(b"\xef\xbb\xbfx,y\n1,2\n-1,3\n")
    assert load_csv(trace)["x"].tolist() == [1.0, -1.0]
    follow = _cli(["monitor", spec, "-", "--follow"], trace.read_bytes())
    assert follow.returncode == 0 and b"p: t=0 satisfied" in follow.stdout, follow.stderr


def test_follow_output_is_rendered_as_verdict_lines_and_batched():
    monitors = {"p": "F[0,2) x > 0", "q": "G[0,3) x < 0.5"}
    rows = ["x\n"] + [f"{v}\n" for v in (1.0, -0.0, 0.0, 2.5, -1e300, 3.0) * 3000]

    class Counting(io.StringIO):
        writes = 0

        def write(self, text):
            Counting.writes += 1
            return super().write(text)

    out = Counting()
    output = F.Output(out, json_lines=False)
    waits = iter(range(10**9))
    lines = (line for line in rows if next(waits) % 5000 or True)
    F.follow(monitors, 2, lines, output.write)
    output.flush()
    expected = io.StringIO()
    F.follow(monitors, 2, iter(rows), _reference(expected, False))
    assert out.getvalue() == expected.getvalue()
    assert Counting.writes <= 3  # 36000 lines in a few writes, not a write per line
    for json_lines in (True, False):
        got, want = io.StringIO(), io.StringIO()
        o = F.Output(got, json_lines)
        v = Verdicts(7, np.array([[np.inf, 1.0, -np.inf, np.nan], [-0.0, 0.0, 3.0, 1e-300]]), True)
        o.write('a "b"', v)
        o.flush()
        _reference(want, json_lines)('a "b"', v)
        assert got.getvalue() == want.getvalue()


def _reference(out, json_lines):
    def write(name, verdicts):
        for line in verdict_lines(name, verdicts, json_lines):
            out.write(line + "\n")

    return write


def test_fd_lines_flushes_before_each_read_that_may_wait(tmp_path):
    path = tmp_path / "t.csv"
    path.write_bytes(b"x\n" + b"1\n" * 200_000 + b"2")  # no final newline
    waits = []
    with open(path, "rb") as fh:
        lines = list(F.fd_lines(fh.fileno(), str(path), lambda: waits.append(1)))
    assert len(lines) == 200_002 and lines[-1] == "2\n" and lines[0] == "x\n"
    assert 2 <= len(waits) <= 20  # one per read of 64 KiB, not one per line


# ---------------------------------------------------------------- --all and --plot


def test_all_and_plot_are_budgeted_as_the_trace_is_read(spec, tmp_path, monkeypatch, capsys):
    from stlc.cli import main

    trace = tmp_path / "t.csv"
    trace.write_text("x\n" + "0.5\n" * 140_000)
    monkeypatch.setenv("STLC_MAX_MEMORY", "24M")
    assert main(["monitor", spec, str(trace), "--all", "-o", str(tmp_path / "o.csv")]) == 1
    err = capsys.readouterr().err
    assert "with --all" in err and "would need about" in err
    assert not (tmp_path / "o.csv").exists()
    assert main(["monitor", spec, str(trace)]) == 0  # one instant: the trace alone fits


def test_all_nodes_rows_are_the_monitors_node_values(tmp_path, capsys):
    from stlc.cli import main

    text = "signal x\nsignal y\npred P := x > 1\npred Q := P & y < 2\n"
    text += "spec s := F[0,2) Q | G[0,3) P\n"
    spec = tmp_path / "n.stl"
    spec.write_text(text)
    trace = _trace(40, seed=3)
    trace["x"] = trace["x"] * 4
    csv = tmp_path / "n.csv"
    pairs = zip(trace["x"].tolist(), trace["y"].tolist(), strict=True)
    csv.write_text("x,y\n" + "".join(f"{a!r},{b!r}\n" for a, b in pairs))
    assert main(["monitor", str(spec), str(csv), "--all", "--nodes", "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["name"] for r in rows[::40]] == ["s", "s.P", "s.Q"]  # as the spec orders them
    v = _all(Monitor(stlc.loads_spec(text)["s"], nodes=True), trace)
    for name in ("P", "Q"):
        mine = [r["robustness"] for r in rows if r["name"] == f"s.{name}"]
        assert mine == v.nodes[name].tolist()
    assert main(["monitor", str(spec), str(csv), "--all", "--nodes=all"]) == 0
    assert "s.node_0," in capsys.readouterr().out
    assert main(["monitor", str(spec), str(csv), "--nodes"]) == 2


def test_a_monitor_pickled_under_another_state_layout_is_refused(monkeypatch):
    from stlc.monitor import engine

    saved = Monitor(BENCH)
    saved.push_many({k: v[:20] for k, v in _trace(20).items()})
    data = pickle.dumps(saved)
    monkeypatch.setattr(engine, "LAYOUT", engine.LAYOUT + 1)  # a later stlc reads another layout
    with pytest.raises(StlcError, match=r"state layout \d+ by another version of stlc"):
        pickle.loads(data)


def test_a_monitor_pickled_before_layouts_were_recorded_says_so():
    state = Monitor(BENCH).__getstate__()
    del state["_layout"]  # what an stlc that recorded no layout saved
    with pytest.raises(StlcError, match="saved by a version of stlc before state layouts") as info:
        Monitor.__new__(Monitor).__setstate__(state)
    assert "None" not in str(info.value)


@pytest.mark.parametrize(("n", "text"), [(0, "0 samples"), (1, "1 sample"), (2, "2 samples")])
def test_a_push_after_finish_counts_the_samples_in_words(n, text):
    m = Monitor("F[0,3) x > 0")
    for _ in range(n):
        m.push({"x": 1.0})
    m.finish()
    with pytest.raises(StlcError, match=rf"finish\(\) was called after {text}$"):
        m.push({"x": 1.0})


@pytest.mark.parametrize("cell", ["1_000", "\uff11", "1\u0660", "\u0661.5"])
def test_a_cell_float_reads_but_a_csv_number_is_not_is_refused(cell, tmp_path):
    trace = tmp_path / "t.csv"
    trace.write_text(f"x\n1\n{cell}\n", encoding="utf-8")
    message = f"t.csv:3: column 'x' is not a number: {cell!r}"
    with pytest.raises(TraceError, match=message):
        load_csv(trace)
    with pytest.raises(TraceError, match=message):
        F.follow(
            {"p": "x > 0"},
            None,
            trace.read_text().splitlines(True),
            lambda *_: None,
            source=str(trace),
        )
