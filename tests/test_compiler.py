"""The reward compiler: the paper's formulas literally, plug-ins, safety, the exact objectives."""

import ast
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.compiler.emit import checksum, emit_plugin
from stlc.compiler.exact import compile_exact
from stlc.compiler.plugin import load_plugin, write_plugin
from stlc.compiler.reward import compile_reward
from stlc.errors import FragmentError, PluginError, StlcError
from stlc.monitor.product import ProductTracker
from stlc.syntax.horizon import hrz
from stlc.syntax.printer import to_text
from tests import reference as ref

PATROL = stlc.load_spec("specs/patrol.stl")
REACH = stlc.load_spec("specs/reach.stl")
A_CELL, B_CELL, GOAL_CENTRE = (1.5, 3.5), (2.5, 2.5), (4.5, 4.5)


def sub_windows(window, signals, h, delta):
    """The h samples ending d steps before the newest, for d = 0..delta, as traces."""
    tau = window.shape[0]
    subs = [
        {name: window[tau - h - d : tau - d, j] for j, name in enumerate(signals)}
        for d in range(delta + 1)
    ]
    return [s or {"_": np.zeros(h)} for s in subs]  # formulas over constants read no signal


def literal_reward(phi, outer, problem, subs, beta, offset=0.0):
    """The paper's definitions written out: sat/rho on each delayed sub-window."""
    if problem == "1A":
        x = 1.0 if all(ref.sat(phi, ref.hold(s), 0) for s in subs) else 0.0
    else:
        x = min(ref.rho(phi, ref.hold(s), 0) for s in subs)
    sign = 1.0 if outer == "F" else -1.0
    try:
        return sign * math.exp(sign * beta * (x - offset))
    except OverflowError:  # in float64 the exponential overflows to inf, as numpy's does
        return sign * math.inf


@st.composite
def fragment_and_windows(draw):
    phi = draw(sst.fragment_formulas(("x", "y"), max_leaves=4, max_bound=3, constants=False))
    delta = draw(st.integers(0, 3))
    f = stlc.loads_spec(f"signal x in [-4, 4], y in [-4, 4]\nspec s := {to_text(phi)}").select()
    tau = f.require_fragment().hrz_inner + delta
    m = max(len(f.signals), 1)
    values = st.lists(st.integers(-16, 16), min_size=tau * m, max_size=tau * m)
    windows = draw(st.lists(values, min_size=1, max_size=4))
    w = np.asarray(windows, dtype=float).reshape(len(windows), tau, m)[:, :, : len(f.signals)] / 4
    return f, delta, w


@given(fragment_and_windows(), st.sampled_from(["1A", "2A"]), st.sampled_from([1.0, 5.0, 50.0]))
def test_compiled_plugin_and_literal_rewards_agree(tmp_path_factory, case, problem, beta):
    f, delta, w = case
    raw = compile_reward(f, problem, delta, beta=beta, normalize="none")
    path = tmp_path_factory.mktemp("plug") / "r.py"
    write_plugin(raw, path)
    plugin = load_plugin(path)
    ours, theirs = raw.reward_batch(w), plugin.reward_batch(w)
    assert np.array_equal(ours, theirs)
    assert np.array_equal(raw.rb_batch(w), plugin.rb_batch(w))
    assert np.array_equal(raw.rho_delayed_batch(w), plugin.rho_delayed_batch(w))
    for k in range(w.shape[0]):
        subs = sub_windows(w[k], f.signals, f.require_fragment().hrz_inner, delta)
        frag = f.require_fragment()
        expected = literal_reward(frag.inner_expanded, frag.outer, problem, subs, beta)
        # math.exp and np.exp may differ in the last unit; the two stlc paths agree exactly
        assert math.isclose(ours[k], expected, rel_tol=1e-12) or ours[k] == expected


