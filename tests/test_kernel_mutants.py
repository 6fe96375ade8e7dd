"""Tests that bite on the product learner's two easiest slips: the shaping term of the training
kernel, and the best case of the windows ahead behind the optimistic prior.

- Shaping is gamma * P(s') - P(s) (Ng, Harada & Russell 1999): along an episode its discounted
  sum telescopes to -P(s0). Written gamma * (P(s') - P(s)) it no longer does, and the Q value of
  the start after one backward episode at learning rate 1 says so.
- The optimistic prior of a product state is the objective at the best case of phi's counted
  windows ahead (stlc.mdp.quotient.best_case, read by stlc.learn.qlearning_kernel). It must
  bound the optimum from above and, on a world without slip and with delta 0, equal it at the
  start: a window counted one sample early or late, or a bound looser than the best value in
  reach, breaks one or the other.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.learn import qlearning_kernel as Q
from stlc.learn.config import QLearningConfig
from stlc.learn.optimum import optimum_value
from stlc.learn.qlearning import train
from stlc.mdp import layout as L
from stlc.mdp import product_kernel as P
from stlc.mdp.tables import build_mdp
from stlc.worlds.grid import grid_world
from stlc.worlds.slip import no_slip, uniform_slip
from stlc.worlds.world import world_from_graph

pytestmark = pytest.mark.filterwarnings("ignore:.*nothing to learn")


def chain(xs):
    """A world of one action, 'go', along nodes labelled x = xs[0], xs[1], ...; the last node
    stays where it is."""
    g = nx.MultiDiGraph()
    for i, x in enumerate(xs):
        g.add_node(i, labels={"x": float(x)})
    for i in range(len(xs) - 1):
        g.add_edge(i, i + 1, action="go")
    return world_from_graph(g, 0, ["go"], no_slip(["go"]))


def test_the_shaping_of_an_episode_telescopes_to_minus_the_start_potential():
    world = chain([0, 1, 2, 3])
    f = stlc.loads_spec("signal x in [0, 3]\nspec s := F[0,4) x > 2.5")["s"]
    mdp = build_mdp(world, f, "2A", 1, "product")
    gamma = 0.5
    config = QLearningConfig(
        episodes=1,
        alpha0=1.0,
        alpha_decay=1.0,
        alpha_min=1.0,
        epsilon=0.0,
        gamma=gamma,
        backward=True,
        optimistic=False,
    )
    q = train(mdp, config, seed=0, curve=False).table.q
    # T = 3; the path 0 1 2 3 has rho_delta = min(0.5, -0.5) = -0.5 (delay 1 reads 0 0 1 2),
    # paid on the last of 3 steps; P(s0) = the mean of M_0 = M_1 = x_0 - 2.5 = -2.5
    trace = {"x": np.array([0.0, 1.0, 2.0, 3.0])}
    assert stlc.delayed_robustness(f, trace, 1) == -0.5
    assert q[0, 0] == pytest.approx(gamma**2 * -0.5 - (-2.5), abs=1e-12)


def _prior_at_start(mdp):
    t = mdp.tables(QLearningConfig())
    m = np.empty(mdp.delta + 1, dtype=np.int64)
    c, _ = P.start(t, m)
    return float(Q._prior(t, 0, c >> t.ip[L.BITS], m))


@pytest.mark.parametrize("problem", ["1A", "2A"])
def test_the_prior_counts_the_first_window_that_counts(problem):
    # F[0,2) G[0,2) x > 0.5, delta 0: the windows ending at samples 1 and 2 count; only the
    # first (x = 1 1) holds, so the best case at the start must include it
    world = chain([1, 1, 0])
    f = stlc.loads_spec("signal x in [0, 1]\nspec s := F[0,2) G[0,2) x > 0.5")["s"]
    mdp = build_mdp(world, f, problem, 0, "product")
    best = optimum_value(world, f, problem[0], 0)
    assert best == (0.5 if problem == "2A" else 1.0)
    assert _prior_at_start(mdp) == best


@pytest.mark.parametrize("problem", ["1A", "2A"])
@pytest.mark.parametrize(("outer", "xs"), [("F", [0, 0.2, 1]), ("G", [1, 0.2, 0.8])])
def test_the_prior_is_no_looser_than_the_best_window_in_reach(outer, xs, problem):
    # outer[0,2) x > 0.5, delta 0, T = 1: only x_0 and x_1 = 0.2 are in reach, so the best
    # case is rho -0.3 (fails), though the world holds a better window (x = 1, or 0.8) beyond
    world = chain(xs)
    f = stlc.loads_spec(f"signal x in [0, 1]\nspec s := {outer}[0,2) x > 0.5")["s"]
    mdp = build_mdp(world, f, problem, 0, "product")
    best = optimum_value(world, f, problem[0], 0)
    assert best == pytest.approx(-0.3 if problem == "2A" else 0.0, abs=1e-12)
    assert _prior_at_start(mdp) == best


def _spec(phi):
    return stlc.loads_spec(f"signal x in [-4, 4], y in [-4, 4]\nspec s := {stlc.to_text(phi)}")["s"]


@settings(max_examples=15, deadline=None)
@given(
    sst.fragment_formulas(max_horizon=3, max_leaves=3),
    st.integers(0, 2**16),
    st.integers(0, 2),
    st.sampled_from(["1A", "2A"]),
)
def test_the_prior_bounds_the_optimum_and_is_tight_without_slip(phi, seed, delta, problem):
    f = _spec(phi)
    if f.hrz > 9:
        return
    rng = np.random.default_rng(seed)
    blocked = [
        (i, j) for i in range(3) for j in range(3) if (i, j) != (0, 0) and rng.random() < 0.2
    ]
    for slip in (uniform_slip(0.25), no_slip()):
        world = grid_world(3, (0, 0), slip, obstacles=blocked)
        mdp = build_mdp(world, f, problem, delta, "product")
        best = optimum_value(world, f, problem[0], delta)
        lo, hi = mdp.terminal_by_mid[1], mdp.terminal_by_mid[-2]
        prior = _prior_at_start(mdp)
        assert prior >= np.clip(best, lo, hi) - 1e-12
        if delta == 0 and slip.name == "none":
            assert prior == np.clip(best, lo, hi)
