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

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array
from stlc.compiler.exact_kernel import fold, start
from stlc.compiler.reward import SpecLike, compiled_from
from stlc.errors import StlcError
from stlc.monitor.online import Monitor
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


class ProductTracker:
    """The product state of one stream, sample by sample: the step k and M_0..M_delta. The
    value of the exact objective is known once the last sample (k = T) has arrived.

    It runs on the online monitor (stlc.Monitor) of phi: the stream is fed behind h - 1
    copies of its first sample (the hold padding before the start), so the monitor's verdict at
    time e is phi's value on the window ending at sample e, final as soon as that sample has
    arrived; M takes it in by the exact objective's compiled fold (stlc.compiler.exact_kernel),
    the same code that moves the learners' product state, on phi's float values."""

    def __init__(self, objective: ExactObjective) -> None:
        self.objective = objective
        self._monitor = Monitor(objective.inner)
        self._counts = objective.counts()
        self.k = -1
        self.m: Array | None = None  # (delta + 1,) M_d: -inf (F) or +inf (G) before it starts
        self._low = np.inf  # min_d M_d

    def push(self, sample: Mapping[str, Any] | Array) -> None:
        """Add the next sample: a mapping signal -> value, or the values in signal order."""
        obj = self.objective
        if self.k >= obj.last:
            raise StlcError(f"the formula reads {obj.last + 1} samples; this is one more")
        row = _as_sample(sample, obj.signals)
        if self.k < 0:
            for _ in range(obj.hrz_inner - 1):
                self._monitor.push(row)
        verdicts = self._monitor.push(row)
        self.k += 1
        v = verdicts.robustness if obj.problem == "2" else np.where(verdicts.satisfied, 1.0, -1.0)
        value, maximum = float(v[-1]), obj.outer == "F"
        if self.m is None:
            self.m = np.empty(obj.delta + 1)
            self._low = start(self.m, value, self._counts, maximum, -np.inf, np.inf)
        else:
            self.m = self.m.copy()  # M is read by observations: a new array each sample
            self._low = fold(self.m, value, self._counts, self.k, maximum, np.inf)

    def value(self) -> float:
        """The objective of the stream; needs all T + 1 samples."""
        if self.m is None or self.k < self.objective.last:
            raise StlcError(
                f"the objective is known after {self.objective.last + 1} samples; got {self.k + 1}"
            )
        low = float(self._low)
        return low if self.objective.problem == "2" else float(low > 0)


def _as_sample(sample: Mapping[str, Any] | Array, signals: tuple[str, ...]) -> dict[str, Any]:
    if isinstance(sample, Mapping):
        return {s: sample[s] for s in signals if s in sample}
    x = np.asarray(sample, dtype=np.float64).reshape(-1)
    if x.shape[0] != len(signals):
        raise StlcError(f"a sample has {len(signals)} values ({', '.join(signals)}), got {x.size}")
    return dict(zip(signals, x.tolist(), strict=True))
