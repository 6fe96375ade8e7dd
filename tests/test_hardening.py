"""Bad input, family by family: every bad input ends in an StlcError (exit 1 and `error: ...` in
the CLI, no traceback), within seconds, and nothing a user already has is lost. A limit that is
a number is tested with the limit set low."""

import contextlib
import fcntl
import json
import math
import os
import signal
import stat
import time
from pathlib import Path

import numpy as np
import pytest

import stlc
import stlc.gym
from stlc.compiler.emit import checksum
from stlc.errors import ArgumentError, ConfigError, StlcError
from stlc.fileio import LOCK_NAME, write_atomic
from stlc.learn.checkpoint import _seal, load_checkpoint, read_meta
from stlc.semantics.api import as_formula, delayed_robustness_batch, delayed_robustness_signal
from stlc.syntax import ast as A
from stlc.syntax.parser import Definition, Module, SignalDecl
from stlc.syntax.structure import size_and_depth
from tests.cli_helpers import run

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs"
REACH = str(SPECS / "reach.stl")


def config(tmp_path, name="exp.toml", spec="reach.stl", **edits):
    """specs/reach-1A.toml beside a copy of `spec`, with `old=new` text replacements."""
    (tmp_path / spec).write_text((SPECS / spec).read_text())
    text = (SPECS / "reach-1A.toml").read_text()
    for old, new in edits.values():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path


# ---------------------------------------------------------------- 1-4: files a user already has


@pytest.mark.parametrize("kind", ["fifo", "symlink", "input", "hardlink", "slash"])
def test_compile_refuses_targets_that_are_not_its_own_regular_file(capsys, tmp_path, kind):
    spec = tmp_path / "spec.stl"
    spec.write_text(Path(REACH).read_text())
    target = {"input": spec, "hardlink": tmp_path / "h.py", "slash": f"{tmp_path}/x.py/"}.get(
        kind, tmp_path / "out.py"
    )
    if kind == "fifo":
        os.mkfifo(target)
    elif kind == "symlink":
        (tmp_path / "real.py").write_text("mine")
        target.symlink_to(tmp_path / "real.py")
    elif kind == "hardlink":
        os.link(spec, target)
    code, _, err = run(capsys, "compile", spec, "--problem", "1A", "--delta", "2", "-o", target)
    assert code == 1 and "cannot write" in err
    assert spec.read_text() == Path(REACH).read_text()
    assert kind != "symlink" or (target.is_symlink() and (tmp_path / "real.py").read_text())
    assert kind != "fifo" or stat.S_ISFIFO(os.lstat(target).st_mode)
    assert not (tmp_path / "x.py").exists()


def test_written_files_honour_the_umask_and_keep_an_existing_mode(tmp_path):
    old = os.umask(0o027)
    try:
        write_atomic(tmp_path / "new.txt", "a")
        (tmp_path / "kept.txt").write_text("b")
        os.chmod(tmp_path / "kept.txt", 0o604)
        write_atomic(tmp_path / "kept.txt", "c")
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "new.txt").st_mode) == 0o640
    assert stat.S_IMODE(os.stat(tmp_path / "kept.txt").st_mode) == 0o604


def test_a_write_that_fails_is_an_error_that_names_the_path(tmp_path, monkeypatch):
    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr("tempfile.mkstemp", refuse)
    with pytest.raises(StlcError, match=r"cannot write .*out.py: Permission denied"):
        write_atomic(tmp_path / "out.py", "x")


