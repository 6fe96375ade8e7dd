"""Files a user gives stlc, and files it writes: forged plug-ins run nothing, output paths that
cannot be written, checkpoints and configs that are not what they claim. Every bad input ends in
an StlcError (exit 1 and `error: ...` in the CLI), within seconds, and nothing is lost."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

import stlc
from stlc.cli import main
from stlc.compiler.emit import checksum
from stlc.errors import StlcError
from stlc.fileio import write_atomic
from tests.cli_helpers import run

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs"
REACH = str(SPECS / "reach.stl")


# ---------------------------------------------------------------- plug-ins


@pytest.fixture(scope="module")
def plugin_body(tmp_path_factory):
    """The text of a compiled plug-in without its checksum line."""
    good = tmp_path_factory.mktemp("plugin") / "good.py"
    assert main(["compile", REACH, "--problem", "1A", "--delta", "2", "-o", str(good)]) == 0
    return good.read_text().rstrip("\n").rpartition("\n")[0] + "\n"


def forge(tmp_path, text):
    """A plug-in with `text` as its body and a correct checksum (anyone can compute one)."""
    path = tmp_path / "forged.py"
    path.write_text(text + f"CHECKSUM = {checksum(text)!r}\n")
    return path


@pytest.mark.parametrize(
    "extra",
    [
        "__getattr__ = exit\n",
        "__getattr__ = input\n",
        "def __getattr__(name):\n    raise SystemExit(7)\n",
        "def __dir__():\n    raise SystemExit(7)\n",
    ],
)
def test_a_module_getattr_is_refused_before_any_lookup_runs_it(tmp_path, plugin_body, extra):
    # Without OFFSET the metadata lookup of the missing constant would call __getattr__.
    forged = forge(tmp_path, plugin_body.replace("OFFSET = 1.0\n", "") + extra)
    with pytest.raises(StlcError, match=r"dunder name .* refused without running it"):
        stlc.load_plugin(forged)


def test_a_constant_bound_twice_is_refused_before_the_module_runs(tmp_path, plugin_body):
    forged = forge(tmp_path, plugin_body + "PROBLEM = '2A'\n")
    with pytest.raises(StlcError, match="'PROBLEM' is bound twice"):
        stlc.load_plugin(forged)
    forged = forge(tmp_path, plugin_body + "def reward_batch(windows):\n    return windows\n")
    with pytest.raises(StlcError, match="'reward_batch' is bound twice"):
        stlc.load_plugin(forged)


def test_plugin_metadata_is_read_from_literals_not_from_running_code(tmp_path, plugin_body):
    text = plugin_body.replace("TAU = 4\n", "TAU = HRZ_INNER\n")
    with pytest.raises(StlcError, match="TAU is not a literal constant"):
        stlc.load_plugin(forge(tmp_path, text))
    text = plugin_body.replace("\ndef reward(window):", "\ndef reward_(window):")
    with pytest.raises(StlcError, match=r"lacks the function reward\(\)"):
        stlc.load_plugin(forge(tmp_path, text))
    assert stlc.load_plugin(forge(tmp_path, plugin_body)).tau == 4


# ---------------------------------------------------------------- output paths


def test_a_name_too_long_is_an_error_not_a_traceback(capsys, tmp_path):
    long = tmp_path / ("a" * 300 + ".py")
    code, _, err = run(capsys, "compile", REACH, "--problem", "1A", "--delta", "2", "-o", long)
    assert code == 1 and "cannot write" in err and "File name too long" in err
    # A legal name of 250 characters is written: its temporary name is kept short.
    legal = tmp_path / ("b" * 247 + ".py")
    assert run(capsys, "compile", REACH, "--problem", "1A", "--delta", "2", "-o", legal)[0] == 0
    assert legal.read_text().startswith('"""') and [p.name for p in tmp_path.iterdir()] == [
        legal.name
    ]


def test_a_read_only_target_is_refused_and_kept(capsys, tmp_path):
    target = tmp_path / "out.py"
    target.write_text("mine")
    target.chmod(0o444)
    code, _, err = run(capsys, "compile", REACH, "--problem", "1A", "--delta", "2", "-o", target)
    assert code == 1 and f"cannot write {target}: it exists and is read-only" in err
    assert "chmod u+w" in err and target.read_text() == "mine"


