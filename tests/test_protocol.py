"""The learning protocols pinned: the authors' scripts step for step, against a literal learner.

- the compiled learner equals tests/reference_learning.py (a dict keyed by tau-tuples, rewards
  from the semantics) on random tiny worlds and specs: same Q table, keys and returns;
- a Q table computed by hand after two episodes on a one-action world pins the update rule, the
  T + h episode, bootstrapping at the last step and the key count;
- the tie-breaking and exploration distributions; the reward constants of getReward.m.
"""

import math
from dataclasses import replace

import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.learn import qtable_kernel as K
from stlc.learn.protocols import MATLAB_EPS, PROTOCOLS
from stlc.learn.qlearning import train
from stlc.mdp.rewards import authors_reward
from stlc.mdp.tables import build_mdp
from stlc.syntax import ast as A
from stlc.worlds.slip import no_slip, uniform_slip
from stlc.worlds.world import world_from_graph
from tests.reference_learning import reference_train, rho_bounds, window_code

AUTHORS = PROTOCOLS["authors"]


def graph_world(labels, edges, actions, slip):
    g = nx.MultiDiGraph()
    for i, x in enumerate(labels):
        g.add_node(i, labels={"x": float(x)})
    for u, v, a in edges:
        g.add_edge(u, v, action=actions[a])
    return world_from_graph(g, 0, actions, slip)


