"""The product state's one transition (stlc.mdp.product_kernel) and everything that moves a
product state: they must agree state for state and reward for reward.

On tiny random worlds and random fragment formulas, with delta 0..2 and both problems, one
walk through the world is stepped by the shared function, and then:

- the dynamic program's successors (stlc.learn.optimum_kernel) contain each step;
- the learner's observed transitions (one episode of stlc.learn.qlearning_kernel) are the same
  states in the same order, with the same return;
- the Gymnasium wrapper's stream tracker (stlc.monitor.product.ProductTracker), fed the walk's
  labels, holds the same M after every sample and the same objective;
- on the same world without slip, the evaluation's rollout (stlc.learn.evaluate_kernel) follows
  the path of its policy, and its exact value is the objective at the end of that path.
"""

from __future__ import annotations

from dataclasses import replace

import networkx as nx
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.compiler.exact import compile_exact
from stlc.learn import optimum_kernel as D
from stlc.learn import qlearning_kernel as Q
from stlc.learn.config import QLearningConfig
from stlc.learn.evaluate import exact_value, rollouts
from stlc.learn.qlearning import QTable, RowLists, train
from stlc.mdp import layout as L
from stlc.mdp import product_kernel as P
from stlc.mdp.tables import LearningMDP, build_mdp
from stlc.monitor.product import ProductTracker
from stlc.worlds.grid import grid_world
from stlc.worlds.slip import no_slip, uniform_slip
from stlc.worlds.world import world_from_graph

CONFIG = QLearningConfig(episodes=1, epsilon=1.0, ties="first")


def _spec(phi):
    return stlc.loads_spec(f"signal x in [-4, 4], y in [-4, 4]\nspec s := {stlc.to_text(phi)}")["s"]


def _world(n, seed, slip):
    rng = np.random.default_rng(seed)
    blocked = [
        (i, j) for i in range(n) for j in range(n) if (i, j) != (0, 0) and rng.random() < 0.2
    ]
    return grid_world(n, (0, 0), uniform_slip(0.25) if slip else no_slip(), obstacles=blocked)


def walk(mdp: LearningMDP, path):
    """The states (k, class code, M) and min_d M_d along a path of world nodes, by the step."""
    t = mdp.tables(CONFIG)
    m = np.empty(mdp.delta + 1, dtype=np.int64)
    c, low = P.start(t, m)
    states = [(0, int(c), m.copy())]
    lows = [int(low)]
    for k in range(1, len(path)):
        c, low = P.step(t, c, m, k, int(path[k]))
        states.append((k, int(c), m.copy()))
        lows.append(int(low))
        if mdp.objective.outer == "G":  # under G every started M_d holds the minimum
            assert set(m.tolist()) <= {low, int(t.ip[L.RADIX]) - 1}
    return states, lows


def _values(mdp: LearningMDP, mids):
    """Mids as phi's values: 0 is -inf (unstarted under F), V + 1 is +inf (unstarted under G)."""
    return np.concatenate([[-np.inf], mdp.windows.values, [np.inf]])[mids].tolist()


def _check_dp(mdp, path, states, lows):
    t = mdp.tables(CONFIG)
    m, out, found = D._buffers(t)
    for k in range(1, len(path)):
        _, c, mk = states[k - 1]
        state = np.array([c, P.m_code(t, mk)], dtype=np.int64)
        n, node = D._expand(t, state, k - 1, m, out, found)
        assert node == path[k - 1]
        rows = {tuple(int(x) for x in found[s, 2:5]) for s in range(n)}
        _, c2, m2 = states[k]
        assert (c2, P.m_code(t, m2), lows[k]) in rows


def _check_learner(mdp, seed):
    """One episode of the learner: its table's states, in the order first seen, are the
    walk's (every state of an episode is new, as k grows), and its return is the objective."""
    table = QTable.empty(mdp.world.n_actions)
    paths = np.zeros((1, mdp.steps(CONFIG) + 1), dtype=np.int64)
    returns = np.zeros(1)
    schedule = np.array([CONFIG.alpha0, CONFIG.epsilon])
    t = mdp.tables(CONFIG)
    rng = np.random.default_rng(seed)
    lists = RowLists.none().arrays()
    Q.train_episodes(t, *table.arrays(), *lists, schedule, returns, paths, 0, 0, 1, rng)
    path = paths[0]
    states, lows = walk(mdp, path)
    keys = [((k << int(t.ip[L.SHIFT_K])) | c, P.m_code(t, m)) for k, c, m in states]
    assert [tuple(r) for r in table.keys[: table.n].tolist()] == keys
    assert returns[0] == (mdp.terminal_by_mid[lows[-1]] if mdp.last > 0 else 0.0)
    return path, states, lows


def _check_tracker(mdp, f, problem, path, states, lows):
    tracker = ProductTracker(compile_exact(f, problem[0], mdp.delta))
    labels = mdp.world.labels
    for k, node in enumerate(path):
        tracker.push({s: labels[node, j] for j, s in enumerate(mdp.world.signals)})
        assert tracker.m.tolist() == _values(mdp, states[k][2])
    assert tracker.value() == mdp.objective_by_mid[lows[-1]]


def _check_evaluation(mdp, seed):
    """Without slip the greedy policy's path is certain: its exact value is its objective."""
    config = replace(CONFIG, epsilon=0.0)
    table = train(mdp, replace(CONFIG, epsilon=0.3), seed=seed, curve=False).table
    path = rollouts(mdp, table, config, 1, seed)[0]
    _, lows = walk(mdp, path)
    assert exact_value(mdp, table, config) == mdp.objective_by_mid[lows[-1]]


@settings(max_examples=15, deadline=None)
@given(
    sst.fragment_formulas(max_horizon=3, max_leaves=3),
    st.integers(2, 3),
    st.integers(0, 2**16),
    st.integers(0, 2),
    st.sampled_from(["1A", "2A"]),
)
def test_every_user_of_the_product_state_moves_it_alike(phi, n, seed, delta, problem):
    f = _spec(phi)
    if f.hrz > 9:  # keep the walk short
        return
    mdp = build_mdp(_world(n, seed, True), f, problem, delta, "product")
    path, states, lows = _check_learner(mdp, seed)
    _check_dp(mdp, path, states, lows)
    _check_tracker(mdp, f, problem, path, states, lows)
    _check_evaluation(build_mdp(_world(n, seed, False), f, problem, delta, "product"), seed)


def test_the_users_agree_where_g_merges_the_delays():
    # G[0,2) x > 0.5 with delta 1 on the chain x = 1 0 1 1 (T = 1): M_1 counts only the
    # window of sample 0 (x = 1) and M_0 those of samples 0 and 1, so the merge into the
    # running minimum over all delays changes M_1 at sample 1
    g = nx.MultiDiGraph()
    for i, x in enumerate([1.0, 0.0, 1.0, 1.0]):
        g.add_node(i, labels={"x": x})
    for i in range(3):
        g.add_edge(i, i + 1, action="go")
    world = world_from_graph(g, 0, ["go"], no_slip(["go"]))
    f = stlc.loads_spec("signal x in [0, 1]\nspec s := G[0,2) x > 0.5")["s"]
    for problem in ("1A", "2A"):
        mdp = build_mdp(world, f, problem, 1, "product")
        path, states, lows = _check_learner(mdp, 0)
        assert path.tolist() == [0, 1]
        _check_dp(mdp, path, states, lows)
        _check_tracker(mdp, f, problem, path, states, lows)
        _check_evaluation(mdp, 0)
