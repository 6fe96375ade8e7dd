"""Every example runs: smoke tests through their main()."""

import importlib.util
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.py"))


def _load(path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_has_a_docstring_and_main(path):
    module = _load(path)
    assert module.__doc__ and callable(module.main)


def test_monitor_trace_example(capsys):
    scores = _load(EXAMPLES[[p.stem for p in EXAMPLES].index("monitor_trace")]).main([])
    assert scores["rho"] == 0.5 and scores["theta-"] == 1.0


def test_plain_rl_loop_example():
    returns = _load(EXAMPLES[[p.stem for p in EXAMPLES].index("plain_rl_loop")]).main(episodes=2)
    assert len(returns) == 2 and all(-13 <= r <= 0 for r in returns)


def test_custom_world_example():
    out = _load(EXAMPLES[[p.stem for p in EXAMPLES].index("custom_world")]).main(episodes=2000)
    assert 0 <= out["exact"] <= out["optimum"] + 1e-9
    assert out["exact"] >= 0.8 * out["optimum"]