@given(fragment_and_windows())
def test_rb_and_rho_delayed_agree_with_semantics_on_delayed_windows(case):
    f, delta, w = case
    r = compile_reward(f, "2A", delta, normalize="none")
    for k in range(w.shape[0]):
        subs = sub_windows(w[k], f.signals, f.require_fragment().hrz_inner, delta)
        rho = [stlc.robustness(f.require_fragment().inner_expanded, s) for s in subs]
        sat = [stlc.satisfied(f.require_fragment().inner_expanded, s) for s in subs]
        assert r.rho_delayed_batch(w)[k] == min(rho)
        assert r.rb_batch(w)[k] == int(all(sat))


@given(fragment_and_windows(), st.sampled_from(["1A", "2A"]))
def test_normalisation_is_a_positive_scale_of_the_paper_reward(case, problem):
    f, delta, w = case
    raw = compile_reward(f, problem, delta, beta=2.0, normalize="none")
    norm = compile_reward(f, problem, delta, beta=2.0, normalize="shift")
    r_raw, r_norm = raw.reward_batch(w), norm.reward_batch(w)
    outer = f.require_fragment().outer
    scale = math.exp(-2.0 * norm.offset) if outer == "F" else math.exp(2.0 * norm.offset)
    assert np.allclose(r_norm, r_raw * scale, rtol=1e-12, atol=0)
    assert np.all(np.abs(r_norm) <= 1.0) and np.all(r_norm != 0)


def test_golden_rewards_patrol():
    r1 = compile_reward(PATROL, "1A", 1, normalize="none")
    patrolling = np.array([B_CELL, A_CELL, B_CELL, A_CELL])
    staying = np.array([B_CELL] * 4)
    assert r1.tau == 4 and r1.signals == ("x", "y") and r1.outer == "G"
    assert r1.rb(patrolling) == 1 and r1.rb(staying) == 0
    assert r1.reward(patrolling) == -math.exp(-50) and r1.reward(staying) == -1.0
    r2 = compile_reward(PATROL, "2A", 1, normalize="none")
    assert r2.rho_delayed(patrolling) == 0.5 and r2.rho_delayed(staying) == -0.5
    assert r2.reward(patrolling) == -math.exp(-25.0)
    # delay 1 reads (B, A, B): A and B both inside; delay 0 reads (A, B, A): also fine
    shifted = np.array([A_CELL, B_CELL, A_CELL, A_CELL])  # delay 0 reads B, A, A: fine too
    assert r2.rho_by_delay(shifted[None]).tolist() == [[0.5, 0.5]]


def test_golden_rewards_reach():
    r1 = compile_reward(REACH, "1A", 2, normalize="none")
    r2 = compile_reward(REACH, "2A", 2)
    centre = np.array([GOAL_CENTRE] * 4)
    arriving = np.array([(1.5, 1.5), (2.5, 2.5), (3.5, 3.5), (4.5, 4.5)])
    assert r1.reward(centre) == math.exp(50) and r1.reward(arriving) == 1.0
    assert r2.rho_delayed(centre) == 1.5
    # G[0,2) Goal on the last 2, 3 rd-last..2nd-last, ...: min(0.5, 1.5), min(-0.5, 0.5), ...
    assert r2.rho_by_delay(arriving[None]).tolist() == [[0.5, -0.5, -1.5]]
    assert (r2.rho_low, r2.rho_high, r2.normalization) == (-3.0, 3.0, "shift")
    assert r2.reward(centre) == math.exp(50 * (1.5 - 3.0))


@pytest.mark.parametrize(
    ("text", "message", "column"),
    [
        ("spec s := a U[0,5) b", "until cannot be the outer operator", 13),
        ("spec s := F[2,5) a", "must start at 0", 11),
        ("spec s := F[0,5) a & G[0,5) b", "found '&' at the top", 20),
        ("spec s := !G[0,5) a", "found '!' at the top", 11),
        ("spec s := G[0,5) a -> F[0,2) b", "found '->' at the top", 20),
    ],
)
def test_non_fragment_formulas_are_refused_with_location(text, message, column):
    with pytest.raises(FragmentError, match=message) as info:
        compile_reward(stlc.loads_spec(text, "s.stl"), "1A", 1)
    assert info.value.location.column == column
    assert "F[0,H) phi and G[0,H) phi" in info.value.message


