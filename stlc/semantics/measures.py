"""Every measure `stlc monitor` reports: at one instant (`measures`) or at every sample
(`measure_signals`, behind `--all` and `--plot`). Computed here, rendered by stlc.report."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array
from stlc.semantics import api
from stlc.semantics.api import Names
from stlc.semantics.trace import TraceLike, as_trace
from stlc.spec import SpecFormula
from stlc.syntax import ast as A


@dataclass(frozen=True)
class Measures:
    """Every measure of one formula at one instant, as `stlc monitor` reports them."""

    name: str
    t: int
    satisfied: bool
    robustness: float
    theta_left: float
    theta_right: float
    delayed_robustness: float | None


def measures(f: SpecFormula, trace: TraceLike, t: int, delta: int | None) -> Measures:
    """Satisfaction (the Boolean semantics), rho, theta- and theta+ (Definition 2) and, with
    `delta`, rho_delta of `f` on `trace` at time t."""
    return Measures(
        name=f.name,
        t=t,
        satisfied=bool(api.satisfied(f, trace, t)),
        robustness=float(api.robustness(f, trace, t)),
        theta_left=float(api.temporal_robustness(f, trace, t)),
        theta_right=float(api.temporal_robustness(f, trace, t, side="right")),
        delayed_robustness=None
        if delta is None
        else float(api.delayed_robustness(f, trace, delta, t)),
    )


@dataclass(frozen=True)
class MeasureSignals:
    """Every measure of one formula at every sample t = 0..n-1 (equal-length 1-D arrays).

    Samples whose windows reach past the end of the trace (t + hrz > n) read the last sample
    held, as the online monitor's `finish()` does: these are the verdicts `--follow` prints.
    """

    name: str
    signals: tuple[str, ...]  # the signals the formula reads
    satisfied: NDArray[np.bool_]
    robustness: Array
    theta_left: Array
    theta_right: Array
    delayed_robustness: Array | None

    @property
    def t(self) -> NDArray[np.int64]:
        return np.arange(len(self.robustness), dtype=np.int64)

    def __len__(self) -> int:
        return len(self.robustness)


def measure_signals(
    f: SpecFormula, trace: TraceLike, delta: int | None, *, signals: Names = None
) -> MeasureSignals:
    """`measures` of `f` at every sample of a 1-D trace, each in one vectorised pass."""
    atoms, variables = A.names(f.expanded)
    needed = sorted(atoms | variables)
    cols = as_trace(trace, signals=signals, needed=needed)  # converted once
    return MeasureSignals(
        name=f.name,
        signals=tuple(needed),
        satisfied=api.satisfied_signal(f, cols),
        robustness=api.robustness_signal(f, cols),
        theta_left=api.temporal_robustness_signal(f, cols),
        theta_right=api.temporal_robustness_signal(f, cols, side="right"),
        delayed_robustness=None if delta is None else api.delayed_robustness_signal(f, cols, delta),
    )
