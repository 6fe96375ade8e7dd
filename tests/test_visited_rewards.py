"""After training, a tau reward that was one value on every state the learner visited is warned:
no action was better than another by its reward. phi itself varies on these worlds (its own
one-value warning stays silent), only the reward does not."""

import re
import warnings
from dataclasses import replace

import numpy as np
import pytest

import stlc
from stlc.experiments.visited import visited_rewards, warn_constant_reward
from stlc.learn.protocols import PROTOCOLS
from stlc.learn.qlearning import train
from stlc.mdp import tables
from stlc.worlds.grid import grid_world
from stlc.worlds.slip import uniform_slip

#: An 8 x 8 grid: x = 7 is a window of the world, out of the reach of a 3-step episode from (0, 0).
FAR = "F[0,3) G[0,2) x > 6.5"
NEAR = "G[0,3) F[0,2) x < 6.5"


def _trained(spec: str, problem: str, state: str, protocol: str = "authors"):
    world = grid_world(8, (0, 0), uniform_slip(0.3))
    f = stlc.loads_spec(f"signal x in [0, 7], y in [0, 7]\nspec s := {spec}")["s"]
    with warnings.catch_warnings():
        warnings.simplefilter("error", stlc.StlcWarning)  # phi is not constant on the world
        mdp = tables.build_mdp(world, f, problem, 1, state, rewards=PROTOCOLS[protocol].rewards)
    learning = replace(PROTOCOLS[protocol], episodes=200)
    if state != "tau":
        learning = replace(learning, episode_length="horizon")
    return mdp, learning, train(mdp, learning, seed=0, progress=False)


@pytest.mark.parametrize("state", ["tau", "tau+time"])
@pytest.mark.parametrize("problem", ["1A", "2A"])
def test_a_reward_constant_on_the_visited_states_is_warned(state, problem):
    """phi takes several values on the world, but the learner never sees x > 6.5: -1 always."""
    mdp, learning, trained = _trained(FAR, problem, state)
    rewards = visited_rewards(mdp, trained.table)
    assert rewards.size == trained.table.n > 1 and np.unique(rewards).size == 1
    # every episode was paid that one reward at each of its steps
    assert np.array_equal(trained.returns, np.full(200, rewards[0] * mdp.steps(learning)))
    assert mdp.windows.values.size > 1
    with pytest.warns(
        stlc.StlcWarning, match=re.escape(f"the {state} reward was -1 on every one of the")
    ):
        warn_constant_reward(mdp, trained.table)


@pytest.mark.parametrize("protocol", ["authors", "normalized"])
def test_a_reward_that_varies_is_not_warned(protocol):
    mdp, learning, trained = _trained(NEAR, "2A", "tau", protocol)
    rewards = visited_rewards(mdp, trained.table)
    assert np.unique(rewards).size > 1
    steps = mdp.steps(learning)
    assert np.all(trained.returns >= steps * rewards.min() - 1e-9)
    assert np.all(trained.returns <= steps * rewards.max() + 1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("error", stlc.StlcWarning)
        warn_constant_reward(mdp, trained.table)


def test_the_product_state_has_no_step_reward_to_check():
    world = grid_world(8, (0, 0), uniform_slip(0.3))
    f = stlc.loads_spec(f"signal x in [0, 7], y in [0, 7]\nspec s := {FAR}")["s"]
    mdp = tables.build_mdp(world, f, "1A", 1, "product")
    trained = train(mdp, replace(PROTOCOLS["long"], episodes=50), seed=0, progress=False)
    assert visited_rewards(mdp, trained.table).size == 0