def test_a_used_or_locked_run_directory_is_refused(capsys, tmp_path):
    cfg, out = config(tmp_path), tmp_path / "run"
    train = ("train", cfg, "--episodes", "3", "--out", out)
    assert run(capsys, *train)[0] == 0
    before = (out / "checkpoint.npz").read_bytes()
    code, _, err = run(capsys, *train)
    assert code == 1 and "already holds a run" in err and "--resume" in err
    assert (out / "checkpoint.npz").read_bytes() == before
    fd = os.open(out / LOCK_NAME, os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # another stlc train is writing there
        code, _, err = run(capsys, *train, "--force")
        assert code == 1 and "in use by another stlc train" in err
    finally:
        os.close(fd)
    assert (out / "checkpoint.npz").read_bytes() == before


def test_outputs_that_cannot_be_written_are_refused_before_any_work(capsys, tmp_path, monkeypatch):
    afile = tmp_path / "afile"
    afile.write_text("mine")
    code, _, err = run(capsys, "train", config(tmp_path), "--episodes", "3", "--out", afile)
    assert code == 1 and "is not a directory" in err and afile.read_text() == "mine"

    def never(*args, **kwargs):
        raise AssertionError("ran before the output was checked")

    monkeypatch.setattr("stlc.experiments.reproduce.reproduce", never)
    for plots in (afile, "/proc/stlc-plots"):
        code, _, err = run(capsys, "reproduce", "--configs", config(tmp_path), "--plots", plots)
        assert code == 1 and f"cannot write {plots}" in err


# ---------------------------------------------------------------- 5: plug-ins


def test_a_forged_plugin_is_refused_without_running_it(capsys, tmp_path):
    good = tmp_path / "good.py"
    assert run(capsys, "compile", REACH, "--problem", "1A", "--delta", "2", "-o", good)[0] == 0
    body = good.read_text().rstrip("\n").rpartition("\n")[0] + "\n"
    sentinel = tmp_path / "ran"
    for extra in (
        f"import os\nos.mkdir({str(sentinel)!r})\n",
        f"X = open({str(sentinel)!r}, 'w')\n",
    ):
        forged = body + extra  # a correct checksum: anyone can compute a sha256
        (tmp_path / "forged.py").write_text(forged + f"CHECKSUM = {checksum(forged)!r}\n")
        with pytest.raises(StlcError, match="refused without running it"):
            stlc.load_plugin(tmp_path / "forged.py")
    assert not sentinel.exists()
    assert stlc.load_plugin(good).tau == 4


# ---------------------------------------------------------------- 6: JSON output


def test_json_output_encodes_non_finite_values(capsys, tmp_path):
    spec = tmp_path / "free.stl"
    spec.write_text("signal x\nspec s := F[0,3) (x > 0)\n")
    code, out, _ = run(
        capsys,
        "compile",
        spec,
        "--problem",
        "2A",
        "--delta",
        "1",
        "-o",
        tmp_path / "p.py",
        "--normalize",
        "none",
        "--json",
    )
    assert code == 0 and json.loads(out)["rho_high"] == "inf"
    (tmp_path / "false.stl").write_text("spec s := F[0,3) false\n")
    cfg = config(
        tmp_path,
        spec="reach.stl",
        s=("reach.stl", "false.stl"),
        p=('protocol = "authors"', 'protocol = "normalized"'),
    )
    code, out, _ = run(capsys, "train", cfg, "--episodes", "3", "--out", tmp_path / "r", "--json")
    assert code == 0 and json.loads(out)["mean_rho"] == "-inf"  # -inf stays -inf, never NaN
    code, _, err = run(
        capsys,
        "compile",
        REACH,
        "--problem",
        "2A",
        "--delta",
        "1",
        "-o",
        tmp_path / "q.py",
        "--rho-bounds",
        "nan",
        "1",
    )
    assert code == 1 and "--rho-bounds needs numbers, got nan 1.0" in err
    assert not (tmp_path / "q.py").exists()


# ---------------------------------------------------------------- 7: sizes, estimated first


def test_memory_estimates_refuse_before_allocating(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("STLC_MAX_MEMORY", "2M")
    grid = config(tmp_path, "big.toml", s=("size = 6", "size = 1000"))
    code, _, err = run(capsys, "train", grid, "--episodes", "3", "--out", tmp_path / "a")
    assert code == 1 and "more than the limit of 2.0 MiB" in err and "STLC_MAX_MEMORY" in err
    monkeypatch.setenv("STLC_MAX_MEMORY", "7M")  # room for the 1000 rollouts, not the curve
    code, _, err = run(
        capsys, "train", config(tmp_path), "--episodes", "900000", "--out", tmp_path / "b"
    )
    assert code == 1 and "learning curve of 900000 episodes" in err
    monkeypatch.setenv("STLC_MAX_MEMORY", "100M")
    rollouts = config(tmp_path, "roll.toml", r=("rollouts = 1000", "rollouts = 1000000"))

    def never(*args, **kwargs):
        raise AssertionError("trained before the rollouts were estimated")

    monkeypatch.setattr("stlc.experiments.run.train", never)
    code, _, err = run(capsys, "train", rollouts, "--episodes", "3", "--out", tmp_path / "c")
    assert code == 1 and "1000000 rollouts would need" in err
    assert not (tmp_path / "c").exists()


def test_files_of_any_size_are_read_up_to_a_limit(capsys, tmp_path):
    # /dev/zero never ends: "larger than" says each command stopped after limit + 1 bytes.
    for argv in (["check", "/dev/zero"], ["train", "/dev/zero"], ["optimum", "/dev/zero"]):
        code, _, err = run(capsys, *argv)
        assert code == 1 and "larger than" in err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["check", REACH, "--delta", str(10**18)], "delta must be an integer in [0, 1000000000]"),
        (["compile", REACH, "--problem", "1A", "--delta", str(10**10), "-o", "x.py"], "delta"),
    ],
)
def test_delays_and_horizons_have_a_documented_limit(capsys, tmp_path, argv, message):
    with contextlib.chdir(tmp_path):
        code, _, err = run(capsys, *argv)
    assert code == 1 and message in err and not (tmp_path / "x.py").exists()


