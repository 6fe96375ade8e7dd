"""The compiled evaluation of a learned policy: sampled rollouts of the greedy policy, and its
exact expected objective under the known transition model (the drivers around them are in
stlc.learn.evaluate).

The learner state, its hash table and the choice of action are stlc.learn.qtable_kernel'; the
product state's step is stlc.mdp.product_kernel's; the tables are one `Tables` record
(stlc.mdp.layout).
"""

import numpy as np
from numba import njit

from stlc.compiler.exact_kernel import fold
from stlc.kernel_cache import drop_stale_caches
from stlc.learn.qtable_kernel import _choose, _initial, _key, _masks, _slot, find
from stlc.mdp import layout as L
from stlc.mdp import product_kernel as P
from stlc.worlds.world import sample_successor


@njit(cache=True, inline="always")
def _advance(t, w, k, node, m, recent, with_m, with_recent):
    """The state after the world moves to `node` at sample k (>= 1).

    Parameters
    ----------
    t : Tables (stlc.mdp.layout).
    w : the state's code: a window class (product state) or a window of W nodes (tau states).
    k : the sample `node` is.
    node : the world node moved to.
    m : (D,) int64 M_0..M_delta, updated in place (always for the product state; with
        `with_m` for the tau states, whose exact value needs it).
    recent : (D,) int64 the recent windows' mids, updated in place with `with_recent`.

    Returns
    -------
    (the new code, min_d M_d). The product state moves by the one product step
    (stlc.mdp.product_kernel); a tau window shifts and its newest h nodes are looked up.
    """
    if t.ip[L.KIND] == L.PRODUCT:
        return P.step(t, w, m, k, node)
    keep_w, keep_h, _ = _masks(t)
    bits = t.ip[L.BITS]
    code = ((w & keep_h) << bits) | node
    mid = (t.hid[code] if t.hcodes.shape[0] == 0 else t.hid[np.searchsorted(t.hcodes, code)]) + 1
    if with_recent:
        for d in range(recent.shape[0] - 1, 0, -1):
            recent[d] = recent[d - 1]
        recent[0] = mid
    low = 0
    if with_m:
        low = fold(m, mid, t.active, k, t.ip[L.MAXIMUM] == 1, t.ip[L.RADIX] - 1)
    return ((w & keep_w) << bits) | node, low


@njit(cache=True, inline="always")
def _rowmax(q, r):
    best = q[r, 0]
    for a in range(1, q.shape[1]):
        if q[r, a] > best:
            best = q[r, a]
    return best


@njit(cache=True, inline="always")
def _min(values):
    out = values[0]
    for i in range(1, values.shape[0]):
        if values[i] < out:
            out = values[i]
    return out


@njit(cache=True, inline="always")
def _acting_row(ip, q, visits, r, row):
    """row[0] = the Q values at row r that the evaluation policy is greedy on. After optimistic
    training (ip[OPTIMISTIC]) an action never tried at a state has only its prior, the upper
    bound, so the policy chooses among the tried actions where there are any (-inf for the
    others); otherwise the table's row itself. One row at a time: no copy of the table."""
    tried = False
    for a in range(q.shape[1]):
        row[0, a] = q[r, a]
        tried = tried or visits[r, a] > 0
    if ip[L.OPTIMISTIC] == 1 and tried:
        for a in range(q.shape[1]):
            if not visits[r, a] > 0:
                row[0, a] = -np.inf


@njit(cache=True, inline="always")
def _policy_row(t, slots, keys, q, visits, k, w, m, row, out):
    """The evaluation policy's action distribution at a state: greedy, with ties uniform
    (ip[TIES_RANDOM]) or broken towards the first action; an unseen state has all-zero Q."""
    ip = t.ip
    a_, b_ = _key(t, k, w, m)
    r = find(slots, keys, a_, b_)
    n_actions = out.shape[0]
    out[:] = 0.0
    if r < 0:
        if ip[L.TIES_RANDOM] == 1:
            out[:] = 1.0 / n_actions
        else:
            out[0] = 1.0
        return
    _acting_row(ip, q, visits, r, row)
    best = _rowmax(row, 0)
    count = 0
    for a in range(n_actions):
        if row[0, a] == best:
            count += 1
            if ip[L.TIES_RANDOM] == 0:
                out[a] = 1.0
                return
    for a in range(n_actions):
        if row[0, a] == best:
            out[a] = 1.0 / count


