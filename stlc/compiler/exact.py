"""The exact objectives of Problems 1 and 2 over a product state (docs/paper-notes.md 6).

Let Phi = F[0,H) phi (or G), h = hrz(phi), T = H + h - 2 the index of the last sample. Under a
delay d the trace reads s_{t-d} (s_0 before the start), so phi at formula time t = 0..H-1 is
decided by the h samples ending at e = t - d + h - 1. One window ending at e therefore serves
every delay d with 0 <= e + d - h + 1 <= H - 1. The product state

    (k, the last h - 1 samples, M_0 .. M_delta)

with M_d the running max (F) or min (G) of phi's value over the windows completed so far for
delay d makes both objectives Markov; after the last sample (k = T)

    Problem 2:  rho_delta(Phi) = min_d M_d            (phi's value: rho)
    Problem 1:  [Phi holds under every delay 0..delta] = all_d M_d > 0   (phi's value: +-1)

which, for delta >= 1, is exactly [theta-(Phi) >= delta] of Definition 2. These are sparse
terminal rewards: 0 on every step but the last.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array
from stlc.compiler.reward import SpecLike, compiled_from
from stlc.errors import StlcError
from stlc.semantics.robustness import rho_signal, sat_signal
from stlc.syntax import ast as A

EXACT_PROBLEMS = ("1", "2")


@dataclass(frozen=True)
class ExactObjective:
    """Problem 1 or 2 of the paper, exactly, as a terminal reward over the product state: one
    frozen value, as a step reward's header is (stlc.compiler.header)."""

    problem: str  # "1" or "2"
    name: str  # the formula's name in its spec
    formula: str  # Phi as written
    inner: A.Formula  # phi, its predicates inlined (Phi itself outside the fragment)
    outer: str  # "F" or "G"
    H: int
    hrz_inner: int  # hrz(phi)
    delta: int
    signals: tuple[str, ...]  # the columns phi reads, in order

    @property
    def last(self) -> int:
        """T = H + hrz(phi) - 2: the index of the last sample."""
        return self.H + self.hrz_inner - 2

    @property
    def identity(self) -> float:
        return -np.inf if self.outer == "F" else np.inf

    def window_values(self, windows: Array) -> Array:
        """phi's value on windows of exactly h samples, shape (n, h, len(signals)) -> (n,)."""
        cols = {name: windows[:, :, j] for j, name in enumerate(self.signals)}
        if self.problem == "2":
            return rho_signal(self.inner, cols, windows.shape[:2])[:, 0]
        return np.where(sat_signal(self.inner, cols, windows.shape[:2])[:, 0], 1.0, -1.0)

    def active(self, e: int) -> NDArray[np.bool_]:
        """Which delays d the window ending at sample e belongs to."""
        t = e + np.arange(self.delta + 1) - self.hrz_inner + 1
        return (t >= 0) & (t <= self.H - 1)

    def counts(self) -> NDArray[np.bool_]:
        """(T + 1, delta + 1): whether the window ending at sample e counts for delay d; the
        windows ending at e <= 0 read only s_0, and count at e = 0."""
        table = np.zeros((self.last + 1, self.delta + 1), dtype=bool)
        table[0] = np.arange(self.delta + 1) >= self.hrz_inner - 1
        for e in range(1, self.last + 1):
            table[e] = self.active(e)
        return table


def compile_exact(
    spec: SpecLike, problem: str, delta: int, name: str | None = None
) -> ExactObjective:
    """The exact objective of Problem 1 (Pr[theta- >= delta]) or 2 (E[rho_delta])."""
    if problem not in EXACT_PROBLEMS:
        raise StlcError(f"the exact problem must be 1 or 2, got {problem!r}")
    return ExactObjective(problem=problem, **compiled_from(spec, delta, name, exact=True)[2])
