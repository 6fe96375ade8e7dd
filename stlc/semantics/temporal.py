"""Temporal robustness from the run lengths of chi, in linear time (Definition 2 of the paper).

theta-(phi, s, t) = chi(t) * max{d : chi is constant on [t - d, t]} and theta+ likewise on
[t, t + d], where chi(t') = +1 if s satisfies phi at t' else -1 and, per Remark 1, the signal holds
its first value before the trace and its last value after it. Before t' = 1 - hrz(phi) every
window reads only s_0, and from t' = n - 1 on only s_{n-1}, so chi is constant beyond both ends
of the range computed here: a run that reaches either end is unbounded and theta is +-inf.

`first_change` is the variant of the authors' code behind Table I (docs/paper-notes.md 3.5): the
first shift at which the verdict changes, with zero padding instead of hold padding. Where a
change occurs under the same padding it is Definition 2's value plus one.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array


def chi(sat: NDArray[np.bool_]) -> Array:
    """The characteristic function: +1 where satisfied, else -1."""
    return np.where(sat, 1.0, -1.0)


def run_back(c: Array) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """For each index i: i minus the start of its run of equal values, and whether the run
    reaches index 0 (time on the last axis)."""
    n = c.shape[-1]
    idx = np.arange(n)
    change = np.zeros(c.shape, dtype=bool)
    change[..., 1:] = c[..., 1:] != c[..., :-1]
    start = np.maximum.accumulate(np.where(change, idx, 0), axis=-1)
    return idx - start, start == 0


def run_forward(c: Array) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """For each index i: the end of its run minus i, and whether the run reaches the end."""
    back, unbounded = run_back(c[..., ::-1])
    return back[..., ::-1], unbounded[..., ::-1]


def theta_from_chi(c: Array, side: str, first_change: bool = False) -> Array:
    """Signed run lengths of chi; +-inf where the run reaches the end of the given range."""
    length, unbounded = run_back(c) if side == "left" else run_forward(c)
    value = length + (1 if first_change else 0)
    out: Array = np.where(unbounded, np.inf, value.astype(np.float64)) * c + 0.0  # no -0.0
    return out


def theta_before(theta: Array, sign: Array, count: int, unbounded: bool) -> Array:
    """An atom's theta+ extended `count` samples before the trace: chi (`sign`, at the first
    sample) is held there, so the run that starts j samples earlier is j longer (the farthest
    +-inf for an unbounded past)."""
    grow = np.arange(count, 0, -1, dtype=float)
    if unbounded:
        grow[0] = np.inf
    head = sign * (np.abs(theta[..., :1]) + grow)
    return np.concatenate([head, theta], axis=-1)
