"""Worlds: slip models, transition probabilities, Gymnasium faces."""

import math
import warnings

import networkx as nx
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import stlc
from stlc.compiler.reward import compile_reward
from stlc.errors import ConfigError
from stlc.gym.world_env import TauHistory, WorldEnv
from stlc.worlds.grid import grid_world
from stlc.worlds.slip import COMPASS, PAPER_SLIP_PROBABILITY, no_slip, paper_slip, uniform_slip
from stlc.worlds.world import world_from_graph


def test_paper_slip_probability_and_table():
    assert math.isclose(PAPER_SLIP_PROBABILITY, 0.18141, abs_tol=1e-5)
    m = paper_slip().matrix
    i = {a: k for k, a in enumerate(COMPASS)}
    p = PAPER_SLIP_PROBABILITY
    assert math.isclose(m[i["N"], i["N"]], 1 - p)
    assert math.isclose(m[i["N"], i["NE"]], p / 3) and math.isclose(m[i["N"], i["stay"]], p / 3)
    assert math.isclose(m[i["NW"], i["stay"]], 2 * p / 3)  # a repeated entry counts twice
    assert math.isclose(m[i["SW"], i["SW"]], 1 - p + p / 3)
    assert m[i["stay"], i["stay"]] == 1.0
    assert np.allclose(m.sum(axis=1), 1)


def dense_transition(w, slip):
    """P[s, a, s'] literally: intending a executes b with slip[a, b] and moves to moves[s, b]."""
    p = np.zeros((w.n_nodes, w.n_actions, w.n_nodes))
    for s in range(w.n_nodes):
        for a in range(w.n_actions):
            for b in range(w.n_actions):
                p[s, a, w.moves[s, b]] += slip.matrix[a, b]
    return p


@pytest.mark.parametrize("slip", [paper_slip(), uniform_slip(0.3), no_slip()])
def test_transitions_are_distributions(slip):
    w = grid_world(5, (1, 1), slip, obstacles=[(2, 2)])
    assert np.allclose(w.probabilities.sum(axis=2), 1.0)
    assert (2, 2) not in w.nodes
    dense = np.zeros((w.n_nodes, w.n_actions, w.n_nodes))
    for s in range(w.n_nodes):
        for a in range(w.n_actions):
            listed = [j for j in w.successors[s, a] if j >= 0]
            assert listed == sorted(set(listed))  # distinct, ascending, padding last
            for j, p in zip(w.successors[s, a], w.probabilities[s, a], strict=True):
                if j >= 0:
                    assert p > 0
                    dense[s, a, j] += p
    assert np.allclose(dense, dense_transition(w, slip))
    assert np.allclose(w.cumulative[..., -1], 1.0)


def test_moves_off_the_grid_or_into_obstacles_are_cancelled():
    w = grid_world(3, (0, 0), no_slip(), obstacles=[(1, 1)])
    s = w.nodes.index((0, 0))
    moves = {a: w.nodes[w.moves[s, k]] for k, a in enumerate(w.actions)}
    assert moves["S"] == moves["W"] == moves["SW"] == (0, 0)
    assert moves["NE"] == (0, 0)  # into the obstacle
    assert moves["N"] == (0, 1) and moves["E"] == (1, 0)


def test_sampled_frequencies_match_the_model():
    w = grid_world(4, (0, 0))
    env = WorldEnv(w, horizon=1)
    counts = np.zeros(w.n_nodes)
    n = 20000
    env.reset(seed=3)
    north = COMPASS.index("N")
    for _ in range(n):
        env.reset()
        node, *_ = env.step(np.int64(north))
        counts[int(node)] += 1
    expected = dense_transition(w, paper_slip())[w.start, north]
    se = np.sqrt(expected * (1 - expected) / n)
    assert np.all(np.abs(counts / n - expected) <= 5 * se + 1e-12)


def test_tau_window_contents_after_actions():
    w = grid_world(4, (2, 2), no_slip())
    reward = compile_reward(stlc.load_spec("specs/patrol.stl"), "1A", 1)
    env = TauHistory(WorldEnv(w, 13), reward)
    obs, _ = env.reset(seed=0)
    b, a_cell = w.nodes.index((2, 2)), w.nodes.index((1, 3))
    assert obs.tolist() == [b] * 4  # padded with s0
    rewards = []
    for action in ("NW", "SE", "NW", "SE"):
        obs, r, _, _, info = env.step(np.int64(COMPASS.index(action)))
        rewards.append(r)
    assert obs.tolist() == [a_cell, b, a_cell, b]
    assert info["labels"] == {"x": 2.5, "y": 2.5}
    assert rewards[-1] == reward.reward(np.array([[1.5, 3.5], [2.5, 2.5], [1.5, 3.5], [2.5, 2.5]]))
    assert rewards[0] == -1.0  # (B, B, B, A): the delayed window B B B has no A


def test_gymnasium_env_checker_passes():
    w = grid_world(4, (2, 2))
    reward = compile_reward(stlc.load_spec("specs/patrol.stl"), "2A", 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(WorldEnv(w, 13), skip_render_check=True)
        check_env(TauHistory(WorldEnv(w, 13), reward), skip_render_check=True)


def test_env_is_deterministic_under_a_seed():
    w = grid_world(4, (2, 2))

    def roll(seed):
        env = WorldEnv(w, 13)
        env.reset(seed=seed)
        return [int(env.step(np.int64(k % 9))[0]) for k in range(13)]

    assert roll(7) == roll(7)
    assert roll(7) != roll(8)


def test_graph_world_errors():
    g = nx.MultiDiGraph()
    g.add_node("a", labels={"x": 0.0})
    g.add_node("b", labels={"y": 1.0})
    with pytest.raises(ConfigError, match="must label the signals"):
        world_from_graph(g, "a", ("go",), no_slip(("go",)))
    g = nx.MultiDiGraph()
    g.add_node("a", labels={"x": 0.0})
    g.add_edge("a", "a", action="jump")
    with pytest.raises(ConfigError, match="unknown action 'jump'"):
        world_from_graph(g, "a", ("go",), no_slip(("go",)))
    with pytest.raises(ConfigError, match="not a node"):
        world_from_graph(g, "z", ("go",), no_slip(("go",)))
    with pytest.raises(ConfigError, match="outside the grid"):
        grid_world(3, (5, 5))
    with pytest.raises(ConfigError, match="slip probability"):
        uniform_slip(1.5)
    with pytest.raises(ConfigError, match="horizon"):
        WorldEnv(grid_world(3, (0, 0)), 0)