@st.composite
def tiny_rows(draw):
    n = draw(st.integers(2, 4))
    n_actions = draw(st.integers(1, 3))
    actions = tuple(f"a{k}" for k in range(n_actions))
    labels = draw(st.lists(st.integers(-4, 4), min_size=n, max_size=n))
    pairs = st.tuples(st.integers(0, n - 1), st.integers(0, n - 1), st.integers(0, n_actions - 1))
    edges = draw(st.lists(pairs, max_size=6, unique_by=lambda e: (e[0], e[2])))
    slip = draw(st.sampled_from([0.0, 0.3]))
    world = graph_world(labels, edges, actions, uniform_slip(slip, actions))
    # the reward fragment: a past-time operator inside phi would read before the window
    inner = draw(sst.formulas(("x",), max_leaves=3, max_bound=2, constants=False, past=False))
    outer = draw(st.sampled_from([A.Eventually, A.Always]))
    phi = outer(A.Interval(0, draw(st.integers(1, 3))), inner)
    f = stlc.loads_spec(stlc.to_text(phi)).select()
    return world, f


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    tiny_rows(),
    st.sampled_from(["1A", "2A"]),
    st.integers(0, 2),
    st.sampled_from(["authors", "normalized", "long"]),
    st.integers(1, 12),
    st.integers(0, 2**32 - 1),
)
def test_the_compiled_learner_equals_the_literal_one(row, problem, delta, name, episodes, seed):
    world, f = row
    config = replace(PROTOCOLS[name], episodes=episodes)
    mdp = build_mdp(world, f, problem, delta, "tau", beta=2.0, rewards=config.rewards)
    result = train(mdp, config, seed=seed, progress=False)
    bounds = rho_bounds(world, f)
    q, returns = reference_train(world, f, problem, delta, 2.0, config, seed, bounds)
    n = result.table.n
    assert n == len(q)  # one key per state queried, s_tau and s_tau' alike
    codes = {window_code(w, world.n_nodes): row for w, row in q.items()}
    for key, row in zip(result.table.keys[:n].tolist(), result.table.q[:n], strict=True):
        assert key[1] == 0
        np.testing.assert_allclose(row, codes[key[0]], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(result.returns, returns, rtol=1e-9, atol=1e-12)


def test_a_q_table_computed_by_hand():
    """One action from node 0 to node 1, which keeps it at 1; F[0,2) (x > 0.5), delta = 1:
    tau = 2 and an episode is T + h = 2 + 1 = 3 actions: (0,0) -> (0,1) -> (1,1) -> (1,1).
    Entering (0,1) pays rb = -1 (x = 0 one step back), entering (1,1) pays rb = +1."""
    world = graph_world([0, 1], [(0, 1, 0)], ("go",), no_slip(("go",)))
    f = stlc.loads_spec("F[0,2) (x > 0.5)").select()
    mdp = build_mdp(world, f, "1A", 1, "tau", rewards="authors")
    result = train(mdp, replace(AUTHORS, episodes=2), seed=0, progress=False)
    assert mdp.steps(AUTHORS) == 3
    lose = 100 / math.exp(50) * math.exp(-50) - 1
    win = 100 / math.exp(50) * math.exp(50) - 1
    gamma = 0.9999
    q00 = q01 = q11 = 0.0
    alpha = 0.95
    for _ in range(2):
        alpha = max(0.999 * alpha, 1e-4)  # updated before each episode
        q00 += alpha * (lose + gamma * q01 - q00)
        q01 += alpha * (win + gamma * q11 - q01)
        q11 += alpha * (win + gamma * q11 - q11)  # the last step bootstraps too
    rows = zip(result.table.keys[:3].tolist(), result.table.q[:3], strict=True)
    table = {tuple(k): r[0] for k, r in rows}
    assert result.table.n == 3  # keys: (0,0), (0,1), (1,1)
    code = {w: (window_code(w, 2), 0) for w in ((0, 0), (0, 1), (1, 1))}
    assert table[code[(0, 0)]] == pytest.approx(q00, rel=1e-15)
    assert table[code[(0, 1)]] == pytest.approx(q01, rel=1e-15)
    assert table[code[(1, 1)]] == pytest.approx(q11, rel=1e-15)
    np.testing.assert_allclose(result.returns, [lose + 2 * win] * 2)


def test_the_authors_schedules():
    assert AUTHORS.epsilon == MATLAB_EPS == np.finfo(float).eps
    alpha_decay, eps_decay = AUTHORS.decays()
    eps = max(eps_decay * AUTHORS.epsilon, AUTHORS.epsilon_min)
    assert eps == 0.1 and AUTHORS.decay_before and AUTHORS.bootstrap_last
    assert (alpha_decay, AUTHORS.alpha0, AUTHORS.alpha_min) == (0.999, 0.95, 1e-4)
    assert AUTHORS.ties == "random" and AUTHORS.explore == "untried-first"
    assert AUTHORS.episode_length == "T+h" and AUTHORS.episodes == 10_000


@pytest.mark.parametrize(
    ("row", "expected"),
    [
        ([1.0, 3.0, 3.0, 0.0, 3.0], {1, 2, 4}),
        ([0.0, 0.0, 0.0], {0, 1, 2}),
        ([2.0, -1.0], {0}),
    ],
)
def test_greedy_ties_are_uniform(row, expected):
    rng = np.random.default_rng(7)
    draws = 30_000
    counts = np.bincount(
        [K._choose(np.array([row]), 0, False, 1, 0, rng) for _ in range(draws)], minlength=len(row)
    )
    assert set(np.flatnonzero(counts)) == expected
    share = 1 / len(expected)
    for a in expected:  # within 5 standard errors of a uniform choice
        assert abs(counts[a] / draws - share) <= 5 * math.sqrt(share * (1 - share) / draws)
    assert K._choose(np.array([row]), 0, False, 0, 0, rng) == min(expected)  # 'first' ties


@pytest.mark.parametrize(
    ("row", "expected"), [([0.0, 1.0, 0.0, -2.0], {0, 2}), ([1.0, 2.0, 3.0], {0, 1, 2})]
)
def test_exploration_prefers_untried_actions(row, expected):
    rng = np.random.default_rng(3)
    counts = np.bincount(
        [K._choose(np.array([row]), 0, True, 0, 1, rng) for _ in range(20_000)], minlength=len(row)
    )
    assert set(np.flatnonzero(counts)) == expected
    assert counts.max() / counts[list(expected)].min() < 1.1
    uniform = np.bincount([K._choose(np.array([row]), 0, True, 0, 0, rng) for _ in range(20_000)])
    assert len(uniform) == len(row) and uniform.min() > 0


def test_the_reward_constants_of_getreward():
    x = np.array([-1.0, 1.0])
    e = math.exp
    np.testing.assert_allclose(authors_reward(x, "1A", "F", 50), [100 * e(-100) - 1, 99])
    np.testing.assert_allclose(authors_reward(x, "1A", "G", 50), [-90, -100 * e(-100) + 10])
    rho = np.array([-0.5, 0.5, 1.5])
    np.testing.assert_allclose(
        authors_reward(rho, "2A", "F", 50), 100 / e(25) * np.exp(50 * rho) - 1
    )
    np.testing.assert_allclose(authors_reward(rho, "2A", "G", 50), rho - 0.40)


def test_the_case_study_rewards_are_the_scripts():
    patrol = stlc.load_spec("specs/patrol.stl").select()
    from stlc.worlds.grid import grid_world

    mdp = build_mdp(grid_world(4, (2, 2)), patrol, "1A", 1, "tau", rewards="authors")
    assert mdp.windows.values.tolist() == [-1.0, 1.0]
    assert mdp.reward_by_mid[1:3].tolist() == pytest.approx([-90.0, 10.0])
    assert mdp.steps(AUTHORS) == 15
    reach = stlc.load_spec("specs/reach.stl").select()
    mdp = build_mdp(grid_world(6, (1, 1)), reach, "2A", 2, "tau", rewards="authors")
    assert mdp.steps(AUTHORS) == 14
    assert max(mdp.windows.values) == 1.5
    assert mdp.reward_by_mid[-2] == pytest.approx(100 / math.exp(25) * math.exp(75) - 1)
