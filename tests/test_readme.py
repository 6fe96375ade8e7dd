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


def _console_blocks():
    """(command, expected output) of every README console block of check, monitor, compile."""
    blocks = []
    for chunk in README.split("```console\n")[1:]:
        body = chunk.split("```", 1)[0].rstrip("\n").splitlines()
        if body and body[0].startswith(("$ stlc check specs", "$ stlc monitor", "$ stlc compile")):
            blocks.append((body[0][len("$ stlc ") :], "\n".join(body[1:])))
    return blocks


def test_readme_console_output_is_current(tmp_path, monkeypatch, capsys):
    import shutil

    from stlc.cli import main

    root = Path(__file__).resolve().parents[1]
    shutil.copytree(root / "specs", tmp_path / "specs")
    shutil.copytree(root / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    blocks = _console_blocks()
    assert len(blocks) == 4
    for command, expected in blocks:
        assert main(command.split()) == 0, command
        assert capsys.readouterr().out.rstrip("\n") == expected, command


def test_readme_error_example():
    spec = "signal x, y\nspec s := F[0,3) xs > 1\n"
    try:
        stlc.loads_spec(spec, "bad.stl")
    except stlc.StlcError as err:
        shown = err.format()
    block = README.split("$ stlc check bad.stl\n", 1)[1].split("```", 1)[0].rstrip("\n")
    assert shown == block


def test_readme_rl_loop_runs_verbatim(tmp_path, monkeypatch):
    """The plug-in loop of the README, executed as printed, on the paper's 4 x 4 grid."""
    import importlib.util
    import sys

    from stlc.compiler.plugin import write_plugin
    from stlc.gym.world_env import WorldEnv
    from stlc.worlds.grid import grid_world

    block = next(
        chunk.split("```", 1)[0]
        for chunk in README.split("```python\n")[1:]
        if "import reward_patrol as R" in chunk
    )
    spec = stlc.load_spec(Path(__file__).resolve().parents[1] / "specs" / "patrol.stl")
    path = write_plugin(stlc.compile_reward(spec, "1A", delta=1), tmp_path / "reward_patrol.py")
    loader = importlib.util.spec_from_file_location("reward_patrol", path)
    assert loader is not None and loader.loader is not None
    module = importlib.util.module_from_spec(loader)
    loader.loader.exec_module(module)
    monkeypatch.setitem(sys.modules, "reward_patrol", module)
    rng = np.random.default_rng(0)
    seen = []

    def policy(obs, window):
        assert window.shape == (module.TAU, len(module.SIGNALS))
        seen.append(obs)
        return np.int64(rng.integers(9))

    env = WorldEnv(grid_world(4, (2, 2)), horizon=module.H + module.HRZ_INNER - 2)
    scope = {"env": env, "policy": policy}
    exec(compile(block, "README.md", "exec"), scope)
    assert len(seen) == module.H + module.HRZ_INNER - 2 == 13
    assert isinstance(scope["r"], float) and -1.0 <= scope["r"] <= 0.0