def test_long_horizons_are_refused_before_any_table_is_built(capsys, tmp_path, monkeypatch):
    (tmp_path / "long.stl").write_text("signal x in [0,6], y in [0,6]\nF[0,1000000) (x > 3)\n")
    long = config(tmp_path, "long.toml", s=("reach.stl", "long.stl"))
    delta = config(tmp_path, "delta.toml", d=("delta = 2", f"delta = {10**18}"))

    def never(*args, **kwargs):
        raise AssertionError("built an MDP for a horizon that is refused")

    monkeypatch.setattr("stlc.mdp.tables.build_mdp", never)
    monkeypatch.setattr("stlc.experiments.run.build_mdp", never)
    for argv in (["optimum", long], ["train", long, "--out", tmp_path / "r"], ["optimum", delta]):
        code, _, err = run(capsys, *argv)
        assert code == 1 and ("999999 steps per episode" in err or "task.delta" in err), err


def _many_predicates(n):
    definitions = tuple(A.Compare((A.Var("x"), A.Num(float(i))), (">",)) for i in range(n))
    return Module(
        "many.stl",
        "",
        (SignalDecl("x", None, None),),
        (
            *(Definition("pred", f"p{i}", d) for i, d in enumerate(definitions)),
            Definition("spec", "s", A.Eventually(A.Interval(0, 3), definitions[0])),
        ),
        None,
    )


def test_checking_many_predicates_is_linear(tmp_path):
    """20,000 unused predicates: the checker once took 13 s in a quadratic dependency pass."""
    n = 20_000
    module = _many_predicates(n)
    spec, took = _timed_check(module)
    assert len(spec.warnings) == n
    small = _many_predicates(n // 10)
    baseline = min(_timed_check(small)[1] for _ in range(2))
    # 10 times the predicates: about 10 times the time when linear, 100 times when quadratic.
    assert took < 40 * baseline, f"10x the predicates took {took / baseline:.1f}x the time"


def _timed_check(module):
    started = time.perf_counter()
    spec = stlc.spec.check_module(module)
    return spec, time.perf_counter() - started


def test_a_checkpoint_bomb_is_refused_before_it_is_inflated(capsys, tmp_path, monkeypatch):
    import zipfile

    cfg, out = config(tmp_path), tmp_path / "run"
    assert run(capsys, "train", cfg, "--episodes", "3", "--out", out)[0] == 0
    source = zipfile.ZipFile(out / "checkpoint.npz")
    bomb = tmp_path / "bomb.npz"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as archive:
        for info in source.infolist():
            if info.filename != "q.npy":
                archive.writestr(info.filename, source.read(info.filename))
                continue
            with archive.open("q.npy", "w", force_zip64=True) as fh:
                np.lib.format.write_array_header_1_0(
                    fh, {"descr": "<f8", "fortran_order": False, "shape": (1 << 22, 9)}
                )
                for _ in range(288):  # 288 MiB of zeros, a few hundred kB compressed
                    fh.write(bytes(1 << 20))
    assert bomb.stat().st_size < 2 << 20
    real = np.lib.format.read_array

    def read_array(fh, **kwargs):
        assert fh.name == "meta.npy", "inflated an array before its header was checked"
        return real(fh, **kwargs)

    monkeypatch.setattr(np.lib.format, "read_array", read_array)
    code, _, err = run(capsys, "eval", cfg, bomb)
    assert code == 1 and "'q' must be float64 of shape" in err
    monkeypatch.setenv("STLC_MAX_MEMORY", "1K")
    with pytest.raises(ConfigError, match=r"the arrays of checkpoint .* would need"):
        load_checkpoint(out / "checkpoint.npz", 9, read_meta(out / "checkpoint.npz")["fingerprint"])


# ---------------------------------------------------------------- 8: checkpoints


def test_crafted_checkpoint_metadata_and_evaluation_reads(capsys, tmp_path, monkeypatch):
    cfg, out = config(tmp_path), tmp_path / "run"
    assert run(capsys, "train", cfg, "--episodes", "3", "--out", out)[0] == 0
    with np.load(out / "checkpoint.npz") as data:
        arrays = {k: data[k] for k in data.files}
    meta = {**json.loads(str(arrays["meta"][()])), "state": "x"}
    meta["seal"] = _seal(meta)  # a consistent edit: the check behind the seal is tested
    np.savez(tmp_path / "state.npz", **{**arrays, "meta": np.array(json.dumps(meta))})
    code, _, err = run(capsys, "eval", cfg, tmp_path / "state.npz")
    assert code == 1 and "'state' must be one of" in err and "state.npz" in err
    read = []
    real = np.lib.format.read_array
    monkeypatch.setattr(
        np.lib.format, "read_array", lambda fh, **kw: read.append(fh.name) or real(fh, **kw)
    )
    assert run(capsys, "eval", cfg, out / "checkpoint.npz", "--rollouts", "5")[0] == 0
    assert "returns.npy" not in read and "q.npy" in read  # only the arrays needed


# ---------------------------------------------------------------- 9-10: configs


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (('slip = "paper"', 'slip = "paper"\nobstacles = [[6, 0]]'), "world.obstacles: expected"),
        (('slip = "paper"', 'slip = "paper"\nobstacles = [[1, 1]]'), "is the start cell"),
        (("start = [1, 1]", "start = [6, 1]"), "world.start: expected [column, row]"),
        (("delta = 2", "delta = 10001"), "task.delta: expected an integer in [0, 10000]"),
        (("rollouts = 1000", "rollouts = 1000\nseed = -5"), "evaluation.seed"),
        (
            ("seed = 0", 'seed = 0\nbootstrap_last = "false"'),
            "learning.bootstrap_last: expected true or false",
        ),
    ],
)
def test_config_values_are_validated_naming_file_and_key(capsys, tmp_path, edit, message):
    cfg = config(tmp_path, "bad.toml", e=edit)
    code, _, err = run(capsys, "train", cfg, "--episodes", "3", "--out", tmp_path / "r")
    assert code == 1 and message in err and "bad.toml" in err
    assert not (tmp_path / "r").exists()


