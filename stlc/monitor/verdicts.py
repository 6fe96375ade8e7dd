"""The verdicts an online `Monitor` returns: consecutive samples' rho, sat, theta-, rho_delta.

This module owns their representation. One call's verdicts are always for consecutive samples
t0, t0 + 1, ..., so a `Verdicts` stores t0 and one block of numbers (rows of rho, satisfied,
theta-, rho_delta, then the values of the monitor's shown sub-formulas), and gives its columns
as read-only array views on access. A per-sample `push` hands out one row of a block shared
with later pushes, which only ever write rows after it, so building the object costs nothing
and it stays immutable: the public attributes are read-only properties over read-only views.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array
from stlc.errors import StlcError

#: the columns of a block before the shown sub-formulas: rho, satisfied (1.0 or 0.0), theta-,
#: rho_delta (NaN without delta)
COLUMNS = 4


_tuple = tuple.__new__


class Block:
    """A block of verdict rows (rho, satisfied, theta-, rho_delta, then the shown nodes), with
    what reads it fast: read-only views of its columns, its numbers as a flat memoryview, its
    width, and `kind` = (whether there is rho_delta, the names of the shown nodes)."""

    __slots__ = ("base", "cols", "delayed", "kind", "mv", "width")

    def __init__(self, base: Array, kind: tuple[bool, tuple[str, ...]]) -> None:
        self.base, self.kind, self.delayed, self.width = base, kind, kind[0], base.shape[1]
        # no generator: its frame and the block would make a reference cycle, garbage that
        # waits for the cycle collector
        self.cols = tuple([base[:, j] for j in range(self.width)])
        for c in self.cols:
            c.setflags(write=False)
        self.mv = base.reshape(-1).data  # reads Python floats fast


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
    delta), and `nodes` (name -> rho of that sub-formula, for a monitor with nodes).
    Immutable; `len()` counts them; iterating gives `Verdict` rows."""

    __slots__ = ("_blk", "_lo", "_n", "_t0")

    def __init__(self, t0: int, block: Array, delayed: bool, names: tuple[str, ...] = ()) -> None:
        block = np.ascontiguousarray(block, dtype=np.float64)
        block.setflags(write=False)  # so are its views (and cheaper than flags.writeable)
        self._t0, self._lo, self._n, self._blk = t0, 0, len(block), Block(block, (delayed, names))

    @classmethod
    def empty(cls, t0: int = 0, delayed: bool = False, names: tuple[str, ...] = ()) -> Verdicts:
        return cls(t0, np.empty((0, COLUMNS + len(names))), delayed, names)

    @classmethod
    def concat(cls, parts: Iterable[Verdicts]) -> Verdicts:
        """The verdicts of consecutive calls as one (they must follow each other in t)."""
        every = list(parts)
        items = [v for v in every if len(v)]  # an empty part carries no verdict
        if not items:
            return every[0] if every else cls.empty()
        for before, after in itertools.pairwise(items):
            if after._t0 != before._t0 + len(before) or after._blk.kind != before._blk.kind:
                raise StlcError(
                    f"cannot concatenate verdicts for t = {before._t0}..{before._t0 + len(before)}"
                    f" with verdicts from t = {after._t0}: they do not follow each other"
                )
        block = np.concatenate([v._rows() for v in items])
        return cls(items[0]._t0, block, *items[0]._blk.kind)

    def _rows(self) -> Array:
        rows = self._blk.base[self._lo : self._lo + self._n]
        rows.setflags(write=False)
        return rows

    def _column(self, j: int) -> Array:
        return self._blk.cols[j][self._lo : self._lo + self._n]  # a view of a read-only view

    def __reduce__(self) -> tuple[Any, ...]:
        return (Verdicts, (self._t0, self._rows().copy(), *self._blk.kind))

    @property
    def t(self) -> NDArray[np.int64]:
        """The sample index of each verdict."""
        return np.arange(self._t0, self._t0 + self._n, dtype=np.int64)

    @property
    def robustness(self) -> Array:
        """rho at t."""
        return self._column(0)

    @property
    def satisfied(self) -> NDArray[np.bool_]:
        """Boolean satisfaction at t (the qualitative semantics, not rho > 0)."""
        return self._column(1) > 0

    @property
    def theta_left(self) -> Array:
        """theta- at t (Definition 2; +-inf where the run of chi reaches the start)."""
        return self._column(2)

    @property
    def delayed_robustness(self) -> Array | None:
        """rho_delta at t (the worst rho under delays 0..delta), or None without delta."""
        return self._column(3) if self._blk.delayed else None

    @property
    def nodes(self) -> dict[str, Array]:
        """rho of each shown sub-formula at t, by name (empty for a monitor without nodes)."""
        return {name: self._column(COLUMNS + j) for j, name in enumerate(self._blk.kind[1])}

    def __len__(self) -> int:
        return self._n

    def __iter__(self) -> Iterator[Verdict]:
        delayed, make = self._blk.delayed, _tuple
        rows = self._blk.base[self._lo : self._lo + self._n, :COLUMNS].tolist()
        return iter(
            [
                make(Verdict, (k, rho, sat > 0, theta, d if delayed else None))
                for k, (rho, sat, theta, d) in enumerate(rows, self._t0)
            ]
        )

    def __repr__(self) -> str:
        if not self._n:
            return "Verdicts(none)"
        return f"Verdicts(t={self._t0}..{self._t0 + self._n - 1})"


class One(Verdicts):
    """The one verdict of a single push: row `_lo` of a block that the caller only ever writes
    after that row (built by `Monitor.push` with `_new(One)` and three attributes, `_t0`,
    `_lo` and `_blk`); `_lo` counts rows of the block."""

    __slots__ = ()
    _n = 1  # shadows the slot: every One holds one verdict

    def __len__(self) -> int:
        return 1

    def __iter__(self) -> Iterator[Verdict]:
        blk = self._blk
        mv, i = blk.mv, self._lo * blk.width
        d = mv[i + 3] if blk.delayed else None
        return iter((_tuple(Verdict, (self._t0, mv[i], mv[i + 1] > 0, mv[i + 2], d)),))
