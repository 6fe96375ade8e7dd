"""Files a user gives stlc, and files it writes: forged plug-ins run nothing, output paths that
cannot be written, checkpoints and configs that are not what they claim. Every bad input ends in
an StlcError (exit 1 and `error: ...` in the CLI), within seconds, and nothing is lost."""

from pathlib import Path

import pytest

import stlc
from stlc.cli import main
from stlc.compiler.emit import checksum
from stlc.errors import StlcError
from stlc.fileio import write_atomic

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs"
REACH = str(SPECS / "reach.stl")


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    if code:
        assert err.startswith("error: ") or ": error: " in err.splitlines()[0], err
    return code, out, err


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