def test_reproduce_keys_rows_on_the_path(tmp_path):
    from stlc.experiments.reproduce import labels

    paths = [tmp_path / d / "exp.toml" for d in ("x/d1", "y/d1", "d2")]
    for p in paths:
        p.parent.mkdir(parents=True)
        p.write_text("")
    assert sorted(labels(paths).values()) == ["d2/exp", "x/d1/exp", "y/d1/exp"]
    with pytest.raises(StlcError, match="given twice"):
        labels([paths[0], paths[0].parent / ".." / "d1" / "exp.toml"])


# ---------------------------------------------------------------- 11, 15: numbers and the parser


def test_interval_bounds_are_exact_integers_with_a_limit(monkeypatch):
    with pytest.raises(StlcError, match="9007199254740993 is too large"):
        stlc.parse("F[0,9007199254740993) x")
    monkeypatch.setattr("stlc.syntax.parser.MAX_BOUND", 10)
    assert stlc.parse("F[0,10) x").interval.end == 10
    with pytest.raises(StlcError, match="at most 10"):
        stlc.parse("F[0,11) x")


@pytest.mark.parametrize("kind", ["pred P", "spec s"])
def test_a_line_that_starts_with_minus_after_a_declaration(kind):
    with pytest.raises(StlcError, match="starts a line") as info:
        stlc.loads_spec(f"signal x\n{kind} := x > 0\n-x > 1\n")
    assert info.value.location.line == 3 and "parenthesise" in info.value.hint


# ---------------------------------------------------------------- 12-14: the monitor


def test_monitor_verdicts_time_columns_and_escapes(capsys, tmp_path):
    (tmp_path / "ge.stl").write_text("signal T\nspec s := T >= 1\n")
    (tmp_path / "t.csv").write_text("T\n1\n")
    code, out, _ = run(capsys, "monitor", tmp_path / "ge.stl", tmp_path / "t.csv", "--json")
    assert code == 0 and json.loads(out)["specs"][0]["satisfied"] is True
    (tmp_path / "none.stl").write_text("signal x\n")
    code, _, err = run(capsys, "check", tmp_path / "none.stl")
    assert code == 1 and "defines no formula" in err
    (tmp_path / "esc.csv").write_text("x\x1b[2J\n1\n")
    code, _, err = run(capsys, "monitor", tmp_path / "ge.stl", tmp_path / "esc.csv")
    assert code == 1 and "\x1b" not in err and "\\x1b" in err


# ---------------------------------------------------------------- 16: the Python API, wrong types

SPEC = stlc.loads_spec("signal x in [0, 1]\nspec s := F[0,3) (x > 0.5)")
F = SPEC.select()
REWARD = stlc.compile_reward(SPEC, "1A", 1)
TRACE = {"x": [0.0, 1.0, 1.0, 0.0]}
PATROL_CSV = ROOT / "examples" / "patrol_trace.csv"
ENV = "stlc/GridReach-v0"

