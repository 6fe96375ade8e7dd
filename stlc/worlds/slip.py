"""Slip models: the probability that intending action a executes action b.

`paper_slip` is the authors' model (docs/paper-notes.md 3.2): with probability
p = 1 - Phi(0.91) = 0.18141 (the code slips when a standard normal exceeds 0.91) the intended
action is replaced by one of three listed actions, drawn uniformly (a repeated entry counts
twice). `uniform_slip(p)` replaces it by a uniformly drawn action; `no_slip` never slips.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stlc.errors import ConfigError
from stlc.limits import check_memory

COMPASS = ("N", "NE", "E", "SE", "S", "SW", "W", "NW", "stay")
PAPER_SLIP_PROBABILITY = 0.5 * math.erfc(0.91 / math.sqrt(2.0))  # 1 - Phi(0.91)

PAPER_REPLACEMENTS: Mapping[str, tuple[str, str, str]] = {
    "N": ("stay", "NE", "NW"),
    "NE": ("N", "E", "stay"),
    "E": ("NE", "SE", "stay"),
    "SE": ("E", "S", "stay"),
    "S": ("SE", "SW", "stay"),
    "SW": ("SW", "W", "stay"),
    "W": ("W", "stay", "N"),
    "NW": ("stay", "stay", "N"),
    "stay": ("stay", "stay", "stay"),
}


@dataclass(frozen=True)
class SlipModel:
    """matrix[a, b] = Pr(execute b | intend a) over `actions`; rows sum to one."""

    name: str
    actions: tuple[str, ...]
    matrix: NDArray[np.float64]

    def __post_init__(self) -> None:
        m = self.matrix
        if m.shape != (len(self.actions), len(self.actions)):
            raise ConfigError(f"slip matrix must be {len(self.actions)} x {len(self.actions)}")
        if np.any(m < 0) or not np.allclose(m.sum(axis=1), 1.0):
            raise ConfigError(f"slip model '{self.name}': each row must be a distribution")


#: Bytes per entry of a dense slip matrix while it is built and checked (it and two temporaries).
MATRIX_BYTES = 3 * 8


def check_slip_size(n_actions: int) -> None:
    """Refuse a dense n_actions x n_actions slip matrix that would not fit, before it exists."""
    check_memory(
        f"a slip matrix of {n_actions} x {n_actions} actions",
        n_actions * n_actions * MATRIX_BYTES,
        "use fewer actions",
    )


def no_slip(actions: Sequence[str] = COMPASS) -> SlipModel:
    check_slip_size(len(actions))
    return SlipModel("none", tuple(actions), np.eye(len(actions)))


def uniform_slip(p: float, actions: Sequence[str] = COMPASS) -> SlipModel:
    """With probability p the action is replaced by one drawn uniformly from all actions."""
    if not 0 <= p <= 1:
        raise ConfigError(f"slip probability must be in [0, 1], got {p}")
    n = len(actions)
    check_slip_size(n)
    return SlipModel(f"uniform({p:g})", tuple(actions), (1 - p) * np.eye(n) + p / n)


def paper_slip(p: float = PAPER_SLIP_PROBABILITY) -> SlipModel:
    """The authors' slip table on the 9 compass actions (p defaults to 1 - Phi(0.91))."""
    if not 0 <= p <= 1:
        raise ConfigError(f"slip probability must be in [0, 1], got {p}")
    index = {a: i for i, a in enumerate(COMPASS)}
    m = (1 - p) * np.eye(len(COMPASS))
    for a, replacements in PAPER_REPLACEMENTS.items():
        for b in replacements:
            m[index[a], index[b]] += p / 3
    return SlipModel("paper", COMPASS, m)


SLIP_MODELS = ("paper", "uniform", "none")


def slip_from_config(kind: str, p: float | None, actions: Sequence[str]) -> SlipModel:
    if kind == "paper":
        if tuple(actions) != COMPASS:
            raise ConfigError("the paper's slip model needs the 9 compass actions")
        return paper_slip() if p is None else paper_slip(p)
    if kind == "uniform":
        if p is None:
            raise ConfigError("slip = 'uniform' needs slip_probability")
        return uniform_slip(p, actions)
    if kind == "none":
        return no_slip(actions)
    raise ConfigError(f"unknown slip model {kind!r} (expected paper, uniform or none)")
