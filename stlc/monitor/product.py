"""The product state of one stream, tracked online: the Gymnasium wrapper's exact objective
sample by sample (stlc.compiler.exact defines the objective and its product state)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from stlc._arrays import Array
from stlc.compiler.exact import ExactObjective
from stlc.compiler.exact_kernel import fold, start
from stlc.errors import StlcError
from stlc.monitor.online import Monitor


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
