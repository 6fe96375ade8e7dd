"""The numbers the README shows are the numbers stlc computes."""

import math
from pathlib import Path

import numpy as np

import stlc

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def test_readme_semantics_example():
    xs = {"x": np.array([0.0, 0.2, 0.9, 1.0, 0.7])}
    assert stlc.robustness("F[0,3) (x > 0.5)", xs) == 0.4
    assert stlc.satisfied("F[0,3) (x > 0.5)", xs)
    assert np.allclose(stlc.robustness_signal("F[0,3) (x > 0.5)", xs), [0.4, 0.5, 0.5, 0.5, 0.2])
    assert stlc.temporal_robustness("x > 0.5", xs, t=2) == 0
    assert stlc.temporal_robustness("x > 0.5", xs, t=2, side="right") == math.inf
    assert math.isclose(stlc.delayed_robustness("F[0,3) (x > 0.5)", xs, 1), -0.3)


def test_readme_opens_with_the_two_setup_commands():
    first = README.split("```sh", 1)[1].split("```", 1)[0]
    assert "pip install . && .venv/bin/stlc reproduce" in first
    assert "pip install -e '.[test]' && .venv/bin/pytest" in first


def test_ci_runs_the_readme_commands():
    ci = (Path(__file__).resolve().parents[1] / ".ci" / "run").read_text()
    assert "python3 -m venv .venv && .venv/bin/pip install -q -e '.[test]'" in ci
    assert ".venv/bin/pytest" in ci