#: (call, the words the message must contain): every one is an StlcError naming the argument.
CALLS = {
    "loads_spec(None)": (lambda: stlc.loads_spec(None), "text"),
    "loads_spec(filename=3)": (lambda: stlc.loads_spec("x > 0", filename=3), "filename"),
    "load_spec(None)": (lambda: stlc.load_spec(None), "path"),
    "parse(None)": (lambda: stlc.parse(None), "text"),
    "parse(b'x')": (lambda: stlc.parse(b"x > 0"), "text"),
    "to_text(None)": (lambda: stlc.to_text(None), "node"),
    "hrz(3)": (lambda: stlc.hrz(3), "formula"),
    "Spec.select(3)": (lambda: SPEC.select(3), "name"),
    "tau('1')": (lambda: F.tau("1"), "delta"),
    "compile_reward(None)": (lambda: stlc.compile_reward(None, "1A", 1), "spec"),
    "compile_reward(problem=3)": (lambda: stlc.compile_reward(SPEC, 3, 1), "problem"),
    "compile_reward(delta=1.0)": (lambda: stlc.compile_reward(SPEC, "1A", 1.0), "delta"),
    "compile_reward(beta=nan)": (lambda: stlc.compile_reward(SPEC, "1A", 1, beta=math.nan), "beta"),
    "compile_reward(rho_bounds='ab')": (
        lambda: stlc.compile_reward(SPEC, "2A", 1, rho_bounds="ab"),
        "rho_bounds",
    ),
    "compile_reward(rho_bounds=nan)": (
        lambda: stlc.compile_reward(SPEC, "2A", 1, rho_bounds=(math.nan, 1)),
        "rho_bounds",
    ),
    "compile_reward(signal_ranges reversed)": (
        lambda: stlc.compile_reward(SPEC, "2A", 1, signal_ranges={"x": (1, 0)}),
        "signal_ranges",
    ),
    "compile_reward(signal_ranges nan)": (
        lambda: stlc.compile_reward(SPEC, "2A", 1, signal_ranges={"x": (math.nan, 1)}),
        "signal_ranges",
    ),
    "compile_reward(signal_ranges='x')": (
        lambda: stlc.compile_reward(SPEC, "2A", 1, signal_ranges="x"),
        "signal_ranges",
    ),
    "compile_exact(None)": (lambda: stlc.compile_exact(None, "1", 1), "spec"),
    "reward('abc')": (lambda: REWARD.reward("abc"), "window"),
    "reward(None)": (lambda: REWARD.reward(None), "window"),
    "reward(wrong shape)": (lambda: REWARD.reward(np.zeros((5, 1))), "window"),
    "rb(nan)": (lambda: REWARD.rb(np.full((2, 1), np.nan)), "window"),
    "robustness(None)": (lambda: stlc.robustness(None, TRACE), "formula"),
    "robustness(trace='abc')": (lambda: stlc.robustness(F, "abc"), "trace"),
    "robustness(t='0')": (lambda: stlc.robustness(F, TRACE, "0"), "time t"),
    "satisfied(trace=[[1]])": (lambda: stlc.satisfied(F, [[1]]), "trace"),
    "temporal_robustness(trace=None)": (lambda: stlc.temporal_robustness(F, None), "trace"),
    "delayed_robustness(delta='x')": (lambda: stlc.delayed_robustness(F, TRACE, "x"), "delta"),
    "robustness_signal(trace=None)": (lambda: stlc.robustness_signal(F, None), "trace"),
    "temporal_robustness_signal(3)": (lambda: stlc.temporal_robustness_signal(F, 3), "trace"),
    "load_csv(None)": (lambda: stlc.load_csv(None), "path"),
    "load_plugin(None)": (lambda: stlc.load_plugin(None), "path"),
    "Monitor(None)": (lambda: stlc.Monitor(None), "formula"),
    "Monitor(delta='x')": (lambda: stlc.Monitor(F, "x"), "delta"),
    "Monitor.push('abc')": (lambda: stlc.Monitor(F).push("abc"), "sample"),
    "TemporalRobustReward(spec=None)": (
        lambda: stlc.gym.TemporalRobustReward(gym_env(), None),
        "spec",
    ),
    "TemporalRobustReward(problem=3)": (
        lambda: stlc.gym.TemporalRobustReward(gym_env(), REACH, problem=3),
        "problem",
    ),
    "grid_env('x')": (lambda: stlc.gym.grid_env("x"), "task"),
    "point_env(noise='x')": (lambda: stlc.gym.point_env("reach", noise="x"), "noise"),
    "PointEnv(size='x')": (lambda: stlc.gym.PointEnv("x", (0, 0), 5), "size"),
    # delays beyond stlc.limits.MAX_DELTA (a MemoryError once)
    "delayed_robustness(delta=10**18)": (
        lambda: stlc.delayed_robustness(F, TRACE, 10**18),
        "delta must be an integer in [0, 1000000000]",
    ),
    "delayed_robustness_signal(delta=10**18)": (
        lambda: stlc.delayed_robustness_signal(F, TRACE, 10**18),
        "delta must be an integer in [0, 1000000000]",
    ),
    "delayed_robustness_batch(delta=10**18)": (
        lambda: delayed_robustness_batch(F, TRACE, 10**18),
        "delta must be an integer in [0, 1000000000]",
    ),
    "Monitor(delta=10**18)": (
        lambda: stlc.Monitor(F, 10**18),
        "delta must be an integer in [0, 1000000000]",
    ),
    "TemporalRobustReward(delta=10**18)": (
        lambda: stlc.gym.TemporalRobustReward(gym_env(), SPEC, delta=10**18),
        "delta must be an integer in [0, 1000000000]",
    ),
    # load_csv's signals: a collection of str (a TypeError once)
    "load_csv(signals=3)": (lambda: stlc.load_csv(PATROL_CSV, 3), "signals must be a collection"),
    "load_csv(signals='x')": (lambda: stlc.load_csv(PATROL_CSV, "x"), "got str 'x'"),
    "load_csv(signals=['x', 3])": (
        lambda: stlc.load_csv(PATROL_CSV, ["x", 3]),
        "in signals must be a str, got int 3",
    ),
    # the gym: env and slip (a TypeError and an AttributeError once)
    "TemporalRobustReward(env=None)": (
        lambda: stlc.gym.TemporalRobustReward(None, SPEC),
        "env must be a gymnasium.Env, got NoneType",
    ),
    "grid_env(slip=3)": (
        lambda: stlc.gym.grid_env("reach", slip=3),
        "slip must be None (the authors' slip) or a SlipModel, got int 3",
    ),
    "grid_env(slip='paper')": (lambda: stlc.gym.grid_env("reach", slip="paper"), "slip"),
    # windows: complex ones are refused, never cast; text names the argument
    "reward(complex)": (
        lambda: REWARD.reward(np.zeros((2, 1), complex)),
        "window must hold real numbers, got complex values",
    ),
    "reward_batch(complex)": (
        lambda: REWARD.reward_batch(np.zeros((3, 2, 1), complex)),
        "windows must hold real numbers",
    ),
    "reward_batch([[1j], [2]])": (lambda: REWARD.reward_batch([[1j], [2]]), "complex"),
    "rb_batch(complex)": (lambda: REWARD.rb_batch(np.zeros((2, 1), complex)), "windows"),
    "reward_batch('abc')": (
        lambda: REWARD.reward_batch("abc"),
        "windows must be an array of numbers, got str 'abc'",
    ),
    "rho_delayed_batch(ragged)": (lambda: REWARD.rho_delayed_batch([[1], [2, 3]]), "windows"),
    # signal_ranges: keys are the formula's signals, ranges finite (accepted once)
    "compile_reward(signal_ranges={3: ...})": (
        lambda: stlc.compile_reward(SPEC, "2A", 1, signal_ranges={3: (0, 1)}),
        "signal_ranges must map signal names (str) to (low, high), got the key int 3",
    ),
    "compile_reward(signal_ranges={'X': ...})": (
        lambda: stlc.compile_reward(SPEC, "2A", 1, signal_ranges={"X": (0, 1)}),
        "signal_ranges: the formula reads no signal 'X' (it reads: x)",
    ),
    "compile_reward(signal_ranges -inf)": (
        lambda: stlc.compile_reward(SPEC, "2A", 1, signal_ranges={"x": (-math.inf, 1)}),
        "signal_ranges: 'x' needs a finite range, got [-inf, 1.0]",
    ),
}