@njit(cache=True)
def rollouts(t, slots, keys, q, visits, paths, rng):
    """Rollouts of the greedy evaluation policy (ties per ip[TIES_RANDOM]).

    Parameters
    ----------
    t : Tables (stlc.mdp.layout).
    slots, keys, q, visits : the learned Q table (stlc.learn.qlearning.QTable), read only.
    paths : (n, STEPS + 1) int64, filled with the world nodes of rollout i in row i.
    rng : np.random.Generator, every draw.
    """
    ip = t.ip
    steps, last = ip[L.STEPS], ip[L.LAST]
    node_mask = (1 << ip[L.BITS]) - 1
    m = np.empty(t.active.shape[1], dtype=np.int64)
    recent = np.empty(t.active.shape[1], dtype=np.int64)
    row = np.empty((1, q.shape[1]))
    for i in range(paths.shape[0]):
        w = _initial(t, m, recent)
        paths[i, 0] = ip[L.START]
        k = 0
        for step in range(steps):
            a_, b_ = _key(t, k, w, m)
            r = find(slots, keys, a_, b_)
            if r >= 0:
                _acting_row(ip, q, visits, r, row)
            a = _choose(row, 0 if r >= 0 else -1, False, ip[L.TIES_RANDOM], 0, rng)
            node = sample_successor(t.succ, t.cum, w & node_mask, a, rng.random())
            k = min(k + 1, last)
            w = _advance(t, w, k, node, m, recent, False, False)[0]
            paths[i, step + 1] = node


@njit(cache=True)
def exact_value(t, slots, keys, q, visits, max_states):
    """The exact expected objective of the evaluation policy: the distribution over
    (window, M) is propagated layer by layer with the known transition model, no sampling.

    Parameters
    ----------
    t : Tables (stlc.mdp.layout); the objective is `objective_by_mid` at min_d M_d.
    slots, keys, q, visits : the learned Q table, read only.
    max_states : the most candidate states a layer may hold (the memory budget).

    Returns
    -------
    (value, True), or (0, False) when a layer would hold more than `max_states` candidates.

    M_d only grow (F) or shrink (G), so once min_d M_d is at or beyond ip[SETTLE] the objective
    can no longer change: such a state's probability is booked and the state dropped.
    """
    ip, succ, prob = t.ip, t.succ, t.prob
    n, last = succ.shape[0], ip[L.LAST]
    node_mask = (1 << ip[L.BITS]) - 1
    n_delays = t.active.shape[1]
    n_actions, n_succ = succ.shape[1], succ.shape[2]
    degree = np.zeros(n, dtype=np.int64)  # distinct successors of each node, any action
    mark = np.full(n, -1, dtype=np.int64)
    for node in range(n):
        for a in range(n_actions):
            for j in range(n_succ):
                nb = succ[node, a, j]
                if nb >= 0 and mark[nb] != node:
                    mark[nb] = node
                    degree[node] += 1
    m = np.empty(n_delays, dtype=np.int64)
    recent = np.empty(n_delays, dtype=np.int64)
    cur_w = np.empty(1, dtype=np.int64)
    cur_m = np.empty((1, n_delays), dtype=np.int64)
    cur_p = np.ones(1)
    cur_w[0] = _initial(t, m, recent)
    cur_m[0] = m
    pi = np.empty(n_actions)
    row = np.empty((1, n_actions))
    p_next = np.zeros(n)
    touched = np.empty(n, dtype=np.int64)
    total = 0.0
    for k in range(last):
        candidates = 0
        for i in range(cur_w.shape[0]):
            candidates += degree[cur_w[i] & node_mask]
        if candidates > max_states:
            return 0.0, False
        cap = 16
        while cap < 2 * candidates:
            cap *= 2
        slots_next = np.full(cap, -1, dtype=np.int64)
        mask = cap - 1
        keys_next = np.empty((candidates, 2), dtype=np.int64)
        count = 0
        nxt_m = np.empty((candidates, n_delays), dtype=np.int64)
        nxt_p = np.zeros(candidates)
        for i in range(cur_w.shape[0]):
            _policy_row(t, slots, keys, q, visits, k, cur_w[i], cur_m[i], row, pi)
            node = cur_w[i] & node_mask
            n_touched = 0
            for a in range(n_actions):
                if pi[a] == 0.0:
                    continue
                for j in range(n_succ):
                    nb = succ[node, a, j]
                    if nb >= 0:
                        if p_next[nb] == 0.0:
                            touched[n_touched] = nb
                            n_touched += 1
                        p_next[nb] += pi[a] * prob[node, a, j]
            for tt in range(n_touched):
                nb = touched[tt]
                weight = cur_p[i] * p_next[nb]
                p_next[nb] = 0.0
                for d in range(n_delays):
                    m[d] = cur_m[i, d]
                w, low = _advance(t, cur_w[i], k + 1, nb, m, recent, True, False)
                if P.settled(t, low):
                    total += weight * t.objective_by_mid[low]
                    continue
                code = P.m_code(t, m)
                h = _slot(w, code, mask)
                while True:
                    r = slots_next[h]
                    if r < 0:
                        r = count
                        keys_next[r, 0], keys_next[r, 1] = w, code
                        slots_next[h] = r
                        count += 1
                        for d in range(n_delays):
                            nxt_m[r, d] = m[d]
                        break
                    if keys_next[r, 0] == w and keys_next[r, 1] == code:
                        break
                    h = (h + 1) & mask
                nxt_p[r] += weight
        size = count
        cur_w = keys_next[:size, 0].copy()
        cur_m = nxt_m[:size].copy()
        cur_p = nxt_p[:size].copy()
    for i in range(cur_w.shape[0]):
        total += cur_p[i] * t.objective_by_mid[_min(cur_m[i])]
    return total, True


drop_stale_caches(__name__)
