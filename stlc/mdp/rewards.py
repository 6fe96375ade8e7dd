"""The authors' step reward of the tau states: the per-task constants of their scripts'
getReward.m (docs/paper-notes.md), by phi's value. The learning protocols that use it are
stlc.learn.protocols."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def authors_reward(
    x: NDArray[np.float64], problem: str, outer: str, beta: float
) -> NDArray[np.float64]:
    """The step reward of the authors' getReward.m for x = rb in {-1, +1} (Problem 1) or
    x = rho_d (Problem 2). The scripts have one constant per task (reachability is F-outer,
    patrolling G-outer); other specs get the constants of their outer operator."""
    with np.errstate(over="ignore", invalid="ignore"):
        if problem == "1A" and outer == "F":
            return 100 / np.exp(beta) * np.exp(beta * x) - 1
        if problem == "1A":
            return -100 / np.exp(beta) * np.exp(-beta * x) + 10
        if outer == "F":
            return 100 / np.exp(beta / 2) * np.exp(beta * x) - 1
        return x - 0.40


#: The scripts' step rewards, per problem and outer operator, as text (for reports).
AUTHORS_REWARDS = {
    ("1A", "F"): "100 / e^beta * e^(beta * rb) - 1",
    ("1A", "G"): "-100 / e^beta * e^(-beta * rb) + 10",
    ("2A", "F"): "100 / e^(beta / 2) * e^(beta * rho_d) - 1",
    ("2A", "G"): "rho_d - 0.40",
}