def gym_env():
    import gymnasium

    return gymnasium.make(ENV)


def _raises_naming(call, words):
    with pytest.raises(StlcError) as info:
        call()
    assert words in info.value.message, info.value.message


@pytest.mark.parametrize("name", CALLS)
def test_public_functions_check_their_arguments(name):
    _raises_naming(*CALLS[name])


def test_wrong_types_are_also_type_errors():
    for call in (lambda: stlc.loads_spec(None), lambda: stlc.parse(3), lambda: SPEC.select(3)):
        with pytest.raises(ArgumentError) as info:
            call()
        assert isinstance(info.value, TypeError)
    for call in (
        lambda: stlc.load_csv(PATROL_CSV, 3),
        lambda: stlc.gym.TemporalRobustReward(None, SPEC),
        lambda: stlc.gym.grid_env("reach", slip=3),
        lambda: REWARD.reward(np.zeros((2, 1), complex)),
        lambda: stlc.compile_reward(SPEC, "2A", 1, signal_ranges={3: (0, 1)}),
    ):
        with pytest.raises(ArgumentError):
            call()


def test_the_one_validator_names_the_argument_and_refuses_bools():
    from stlc.errors import ConfigError, require, require_int

    assert require("a", str, "text") == "a"
    assert require_int(np.int64(3), "delta") == 3 and type(require_int(np.int64(3), "d")) is int
    for bad in (True, 1.0, "1", None, -1, np.int8(-2)):
        with pytest.raises(ArgumentError, match="delta must be an integer >= 0, got "):
            require_int(bad, "delta")
    with pytest.raises(ConfigError, match=r"horizon must be an integer >= 1, got 0$"):
        require_int(0, "horizon", 1, ConfigError)
    with pytest.raises(ArgumentError, match=r"n must be a int or float, got bool$"):
        require(True, (int, float), "n")
    with pytest.raises(ConfigError, match=r"k must be an integer in \[1, 3\], got 4$"):
        require_int(4, "k", 1, ConfigError, high=3)
    assert require_int(3, "k", 1, high=3) == 3
    with pytest.raises(ArgumentError, match=r"a name must be a non-empty str, got str ''") as e:
        require("", str, "a name", expected="a non-empty str", valid=bool, show=True, hint="h")
    assert e.value.hint == "h" and require("a", str, "a name", valid=bool) == "a"
    for call in (  # numpy integers are integers at every entry point that takes one
        lambda: stlc.delayed_robustness_signal("x > 2", {"x": [1.0, 3.0]}, np.int64(1)),
        lambda: stlc.compile_reward(SPEC, "1A", np.int64(1)),
        lambda: stlc.gym.grid_env("reach", horizon=np.int32(5)),
    ):
        call()
    assert type(stlc.compile_reward(SPEC, "1A", np.int64(1)).delta) is int


