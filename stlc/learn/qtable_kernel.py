"""The compiled learner state, shared by training (stlc.learn.qlearning_kernel), evaluation
(stlc.learn.evaluate_kernel) and the exact optimum (stlc.learn.optimum_kernel): its row in a
hash table, its moves, and the choice of an action. Everything is compiled with numba
(`@njit(cache=True)`) over integer codes only:

- a world node is 0..N-1 and a window of W nodes packs them into b = bits(N - 1) bits each,
  oldest most significant, so the next window is ((w & mask) << b) | node: shifts and masks,
  no integer division in the inner loops;
- phi's value on every reachable window of h = hrz(phi) nodes is computed once by stlc's
  semantics (in numpy) and handed over as an id into phi's sorted distinct values, so that the
  min and max of values are the min and max of ids: the tau-reward is a table lookup at the
  smallest id of the last delta + 1 windows, and the product state's M_0..M_delta are ids;
- a learner state is a pair of int64 keys found in an open-addressing hash table whose rows are
  numbered in insertion order: a state gets a row the first time it is queried, as the authors'
  `quiryQ` adds a key to their dictionary, so the table holds only the states that were seen.

Every kernel reads one record of the row's tables, `Tables` (stlc.mdp.layout), its integer
and float scalars in `ip` and `fp`; the state's full description is (k, window w of W nodes, M
as "mids" = id + 1 with 0 for -inf and V + 1 for +inf).
"""

import numpy as np
from numba import njit

from stlc.kernel_cache import drop_stale_caches
from stlc.mdp import layout as L
from stlc.mdp import product_kernel as P

# ---------------------------------------------------------------- hash table of learner states


@njit(cache=True, inline="always")
def _slot(a, b, mask):
    x = np.uint64(a) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(b) * np.uint64(0xC2B2AE3D27D4EB4F)
    x ^= x >> np.uint64(31)
    x *= np.uint64(0xBF58476D1CE4E5B9)
    x ^= x >> np.uint64(29)
    return np.int64(x & np.uint64(mask))


@njit(cache=True, inline="always")
def find(slots, keys, a, b):
    """The row of key (a, b), or -1.

    Parameters
    ----------
    slots : (S,) int, S a power of 2: the open-addressing index, a row of `keys` or -1.
    keys : (capacity, 2) int64, the key (a, b) of each row.
    a, b : the key's two int64 halves.
    """
    mask = slots.shape[0] - 1
    i = _slot(a, b, mask)
    while True:
        r = slots[i]
        if r < 0:
            return -1
        if keys[r, 0] == a and keys[r, 1] == b:
            return r
        i = (i + 1) & mask


@njit(cache=True, inline="always")
def insert(slots, keys, count, a, b):
    """The row of key (a, b), appended as row count[0] if it is new (the caller keeps room).

    Parameters
    ----------
    slots, keys : as `find` takes them, updated in place.
    count : (1,) int64, the rows in use, incremented when the key is new.
    a, b : the key's two int64 halves.
    """
    mask = slots.shape[0] - 1
    i = _slot(a, b, mask)
    while True:
        r = slots[i]
        if r < 0:
            r = count[0]
            keys[r, 0] = a
            keys[r, 1] = b
            slots[i] = r
            count[0] = r + 1
            return r
        if keys[r, 0] == a and keys[r, 1] == b:
            return r
        i = (i + 1) & mask


@njit(cache=True)
def rehash(slots, keys, n):
    """Fill empty `slots` (all -1) with rows 0..n-1 of `keys`.

    Parameters
    ----------
    slots : (S,) int, S a power of 2 and more than n, all -1: filled in place.
    keys : (>= n, 2) int64; n : the rows to index.
    """
    mask = slots.shape[0] - 1
    for r in range(n):
        i = _slot(keys[r, 0], keys[r, 1], mask)
        while slots[i] >= 0:
            i = (i + 1) & mask
        slots[i] = r


# ---------------------------------------------------------------- the state: start, key, action


@njit(cache=True, inline="always")
def _masks(t):
    """Masks of the last W - 1 and h - 1 nodes of a window, and the node mask (t: Tables)."""
    bits = t.ip[L.BITS]
    keep_w = (1 << (bits * (t.ip[L.WINDOW] - 1))) - 1
    keep_h = (1 << (bits * (t.ip[L.HRZ] - 1))) - 1
    return keep_w, keep_h, (1 << bits) - 1


@njit(cache=True, inline="always")
def _initial(t, m, recent):
    """Fill M (by the product state's start, stlc.mdp.product_kernel) and the recent window
    ids for the padded start s0 s0 ... s0; returns its code (t: Tables)."""
    for d in range(recent.shape[0]):
        recent[d] = t.ip[L.START_MID]
    return P.start(t, m)[0]


@njit(cache=True, inline="always")
def _key(t, k, w, m):
    """The learner state's two int64 keys: (w, 0) for the tau state, ((k << SHIFT_K) | w, 0)
    with time, and ((k << SHIFT_K) | w, the code of M) for the product state."""
    kind = t.ip[L.KIND]
    if kind == L.TAU:
        return w, 0
    a = (k << t.ip[L.SHIFT_K]) | w
    if kind == L.TAU_TIME:
        return a, 0
    return a, P.m_code(t, m)


@njit(cache=True, inline="always")
def _choose(q, r, explore, ties_random, untried_first, rng):
    """The epsilon-greedy action at row r (r < 0: an unseen state, all zeros): if `explore`,
    uniformly among the actions whose Q is exactly 0 (`untried_first`) or among all; else
    greedy, ties broken uniformly at random (`ties_random`) or towards the first action.
    (One body, no nested calls: numba refcounts arrays passed into calls inside branches.)

    Parameters
    ----------
    q : (rows, A) float64, the Q table (or one row of acting values, r = 0).
    r : the state's row, or < 0 for an unseen state.
    explore : whether this step explores (the epsilon draw came out).
    ties_random, untried_first : 0/1, ip[TIES_RANDOM] and ip[EXPLORE_UNTRIED].
    rng : np.random.Generator, the draws.
    """
    n = q.shape[1]
    if r < 0:
        return int(rng.random() * n) if (explore or ties_random == 1) else 0
    pool = 0  # the actions to draw from: the untried ones, or the maximal ones
    best = q[r, 0]
    for a in range(n):
        v = q[r, a]
        if explore:
            if untried_first == 1 and v == 0.0:
                pool += 1
        elif v > best:
            best, pool = v, 1
        elif v == best:
            pool += 1
    if explore and pool == 0:
        return int(rng.random() * n)
    pick = int(rng.random() * pool) if (explore or (ties_random == 1 and pool > 1)) else 0
    for a in range(n):
        v = q[r, a]
        if (v == 0.0) if explore else (v == best):
            if pick == 0:
                return a
            pick -= 1
    return n - 1


drop_stale_caches(__name__)
