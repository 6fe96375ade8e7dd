"""The verdicts an online `Monitor` returns: consecutive samples' rho, sat, theta-, rho_delta.

This module owns their representation. One call's verdicts are always for consecutive samples
t0, t0 + 1, ..., so a `Verdicts` stores t0 and one block of numbers, and gives its columns as
read-only array views on access: a per-sample `push` then builds one small object.
Immutable: the public attributes are read-only properties over a read-only block.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array
from stlc.errors import StlcError

#: the columns of a block: rho, satisfied (1.0 or 0.0), theta-, rho_delta (NaN without delta)
COLUMNS = 4


class Verdict(NamedTuple):
    """One final verdict: the formula at sample t."""

    t: int
    robustness: float
    satisfied: bool
    theta_left: float
    delayed_robustness: float | None


class Verdicts:
    """The verdicts of consecutive samples: equal-length read-only arrays `t` (int64),
    `robustness`, `satisfied` (bool), `theta_left` and `delayed_robustness` (None without
    delta). Immutable; `len()` counts them; iterating gives `Verdict` rows."""

    __slots__ = ("_block", "_delayed", "_t0")

    def __init__(self, t0: int, block: Array, delayed: bool) -> None:
        block.setflags(write=False)  # so are its views (and cheaper than flags.writeable)
        self._t0 = t0
        self._block = block
        self._delayed = delayed

    @classmethod
    def empty(cls, t0: int = 0, delayed: bool = False) -> Verdicts:
        return cls(t0, np.empty((0, COLUMNS)), delayed)

    @classmethod
    def concat(cls, parts: Iterable[Verdicts]) -> Verdicts:
        """The verdicts of consecutive calls as one (they must follow each other in t)."""
        every = list(parts)
        items = [v for v in every if len(v)]  # an empty part carries no verdict
        if not items:
            return every[0] if every else cls.empty()
        for before, after in itertools.pairwise(items):
            if after._t0 != before._t0 + len(before) or after._delayed != before._delayed:
                raise StlcError(
                    f"cannot concatenate verdicts for t = {before._t0}..{before._t0 + len(before)}"
                    f" with verdicts from t = {after._t0}: they do not follow each other"
                )
        block = np.concatenate([v._block for v in items])
        return cls(items[0]._t0, block, items[0]._delayed)

    @property
    def t(self) -> NDArray[np.int64]:
        """The sample index of each verdict."""
        return np.arange(self._t0, self._t0 + len(self._block), dtype=np.int64)

    @property
    def robustness(self) -> Array:
        """rho at t."""
        return self._block[:, 0]

    @property
    def satisfied(self) -> NDArray[np.bool_]:
        """Boolean satisfaction at t (the qualitative semantics, not rho > 0)."""
        return self._block[:, 1] > 0

    @property
    def theta_left(self) -> Array:
        """theta- at t (Definition 2; +-inf where the run of chi reaches the start)."""
        return self._block[:, 2]

    @property
    def delayed_robustness(self) -> Array | None:
        """rho_delta at t (the worst rho under delays 0..delta), or None without delta."""
        return self._block[:, 3] if self._delayed else None

    def __len__(self) -> int:
        return len(self._block)

    def __iter__(self) -> Iterator[Verdict]:
        for k, (rho, sat, theta, delayed) in enumerate(self._block.tolist()):
            d = delayed if self._delayed else None
            yield Verdict(self._t0 + k, rho, sat > 0, theta, d)

    def __repr__(self) -> str:
        if not len(self):
            return "Verdicts(none)"
        return f"Verdicts(t={self._t0}..{self._t0 + len(self) - 1})"
