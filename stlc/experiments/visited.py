"""After training: was the tau reward constant on every state the learner saw?

A tau (or tau+time) state's step reward is a function of its window alone: the reward table at
the smallest of phi's values on the delta + 1 windows of hrz(phi) nodes inside it. When every
window the learner visited gives the same reward, no action was ever better than another by its
reward, and whatever the learner "learned" came from its tie-breaking and exploration: 1A and
2A runs, for example, are then identical to the last digit. That is reported as an
`StlcWarning`, once training is over (the visited states are the Q table's rows).
"""

from __future__ import annotations

import warnings

import numpy as np

from stlc._arrays import Array, IntArray
from stlc.errors import StlcWarning
from stlc.learn.qlearning import QTable
from stlc.mdp.tables import LearningMDP
from stlc.mdp.windows import node_bits


def visited_rewards(mdp: LearningMDP, table: QTable) -> Array:
    """The step reward of every state in `table` (tau and tau+time states; empty for the
    product state, whose reward is terminal)."""
    if mdp.quotient is not None or table.n == 0:
        return np.zeros(0)
    bits, h, width = node_bits(mdp.world.n_nodes), mdp.objective.hrz_inner, mdp.window
    windows: IntArray = table.keys[: table.n, 0] & np.int64((1 << (bits * width)) - 1)
    keep = np.int64((1 << (bits * h)) - 1)
    codes, ids = mdp.lookup
    lowest: IntArray | None = None
    for j in range(width - h + 1):  # the delta + 1 windows of h nodes, the oldest first
        code = (windows >> np.int64(bits * (width - h - j))) & keep
        if codes.shape[0]:
            at = np.minimum(np.searchsorted(codes, code), codes.shape[0] - 1)
            found = ids[at]
        else:
            found = ids[code]
        lowest = found if lowest is None else np.minimum(lowest, found)
    assert lowest is not None
    rewards: Array = mdp.reward_by_mid[lowest + 1]
    return rewards


def warn_constant_reward(mdp: LearningMDP, table: QTable, stacklevel: int = 3) -> None:
    """Warn when the tau reward took one value on every state the learner visited."""
    if mdp.windows.values.shape[0] == 1:
        return  # phi itself is constant on the world: the MDP's build warned already
    rewards = visited_rewards(mdp, table)
    if rewards.size < 2 or np.unique(rewards).size != 1:
        return
    message = (
        f"'{mdp.formula.name}': the {mdp.state} reward was {float(rewards[0]):g} on every one "
        f"of the {rewards.size} states the learner visited, so no action was better than "
        "another by its reward: the learned policy is only its tie-breaking and exploration"
    )
    hint = (
        "the states where it differs were never reached: train longer or explore more, or "
        "check that phi can change within reach of the start"
    )
    warnings.warn(StlcWarning(message, hint), stacklevel=stacklevel)
