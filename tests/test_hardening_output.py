"""What stlc prints: JSON on stdout stays machine-readable while the plan and the progress of
a long computation still go to stderr; the public API names every per-sample function."""

import json
from pathlib import Path

import stlc
from stlc.cli import main

SPECS = Path(__file__).resolve().parents[1] / "specs"


def test_optimum_json_still_prints_its_plans_on_stderr(capsys):
    assert main(["optimum", str(SPECS / "reach-1A.toml"), "--json"]) == 0
    out, err = capsys.readouterr()
    assert isinstance(json.loads(out), dict)
    assert "reach problem 1, delta 2:" in err and "product states" in err


def test_satisfied_signal_is_public():
    assert "satisfied_signal" in stlc.__all__
    assert stlc.satisfied_signal("F[0,2) x > 0", {"x": [-1.0, 1.0, -1.0]}).tolist() == [
        True,
        True,
        False,
    ]
