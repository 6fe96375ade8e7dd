"""The online engine's past-time operators: O, H and S, bounded and unbounded (`stlc.monitor.engine`
runs them, node after node, on each block of steps; its docstring gives the machine).

A past-time node has the lag of its operands: its value at t is final as soon as theirs are,
so a purely past formula is decided at the sample itself. Before step 0 every node holds its
value at step 0 (the monitor's padding holds the first sample, as the offline semantics do),
so a window that reaches before step 0 is cut at step 0:

- `O[a,b)` / `H[a,b)`: at t, the max / min of the child over [t - b + 1, t - a], both ends
  cut at 0 (before t = a, the child's value at 0): Lemire's monotonic deque over the child
  delayed by a, amortised O(1) per sample, at most b - a entries;
- `O` / `H` unbounded: a running max / min, one number;
- `l S[0,w) r`, the mirror image of the engine's until: blocks of w steps. Within the open
  block a forward recurrence keeps P(t), the since of the block's prefix, and the min Lf of
  l over it; when a block closes one backward pass gives, for each u in it, the since Q(u)
  of [u, block end]; the value at t is max(P(t), min(Q(t - w + 1), Lf(t))). Amortised O(1),
  2 w numbers. (`program` rewrites S[a,b) with a > 0 as H[0,a) l & O[a,a+1) (l S[0,b-a) r).)
- `l S r` unbounded: S(t) = max(r(t), min(l(t), S(t - 1))), one number.
"""

import numpy as np
from numba import njit

from stlc.kernel_cache import drop_stale_caches
from stlc.monitor.scalar import Floats, Ints, _deque, _tmax, _tmin

Ring = tuple[int, int]  # a node's values: (float offset of its ring buffer, capacity - 1)


@njit(cache=True, inline="always")
def _slot(ring: Ring, t: int) -> int:
    return ring[0] + (t & ring[1])


@njit(cache=True, inline="always")
def past_window(
    ints: Ints,
    floats: Floats,
    own: Ring,
    child: Ring,
    lo: int,
    hi: int,
    a: int,
    w: int,
    where: tuple[int, int, int],
    is_max: bool,
) -> None:
    """O[a,b) / H[a,b) (w = b - a) at the times lo .. hi - 1: the deque (`where`: its values, its
    head and count then times, capacity - 1) over the child's values at k = t - a (the module
    docstring); the float after the deque's values keeps the child's value at 0."""
    vals, hd, mask = where
    deque = (vals, hd + 2, mask)
    head, count = ints[hd], ints[hd + 1]
    for t in range(lo, hi):
        if t == 0:
            floats[vals + mask + 1] = floats[_slot(child, 0)]
        if t < a:
            value = floats[vals + mask + 1]
        else:
            k = t - a
            x = floats[_slot(child, k)]
            value, head, count = _deque(ints, floats, deque, head, count, x, k, k - w + 1, is_max)
        floats[_slot(own, t)] = value
    ints[hd], ints[hd + 1] = head, count


@njit(cache=True, inline="always")
def past_all(
    floats: Floats, own: Ring, left: Ring, right: Ring, lo: int, hi: int, keep: int, kind: int
) -> None:
    """O (kind 0), H (1) or S (2) unbounded at the times lo .. hi - 1: one running number at
    floats[keep] (initially -inf for O and S, +inf for H)."""
    value = floats[keep]
    for t in range(lo, hi):
        x = floats[_slot(left, t)]
        if kind == 0:
            value = _tmax(value, x)
        elif kind == 1:
            value = _tmin(value, x)
        else:
            value = _tmax(floats[_slot(right, t)], _tmin(x, value))
        floats[_slot(own, t)] = value
    floats[keep] = value


@njit(cache=True, inline="always")
def since(
    floats: Floats, own: Ring, left: Ring, right: Ring, lo: int, hi: int, w: int, cl: int
) -> None:
    """l S[0,w) r at the times lo .. hi - 1: blocks of w steps (the module docstring). State at cl:
    l and r of the open block (r's slots hold Q of the closed block until they are
    overwritten), then P and Lf."""
    cq = cl + w
    prefix, low = floats[cq + w], floats[cq + w + 1]
    for t in range(lo, hi):
        pos = t % w
        if pos == 0:
            prefix, low = -np.inf, np.inf
        lv, rv = floats[_slot(left, t)], floats[_slot(right, t)]
        prefix = _tmax(rv, _tmin(lv, prefix))
        low = _tmin(low, lv)
        value = prefix
        if t >= w and pos < w - 1:  # the window starts at pos + 1 of the closed block
            value = _tmax(prefix, _tmin(floats[cq + pos + 1], low))
        floats[cl + pos], floats[cq + pos] = lv, rv
        if pos == w - 1:  # the block closes: Q(u) for each u in it, backwards
            q, tail = -np.inf, np.inf
            for s in range(w - 1, -1, -1):
                q = _tmax(q, _tmin(floats[cq + s], tail))
                tail = _tmin(tail, floats[cl + s])
                floats[cq + s] = q
        floats[_slot(own, t)] = value
    floats[cq + w], floats[cq + w + 1] = prefix, low


drop_stale_caches(__name__)