def test_large_delays_cost_what_the_trace_does():
    """rho_delta reads delays past t + hrz - 1 as the held first sample, so a delta up to
    MAX_DELTA pads the trace by at most n + hrz samples: exact, and instant."""
    rng = np.random.default_rng(9)
    for text in ("F[0,3) (x > 0.5)", "G[1,4) F[0,2) (x < 0.3) | (x > 0.9)"):
        h = stlc.hrz(text)
        trace = {"x": rng.random(h + 6)}
        n = len(trace["x"])
        big = delayed_robustness_signal(text, trace, stlc.limits.MAX_DELTA)
        assert big.tolist() == delayed_robustness_signal(text, trace, n + h).tolist()
        for t in range(n - h + 1):
            value = stlc.delayed_robustness(text, trace, stlc.limits.MAX_DELTA, t)
            assert value == stlc.delayed_robustness(text, trace, t + h, t) == big[t]
        batch = {"x": np.stack([trace["x"], trace["x"][::-1]])}
        assert delayed_robustness_batch(text, batch, 10**9).tolist() == [
            stlc.delayed_robustness(text, {"x": row}, 10**9) for row in batch["x"]
        ]
    assert stlc.delayed_robustness(F, TRACE, np.int64(3)) == stlc.delayed_robustness(F, TRACE, 3)


def test_a_monitor_s_delay_state_is_estimated_first(monkeypatch):
    monkeypatch.setenv("STLC_MAX_MEMORY", "1M")
    with pytest.raises(StlcError, match="a monitor with delta = 100000 would need about") as info:
        stlc.Monitor(F, 100_000)
    assert "STLC_MAX_MEMORY" in info.value.hint
    assert stlc.Monitor(F, 2).delta == 2


def test_a_product_state_that_does_not_fit_is_refused(capsys, tmp_path):
    """M_0..M_delta as digits of an int64 code: an exact integer test, never a float overflow."""
    from stlc.mdp.tables import _product_fits

    assert _product_fits(2, 61) and not _product_fits(2, 62)
    assert _product_fits(3, 39) and not _product_fits(3, 40)  # 3**39 < 2**62 < 3**40
    assert not _product_fits(10**6, 10**9)  # at once: no power is computed
    for state in ("tau", "product"):
        edits = {"d": ("delta = 2", "delta = 1000"), "s": ('state = "tau"', f'state = "{state}"')}
        code, _, err = run(capsys, "optimum", config(tmp_path, f"{state}.toml", **edits))
        assert code == 1 and "M_0..M_1000 do not fit an int64 code" in err, err


