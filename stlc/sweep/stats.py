"""Aggregate statistics over runs with stratified-bootstrap confidence intervals.

The point estimates are the mean, the median and the interquartile mean (IQM: the mean of the
middle half of the sorted values, `scipy.stats.trim_mean(x, 0.25)`). A 95 % interval is the
2.5 and 97.5 percentiles of the statistic over bootstrap replicates; each replicate resamples
every stratum (a cell) with replacement to its own size, so that every cell keeps its weight,
as in Agarwal et al., "Deep RL at the edge of the statistical precipice" (2021). The replicates
come from a generator the caller seeds.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from stlc._arrays import Array

#: Bootstrap replicates per interval.
REPLICATES = 2000
#: Replicates drawn at once: at most this many values held per block.
BLOCK_VALUES = 4_000_000

Statistic = Callable[[Array], Array]  # (replicates, n) -> (replicates,)


def mean(x: Array) -> Array:
    out: Array = x.mean(axis=-1)
    return out


def median(x: Array) -> Array:
    out: Array = np.median(x, axis=-1)
    return out


def iqm(x: Array) -> Array:
    """The interquartile mean along the last axis: int(n / 4) values cut from each end."""
    n = x.shape[-1]
    cut = int(0.25 * n)
    out: Array = np.sort(x, axis=-1)[..., cut : n - cut].mean(axis=-1)
    return out


STATISTICS: dict[str, Statistic] = {"mean": mean, "median": median, "iqm": iqm}


@dataclass(frozen=True)
class Estimate:
    value: float
    low: float
    high: float

    def to_json(self) -> dict[str, float]:
        return {"value": self.value, "low": self.low, "high": self.high}


def estimate(
    strata: Sequence[Array],
    statistic: Statistic,
    rng: np.random.Generator,
    replicates: int = REPLICATES,
) -> Estimate:
    """The statistic of all values together and its 95 % stratified-bootstrap interval."""
    strata = [np.asarray(s, dtype=np.float64) for s in strata if len(s)]
    if not strata:
        raise ValueError("no values to estimate from")
    values = np.concatenate(strata)
    point = float(statistic(values[None, :])[0])
    per_block = max(1, BLOCK_VALUES // len(values))
    draws = []
    for start in range(0, replicates, per_block):
        reps = min(per_block, replicates - start)
        sample = np.concatenate(
            [s[rng.integers(0, len(s), size=(reps, len(s)))] for s in strata], axis=1
        )
        draws.append(statistic(sample))
    low, high = np.percentile(np.concatenate(draws), [2.5, 97.5])
    return Estimate(point, float(low), float(high))
