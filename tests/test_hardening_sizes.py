"""Sizes: what a computation would allocate is estimated before it is allocated, and each
estimate of stlc.limits is within a factor of 2 of the real allocation. Limits are set low."""

import re
from pathlib import Path

import numpy as np
import pytest

from stlc.errors import StlcError
from stlc.worlds.slip import uniform_slip
from tests.cli_helpers import run

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs"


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


# ---------------------------------------------------------------- estimates against allocations


def _peak(call):
    import tracemalloc

    tracemalloc.start()
    try:
        call()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("name", ["reach-1A", "corridor"])
def test_the_rollouts_estimate_is_within_a_factor_2_of_the_allocation(name):
    from stlc.experiments.config import load_config
    from stlc.experiments.run import prepare
    from stlc.learn.evaluate import rollouts, trajectory_metrics
    from stlc.learn.qlearning import QTable
    from stlc.limits import rollouts_bytes
    from stlc.syntax.structure import size_and_depth

    config = load_config(SPECS / f"{name}.toml")
    mdp = prepare(config, config.state, None, 3).mdp
    learning, world = prepare(config, config.state, None, 3).learning, mdp.world
    table = QTable.empty(world.n_actions)

    def evaluate(n):
        paths = rollouts(mdp, table, learning, n, 0)
        trajectory_metrics(world, mdp.formula, mdp.delta, paths[:, : mdp.last + 1])

    evaluate(5)  # compiled kernels and caches are not what grows with n
    real = _peak(lambda: evaluate(1500)) - _peak(lambda: evaluate(500))
    nodes = size_and_depth(mdp.formula.expanded)[0]
    estimate = rollouts_bytes(1000, mdp.steps(learning), len(world.signals), nodes)
    assert real / 2 <= estimate <= 2 * real, (estimate, real)


def test_the_world_and_slip_estimates_are_within_a_factor_2_of_their_allocation():
    from stlc.worlds.grid import grid_world
    from stlc.worlds.slip import MATRIX_BYTES
    from stlc.worlds.world import GRAPH_BYTES_PER_NODE

    grid_world(3, (1, 1))
    real = _peak(lambda: grid_world(30, (1, 1)))  # the graph and the dense build tables
    nodes, actions = 30 * 30, 9
    estimate = nodes * GRAPH_BYTES_PER_NODE + nodes * actions * actions * 24
    assert real / 2 <= estimate <= 2 * real, (estimate, real)
    matrix = uniform_slip(0.1, [f"a{i}" for i in range(50)]).matrix
    assert matrix.nbytes <= 50 * 50 * MATRIX_BYTES <= 2 * 3 * matrix.nbytes