def test_unbounded_formulas_never_reach_the_compiler():
    with pytest.raises(StlcError, match="unbounded 'F'"):
        compile_reward("spec s := F a", "1A", 1)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"problem": "3"}, "problem must be 1A or 2A"),
        ({"delta": -1}, "delta"),
        ({"beta": 0}, "beta"),
        ({"beta": math.inf}, "beta"),
        ({"normalize": "scale"}, "normalize"),
    ],
)
def test_bad_compile_arguments(kwargs, message):
    args = {"problem": "1A", "delta": 1, **kwargs}
    with pytest.raises(StlcError, match=message):
        compile_reward(PATROL, **args)


def test_shift_needs_bounds():
    with pytest.raises(StlcError, match="needs finite bounds"):
        compile_reward("spec s := F[0,3) x > 0", "2A", 1, normalize="shift")
    r = compile_reward("spec s := F[0,3) x > 0", "2A", 1, rho_bounds=(-2, 5))
    assert (r.normalization, r.offset) == ("shift", 5.0)
    with pytest.raises(StlcError, match="cannot normalise"):
        compile_reward("spec s := F[0,3) x > 0", "2A", 1)


def test_bad_windows():
    r = compile_reward(PATROL, "1A", 1)
    with pytest.raises(StlcError, match=r"\(4, 2\)"):
        r.reward(np.zeros((3, 2)))
    with pytest.raises(StlcError, match="finite"):
        r.reward(np.full((4, 2), np.nan))


# ---------------------------------------------------------------- plug-ins