def test_a_directory_that_cannot_be_searched_is_an_error(tmp_path, monkeypatch):
    def refuse(self, *args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr("pathlib.Path.is_dir", refuse)  # what a mode 0o600 directory does
    with pytest.raises(StlcError, match=r"cannot write .*out.py: Permission denied"):
        write_atomic(tmp_path / "locked" / "out.py", "x")
    monkeypatch.undo()
    monkeypatch.setattr("pathlib.Path.lstat", refuse)
    with pytest.raises(StlcError, match=r"cannot write .*out.py: Permission denied"):
        write_atomic(tmp_path / "out.py", "x")
    monkeypatch.undo()
    with pytest.raises(StlcError, match="embedded null byte"):
        write_atomic(f"{tmp_path}/a\0b", "x")


# ---------------------------------------------------------------- training runs and checkpoints


def reach_config(tmp_path):
    (tmp_path / "reach.stl").write_text((SPECS / "reach.stl").read_text())
    path = tmp_path / "exp.toml"
    path.write_text((SPECS / "reach-1A.toml").read_text())
    return path


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A config and the run directory of 3 episodes of it."""
    tmp = tmp_path_factory.mktemp("trained")
    cfg, out = reach_config(tmp), tmp / "run"
    assert main(["train", str(cfg), "--episodes", "3", "--out", str(out)]) == 0
    return cfg, out


def test_resume_without_a_checkpoint_is_refused(capsys, tmp_path):
    cfg, out = reach_config(tmp_path), tmp_path / "run"
    code, _, err = run(capsys, "train", cfg, "--episodes", "3", "--out", out, "--resume")
    assert code == 1 and f"--resume: {out} holds no checkpoint.npz to continue" in err
    assert not (out / "eval.json").exists()


def test_resume_true_without_a_checkpoint_file_is_refused(tmp_path):
    from stlc.experiments.config import load_config
    from stlc.experiments.run import prepare, run_experiment

    experiment = prepare(load_config(reach_config(tmp_path)), "tau", None, 3)
    with pytest.raises(StlcError, match=r"no checkpoint .* to continue"):
        run_experiment(experiment, 0, checkpoint=tmp_path / "none.npz", resume=True)


def test_a_checkpoint_that_is_a_fifo_is_refused_without_blocking(capsys, tmp_path, trained):
    cfg, _ = trained
    fifo = tmp_path / "fifo.npz"
    os.mkfifo(fifo)
    code, _, err = run(capsys, "eval", cfg, fifo)
    assert code == 1 and "is not a regular file" in err


def rewritten(tmp_path, source, edit, reseal):
    """A copy of checkpoint `source` whose metadata `edit` changed, the seal recomputed or not."""
    from stlc.learn.checkpoint import _seal

    with np.load(source) as archive:
        arrays = {name: archive[name] for name in archive.files}
    meta = json.loads(str(arrays.pop("meta")[()]))
    edit(meta)
    if reseal:
        meta["seal"] = _seal(meta)
    target = tmp_path / "edited.npz"
    np.savez(target, meta=np.array(json.dumps(meta)), **arrays)
    return target


def _state(value):
    def edit(meta):
        meta["rng"]["state"]["state"] = value

    return edit


def test_the_generator_state_is_sealed_and_checked(capsys, tmp_path, trained):
    cfg, out = trained
    source = out / "checkpoint.npz"
    edited = rewritten(tmp_path, source, _state(12345), reseal=False)
    code, _, err = run(capsys, "eval", cfg, edited)
    assert code == 1 and "the seal of its metadata" in err
    for value, reseal in ((2**200, True), (-1, True), ("x", True)):
        edited = rewritten(tmp_path, source, _state(value), reseal)
        code, _, err = run(capsys, "eval", cfg, edited)
        assert code == 1 and "the random generator state is malformed" in err, err

    def other_generator(meta):
        meta["rng"]["bit_generator"] = "MT19937"

    code, _, err = run(capsys, "eval", cfg, rewritten(tmp_path, source, other_generator, True))
    assert code == 1 and "not PCG64" in err
    assert run(capsys, "eval", cfg, source)[0] == 0


@pytest.mark.parametrize(
    "spec, message",
    [
        ("/etc/passwd", "task.spec must name a .stl spec file, got '/etc/passwd'"),
        ("../outside.stl", "task.spec must be a path inside the config's directory"),
        ("/tmp/anywhere.stl", "task.spec must be a path inside the config's directory"),
    ],
)
def test_a_config_spec_outside_its_directory_is_refused_unread(capsys, tmp_path, spec, message):
    (tmp_path / "outside.stl").write_text("secret line\n")
    inner = tmp_path / "inner"
    inner.mkdir()
    text = (SPECS / "reach-1A.toml").read_text().replace('spec = "reach.stl"', f'spec = "{spec}"')
    (inner / "exp.toml").write_text(text)
    code, _, err = run(capsys, "optimum", inner / "exp.toml")
    assert code == 1 and message in err and "secret" not in err and "root:" not in err
