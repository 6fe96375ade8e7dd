"""The authors' flag state as an observation (`observe="flag"`): for phi a conjunction of
F[0,tau_i) P_i / G[0,tau_i) P_i (P_i state formulas), one counter per sub-formula and g,
updated from each new sample by the follow-up's rules (`stlc.learn.flag`, docs/cfer.md):

    G[0,tau) P:  f' = min(f + 1, tau) if P holds on the sample, else 0
    F[0,tau) P:  f' = tau if P holds, else max(f - 1, 0)
    g' = min(g + 1, delta) if every sub-formula holds on the new flags, else -1

The observation holds f_i / tau_i and (g + 1) / (delta + 1), each in [0, 1]. Flags start at 0
and g at -1 without reading the first sample (the follow-up's convention: exact when the start
satisfies no P_i).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array
from stlc.learn.flag import _holds_all, _update, split_inner
from stlc.semantics.api import satisfied_signal
from stlc.spec import SpecFormula


class FlagTracker:
    """The flags and g of one episode, one sample at a time."""

    def __init__(self, formula: SpecFormula, delta: int) -> None:
        _, _, subs = split_inner(formula)  # a FragmentError names the formula otherwise
        self.ops = tuple(op for op, _, _ in subs)
        self.taus = tuple(tau for _, tau, _ in subs)
        self.predicates = tuple(p for _, _, p in subs)
        self.signals = formula.signals
        self.delta = delta
        self.flags: NDArray[np.int64] = np.zeros(len(subs), dtype=np.int64)
        self.g = -1

    @property
    def size(self) -> int:
        """Entries of the observation: one per flag and g."""
        return len(self.taus) + 1

    def reset(self) -> None:
        self.flags = np.zeros(len(self.taus), dtype=np.int64)
        self.g = -1

    def push(self, x: Array) -> None:
        """The flags and g after the sample x (one value per signal)."""
        columns = {s: np.array([float(v)]) for s, v in zip(self.signals, x, strict=True)}
        for i, (op, tau, p) in enumerate(zip(self.ops, self.taus, self.predicates, strict=True)):
            holds = bool(satisfied_signal(p, columns)[0])
            self.flags[i : i + 1] = _update(op, self.flags[i : i + 1], tau, holds)
        every = bool(_holds_all(self.ops, self.taus, self.flags[None, :])[0])
        self.g = min(self.g + 1, self.delta) if every else -1

    def vector(self) -> Array:
        """f_i / tau_i and (g + 1) / (delta + 1)."""
        scaled = self.flags / np.array(self.taus, dtype=np.float64)
        return np.append(scaled, (self.g + 1) / (self.delta + 1))