def test_evaluation_rollouts_are_estimated_by_the_one_estimate(monkeypatch):
    from dataclasses import replace

    from stlc.learn.evaluate import rollouts
    from stlc.learn.protocols import PROTOCOLS
    from stlc.learn.qlearning import train
    from stlc.mdp.tables import build_mdp
    from stlc.worlds.grid import grid_world

    mdp = build_mdp(
        grid_world(4, (2, 2)), stlc.load_spec(SPECS / "patrol.stl").select(), "1A", 1, "tau"
    )
    learning = replace(PROTOCOLS["authors"], episodes=1)
    table = train(mdp, learning, seed=0, progress=False, curve=False).table
    seen = []
    monkeypatch.setattr("stlc.learn.evaluate.check_rollouts", lambda *a: seen.append(a))
    assert rollouts(mdp, table, learning, 3, 0).shape == (3, mdp.steps(learning) + 1)
    assert seen == [(3, mdp.steps(learning), 2, 10)]  # patrol: 10 nodes
    monkeypatch.undo()
    monkeypatch.setenv("STLC_MAX_MEMORY", "1M")
    with pytest.raises(StlcError, match="1000000 rollouts would need about") as info:
        rollouts(mdp, table, learning, 10**6, 0)
    assert "evaluate with fewer rollouts" in info.value.hint


@pytest.mark.parametrize("low", ["-1e3", "-inf", "-Infinity"])
def test_rho_bounds_may_be_negative_from_the_cli(capsys, tmp_path, low):
    out = tmp_path / "r.py"
    argv = ["compile", REACH, "--problem", "2A", "--delta", "2", "--rho-bounds", low, "5"]
    code, text, err = run(capsys, *argv, "--normalize", "none", "-o", out, "--json")
    assert code == 0, err
    assert json.loads(text)["rho_low"] in (-1000.0, "-inf") and out.exists()


# ---------------------------------------------------------------- 17: shared sub-formulas


def _shared(n=40):
    p = A.Atom("x")
    for _ in range(n):
        p = A.And(p, p)
    return p


@pytest.mark.parametrize(
    "call",
    [
        hash,
        lambda p: p == _shared(),
        size_and_depth,
        A.names,
        A.walk,
        stlc.hrz,
        lambda p: stlc.robustness(p, {"x": [1.0]}),
        lambda p: stlc.satisfied(p, {"x": [1.0]}),
        lambda p: stlc.temporal_robustness(p, {"x": [1.0, 2.0]}),
    ],
)
def test_shared_sub_formulas_are_visited_once(call):
    # 2^41 - 1 nodes as a tree, 41 shared ones: a pass that walks the tree never ends, one
    # that visits each shared node once takes milliseconds. The alarm only ends a hang; it is
    # no speed limit.
    def stop(*args):
        raise TimeoutError("exponential in the sharing")

    previous = signal.signal(signal.SIGALRM, stop)
    signal.alarm(120)
    try:
        with contextlib.suppress(StlcError):
            call(_shared())
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def test_what_would_be_exponential_is_refused():
    for call in (
        stlc.to_text,
        stlc.spec.check_formula,
        as_formula,
        lambda p: stlc.robustness(p, {"x": [1.0]}),
        stlc.Monitor,
    ):
        with pytest.raises(StlcError, match="2199023255551 nodes"):
            call(_shared())
    assert size_and_depth(_shared()) == (2**41 - 1, 41)


def test_compile_says_how_to_name_one_of_several_formulas(capsys, tmp_path):
    spec = tmp_path / "s2.stl"
    spec.write_text("signal x in [0, 1]\nspec s := F[0,3) x > 0.5\nspec u := G[0,3) x > 0.5\n")
    argv = ["compile", spec, "--problem", "2A", "--delta", "1", "-o", tmp_path / "r.py"]
    code, _, err = run(capsys, *argv)
    assert code == 1 and "defines 2 formulas (s, u); name one" in err, err
    assert "hint: name one with --spec NAME" in err and not (tmp_path / "r.py").exists()
    with pytest.raises(StlcError, match="name one") as info:
        stlc.compile_reward(spec, "2A", 1)
    assert info.value.hint == "name one with name=NAME"


def test_compile_names_the_rho_bounds_option_as_typed(capsys, tmp_path):
    argv = ["compile", REACH, "--problem", "2A", "--delta", "2", "-o", tmp_path / "r.py"]
    code, _, err = run(capsys, *argv, "--rho-bounds", "1", "0")
    assert code == 1 and "error: --rho-bounds needs LOW <= HIGH, got 1.0 0.0" in err, err
    with pytest.raises(StlcError, match=r"rho_bounds needs low <= high, got \[1.0, 0.0\]"):
        stlc.compile_reward(Path(REACH), "2A", 2, rho_bounds=(1, 0))
