"""Sizes: what a computation would allocate is estimated before it is allocated, and each
estimate of stlc.limits is within a factor of 2 of the real allocation. Limits are set low."""

import re
from pathlib import Path

import numpy as np
import pytest

from stlc.cli import main
from stlc.errors import StlcError
from stlc.worlds.slip import uniform_slip

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs"


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    if code:
        assert err.startswith("error: ") or ": error: " in err.splitlines()[0], err
    return code, out, err


@pytest.fixture
def no_dense_matrices(monkeypatch):
    """np.eye refuses to build anything large: the estimate must come first."""
    real = np.eye

    def eye(n, *args, **kwargs):
        assert n <= 100, f"allocated a {n} x {n} matrix before any size check"
        return real(n, *args, **kwargs)

    monkeypatch.setattr(np, "eye", eye)


def test_a_world_with_many_actions_is_refused_before_its_slip_matrix(
    capsys, tmp_path, monkeypatch, no_dense_matrices
):
    monkeypatch.setenv("STLC_MAX_MEMORY", "1M")
    with pytest.raises(StlcError, match="a slip matrix of 1000 x 1000 actions would need"):
        uniform_slip(0.1, [f"a{i}" for i in range(1000)])
    (tmp_path / "corridor.stl").write_text((SPECS / "corridor.stl").read_text())
    text = (SPECS / "corridor.toml").read_text()
    many = ", ".join(f'"a{i}"' for i in range(1000))
    text = re.sub(r"actions = \[.*\]", f'actions = ["left", "right", "stay", {many}]', text)
    (tmp_path / "many.toml").write_text(text)
    for command in ("train", "optimum"):
        code, _, err = run(capsys, command, tmp_path / "many.toml")
        assert code == 1 and "would need about" in err and "STLC_MAX_MEMORY" in err, err


def test_a_huge_spec_is_refused_before_it_is_parsed(capsys, tmp_path, monkeypatch):
    import stlc.limits
    import stlc.syntax.parser

    monkeypatch.setattr(stlc.limits, "MAX_TOKENS", 50)
    spec = tmp_path / "huge.stl"
    spec.write_text("signal x\nspec s := F[0,3) (" + " & ".join(["x > 0"] * 20) + ")\n")
    small = tmp_path / "small.stl"
    small.write_text("# " + "a comment is no token " * 50 + "\nspec s := F[0,3) x > 0\n")
    assert run(capsys, "check", small)[0] == 0

    def never():
        raise AssertionError("the parser ran on a spec that is refused")

    monkeypatch.setattr(stlc.syntax.parser, "_lark", never)
    code, _, err = run(capsys, "check", spec)
    assert code == 1 and "has more than 50 tokens" in err and "MAX_TOKENS" in err
    with pytest.raises(StlcError, match="more than 50 tokens"):
        stlc.syntax.parser.parse(" & ".join(["x > 0"] * 20))