def test_plugin_is_deterministic_and_self_contained(tmp_path):
    r = compile_reward(PATROL, "1A", 1)
    assert emit_plugin(r) == emit_plugin(compile_reward(PATROL, "1A", 1))
    path = write_plugin(r, tmp_path / "reward_patrol.py")
    code = (
        "import sys\n"
        "sys.modules['stlc'] = None; sys.modules['lark'] = None\n"
        "import importlib.util\n"
        f"spec = importlib.util.spec_from_file_location('rp', {str(path)!r})\n"
        "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
        "print(m.TAU, m.SIGNALS, m.reward([[2.5, 2.5], [1.5, 3.5], [2.5, 2.5], [1.5, 3.5]]))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    w = np.array([B_CELL, A_CELL, B_CELL, A_CELL])
    assert out.stdout.split() == ["4", "('x',", "'y')", repr(r.reward(w))]


ATTACK = '''# """ ; import os ; os.system("echo pwned") ; """
signal __import__ in [0, 1e308], os_system, exec_
pred eval_ := __import__ > 0.1 & os_system < 1e-300 # '); import shutil; ('
spec print_ := G[0,3) (eval_ | exec_ >= 123456789.123456789)
'''

# every function the emitted module may call: stlc's kernels and runtime, numpy, builtins
#: Builtins a plug-in may call; everything else it calls must be a function it defines itself,
#: a parameter holding one (the formula function `phi`, a numpy ufunc), or numpy.
_BUILTINS = {"ValueError", "float", "int", "len", "max", "min", "range", "zip"}
_PARAMETERS = {"phi", "ufunc"}
_ALLOWED_METHODS = {"reshape", "astype", "any", "accumulate", "append"}


def test_attack_spec_compiles_to_a_module_that_only_computes_rewards(tmp_path):
    spec = stlc.loads_spec(ATTACK, "attack.stl")
    r = compile_reward(spec, "2A", 2, normalize="none")
    source = emit_plugin(r)
    tree = ast.parse(source)
    imports = [n for n in ast.walk(tree) if isinstance(n, ast.Import | ast.ImportFrom)]
    imported = sorted(a.name for n in imports for a in n.names)
    assert imported == ["Any", "Callable", "NDArray", "math", "numpy"]
    names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    assert not names & {"__import__", "os_system", "exec_", "eval_", "print_", "os", "exec", "eval"}
    defined = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    interface = {"reward", "reward_batch", "rb", "rb_batch", "rho_delayed", "rho_delayed_batch"}
    assert interface <= defined
    for call in (n for n in ast.walk(tree) if isinstance(n, ast.Call)):
        f = call.func
        if isinstance(f, ast.Attribute):
            is_np = isinstance(f.value, ast.Name) and f.value.id == "np"
            assert is_np or f.attr in _ALLOWED_METHODS, ast.unparse(f)
        elif isinstance(f, ast.Subscript):
            assert ast.unparse(f) == "_HOLDS[op]"
        else:
            allowed = defined | _BUILTINS | _PARAMETERS
            assert isinstance(f, ast.Name) and f.id in allowed, ast.unparse(f)
    assert "1e-300" in source and "123456789.12345679" in source  # exact float literals
    path = write_plugin(r, tmp_path / "attack.py")
    plugin = load_plugin(path)
    w = np.zeros((r.tau, 3))
    assert plugin.rho_delayed(w) == r.rho_delayed(w)


def test_infinite_bounds_are_emitted_as_math_inf(tmp_path):
    r = compile_reward("spec s := F[0,2) x > 0", "2A", 0, normalize="none")
    source = emit_plugin(r)
    assert "RHO_LOW = -math.inf" in source and "RHO_HIGH = math.inf" in source


def _rewrite(path, text):
    body = text.rstrip("\n").rpartition("\n")[0] + "\n"
    path.write_text(body + f"CHECKSUM = {checksum(body)!r}\n")


def test_corrupt_and_mismatched_plugins(tmp_path):
    good = write_plugin(compile_reward(PATROL, "1A", 1), tmp_path / "good.py")
    text = good.read_text()
    cases = {
        "truncated": (text[: len(text) // 2], "truncated or corrupt"),
        "edited": (text.replace("BETA = 50.0", "BETA = 5.0"), "checksum does not match"),
        "foreign": ("print('hello')\n", "not an stlc reward plug-in"),
        "binary": (None, "cannot read plug-in"),
    }
    for label, (content, message) in cases.items():
        p = tmp_path / f"{label}.py"
        if content is None:
            p.write_bytes(b"\xff\xfe\x00garbage")
        else:
            p.write_text(content)
        with pytest.raises(PluginError, match=message):
            load_plugin(p)
    newer = tmp_path / "newer.py"
    _rewrite(newer, text.replace("STLC_PLUGIN_VERSION = 1", "STLC_PLUGIN_VERSION = 2"))
    with pytest.raises(PluginError, match="version 2 plug-in; this stlc reads version 1"):
        load_plugin(newer)
    inconsistent = tmp_path / "inconsistent.py"
    _rewrite(inconsistent, text.replace("TAU = 4", "TAU = 5"))
    with pytest.raises(PluginError, match="inconsistent TAU"):
        load_plugin(inconsistent)
    with pytest.raises(PluginError, match="cannot read"):
        load_plugin(tmp_path / "missing.py")


def test_plugin_errors_for_bad_windows(tmp_path):
    plugin = load_plugin(write_plugin(compile_reward(PATROL, "1A", 1), tmp_path / "p.py"))
    with pytest.raises(PluginError, match="shape"):
        plugin.reward(np.zeros((2, 2)))


# ---------------------------------------------------------------- the exact objectives


@st.composite
def fragment_and_trace(draw):
    phi = draw(sst.fragment_formulas(("x", "y"), max_leaves=4, max_bound=3))
    delta = draw(st.integers(0, 3))
    n = hrz(phi)
    trace = draw(sst.traces(("x", "y"), min_length=n, max_length=n))
    return stlc.loads_spec(to_text(phi)).select(), delta, trace


def _run_monitor(objective, trace):
    mon = ProductTracker(objective)
    for k in range(len(next(iter(trace.values())))):
        mon.push({name: trace[name][k] for name in objective.signals})
    return mon.value()


@given(fragment_and_trace())
def test_exact_objectives_match_brute_force(case):
    f, delta, trace = case
    two = _run_monitor(compile_exact(f, "2", delta), trace)
    assert two == stlc.delayed_robustness(f, trace, delta)
    one = _run_monitor(compile_exact(f, "1", delta), trace)
    robust = all(stlc.satisfied(f, ref.delayed(trace, d)) for d in range(delta + 1))
    assert one == float(robust)
    if delta >= 1:
        assert (stlc.temporal_robustness(f, trace) >= delta) == robust


def test_proposition_1_fails_for_eventually():
    """docs/paper-notes.md 3.1: max_t rb can be 0 while theta(F[0,H) phi) >= delta."""
    f = stlc.loads_spec("spec s := F[0,4) p > 0").select()
    trace = {"p": np.array([-1.0, 1.0, -1.0, 1.0])}
    assert stlc.temporal_robustness(f, trace) >= 1
    r = compile_reward(f, "1A", 1)
    windows = [np.array([[trace["p"][max(k - 1, 0)]], [trace["p"][k]]]) for k in range(4)]
    assert max(r.rb(w) for w in windows) == 0
    assert _run_monitor(compile_exact(f, "1", 1), trace) == 1.0


def test_online_monitor_errors():
    mon = ProductTracker(compile_exact(PATROL, "2", 1))
    with pytest.raises(StlcError, match="known after 14 samples"):
        mon.value()
    for _ in range(14):
        mon.push({"x": 2.5, "y": 2.5})
    assert mon.value() == -0.5
    with pytest.raises(StlcError, match="one more"):
        mon.push({"x": 2.5, "y": 2.5})
    with pytest.raises(StlcError, match="1 or 2"):
        compile_exact(PATROL, "1A", 1)


def test_compile_cli_writes_a_plugin(tmp_path, capsys):
    from stlc.cli import main

    out = tmp_path / "reward_patrol.py"
    code = main(["compile", "specs/patrol.stl", "--problem", "1A", "--delta", "1", "-o", str(out)])
    assert code == 0 and out.exists()
    assert "tau = 4" in capsys.readouterr().out
    plugin = load_plugin(out)
    assert (plugin.problem, plugin.tau, plugin.outer, plugin.signals) == ("1A", 4, "G", ("x", "y"))
    code = main(
        [
            "compile",
            "specs/reach_avoid.stl",
            "--problem",
            "1A",
            "--delta",
            "1",
            "--spec",
            "safe_reach",
            "-o",
            str(tmp_path / "x.py"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 1 and "found '&' at the top" in err and not (tmp_path / "x.py").exists()
    code = main(
        [
            "compile",
            "specs/patrol.stl",
            "--problem",
            "1A",
            "--delta",
            "1",
            "-o",
            str(tmp_path / "no" / "dir.py"),
        ]
    )
    assert code == 1 and "does not exist" in capsys.readouterr().err


def test_plugin_constants_are_the_header_fields_and_load_back(tmp_path):
    from dataclasses import fields

    from stlc.compiler.header import RewardHeader, header_of

    reward = compile_reward(PATROL, "2A", 1, rho_bounds=(-1, 2))
    tree = ast.parse(emit_plugin(reward))
    names = [t.id for s in tree.body if isinstance(s, ast.Assign) for t in s.targets]
    wanted = [f.name.upper() for f in fields(RewardHeader)]
    assert names[2 : 2 + len(wanted)] == wanted  # after STLC_PLUGIN_VERSION, STLC_VERSION
    plugin = load_plugin(write_plugin(reward, tmp_path / "p.py"))
    assert header_of(plugin) == header_of(reward)
