"""The exact optimum by dynamic programming over the product state, layer by layer.

The product state after sample k is (the class of the last max(h - 1, 1) nodes in the minimal
machine of phi's windows, M_0..M_delta), coded as the learner's kernels code it
(stlc.learn.qtable_kernel, stlc.mdp.quotient). Only what is reachable from the start is built:
a forward pass finds each layer's distinct states (a compact table of two int64 codes per
state, nothing else), and a backward pass computes the optimal values from the last layer down,
recomputing each successor and looking it up in the next layer's hash. A state whose objective
can no longer change (min_d M_d settled) is not expanded: its value is known. Memory is the
codes of all layers plus two layers of values; no (state, action, successor) table is stored.
"""

import numpy as np
from numba import njit

from stlc.kernel_cache import drop_stale_caches
from stlc.learn.qtable_kernel import find, insert, rehash
from stlc.mdp import layout as L


@njit(cache=True)
def _decode(code, m, radix):
    for d in range(m.shape[0] - 1, -1, -1):
        m[d] = code % radix
        code //= radix


@njit(cache=True)
def _successor(ip, moves, act, c, m, k, node, out):
    """The state after moving from class code c to `node` at sample k: returns (class code,
    M code, min_d M_d); M in `out`. `moves` is the window quotient's (trans, tmids, position)
    (stlc.mdp.quotient)."""
    trans, tmids, position = moves
    bits = ip[L.BITS]
    ci, j = c >> bits, position[c & ((1 << bits) - 1), node]
    mid = tmids[ci, j]
    radix = ip[L.RADIX]
    identity = radix - 1
    low = identity
    maximum = ip[L.MAXIMUM] == 1
    for d in range(out.shape[0]):
        v = m[d]
        if act[k, d] and ((mid > v) if maximum else (mid < v)):
            v = mid
        out[d] = v
        if v < low:
            low = v
    if not maximum:  # under G the minimum over all delays is what counts (see kernels)
        for d in range(out.shape[0]):
            if out[d] != identity:
                out[d] = low
    code = 0
    for d in range(out.shape[0]):
        code = code * radix + out[d]
    return trans[ci, j], code, low


@njit(cache=True)
def initial_state(ip, act):
    """The first layer: (class code, M code) of s0 s0 ... s0."""
    mid, radix = ip[L.START_MID], ip[L.RADIX]
    code = 0
    for d in range(act.shape[1]):
        v = mid if act[0, d] else (0 if ip[L.MAXIMUM] == 1 else radix - 1)
        code = code * radix + v
    out = np.empty((1, 2), dtype=np.int64)
    out[0, 0], out[0, 1] = ip[L.START_STATE], code
    return out


@njit(cache=True)
def _buffers(succ, act):
    """The scratch arrays of `_expand`: M, the successor's M, and a row per successor."""
    n_delays = act.shape[1]
    m = np.empty(n_delays, dtype=np.int64)
    out = np.empty(n_delays, dtype=np.int64)
    return m, out, np.empty((succ.shape[1] * succ.shape[2], 6), dtype=np.int64)


@njit(cache=True)
def _expand(ip, succ, moves, act, settle, state, k, m, out, found):
    """Every successor of the product state `state` (class code, M code) of sample k, under
    every action, in order: found[s] = (action, successor index, class code, M code,
    min_d M_d, settled: 1 when min_d M_d is at or beyond `settle`, its objective known).
    Returns the number of rows and the world node of `state`."""
    w = state[0]
    _decode(state[1], m, ip[L.RADIX])
    node = w & ((1 << ip[L.BITS]) - 1)
    maximum = ip[L.MAXIMUM] == 1
    n = 0
    for a in range(succ.shape[1]):
        for j in range(succ.shape[2]):
            nb = succ[node, a, j]
            if nb < 0:
                continue
            w2, code, low = _successor(ip, moves, act, w, m, k + 1, nb, out)
            found[n, 0], found[n, 1], found[n, 2], found[n, 3] = a, j, w2, code
            found[n, 4] = low
            found[n, 5] = (low >= settle) if maximum else (low <= settle)
            n += 1
    return n, node


@njit(cache=True)
def forward_layer(ip, succ, moves, act, settle, layer, k, max_states):
    """The distinct unsettled states reached from `layer` (sample k) at sample k + 1, under
    every action; (codes, True), or (empty, False) beyond `max_states`."""
    m, out, found = _buffers(succ, act)
    cap = 1024
    while cap < 4 * layer.shape[0]:
        cap *= 2
    slots = np.full(cap, -1, dtype=np.int64)
    keys = np.empty((cap // 2, 2), dtype=np.int64)
    count = np.zeros(1, dtype=np.int64)
    for i in range(layer.shape[0]):
        n, _ = _expand(ip, succ, moves, act, settle, layer[i], k, m, out, found)
        for s in range(n):
            if found[s, 5]:
                continue  # settled: its value is known, it is not expanded
            if count[0] + 1 >= keys.shape[0]:
                if 2 * keys.shape[0] > max_states:
                    return np.empty((0, 2), dtype=np.int64), False
                bigger = np.empty((2 * keys.shape[0], 2), dtype=np.int64)
                bigger[: count[0]] = keys[: count[0]]
                keys = bigger
                slots = np.full(2 * slots.shape[0], -1, dtype=np.int64)
                rehash(slots, keys, count[0])
            insert(slots, keys, count, found[s, 2], found[s, 3])
    return keys[: count[0]].copy(), True


@njit(cache=True)
def backward_layer(
    ip, succ, prob, moves, act, objective_by_mid, settle, layer, k, following, values
):
    """The optimal values of `layer` (sample k) from those of the next layer."""
    m, out, found = _buffers(succ, act)
    cap = 16
    while cap < 2 * following.shape[0] + 2:
        cap *= 2
    slots = np.full(cap, -1, dtype=np.int64)
    rehash(slots, following, following.shape[0])
    q = np.empty(succ.shape[1])
    result = np.empty(layer.shape[0])
    for i in range(layer.shape[0]):
        n, node = _expand(ip, succ, moves, act, settle, layer[i], k, m, out, found)
        q[:] = 0.0
        for s in range(n):
            a, j = found[s, 0], found[s, 1]
            if found[s, 5]:
                q[a] += prob[node, a, j] * objective_by_mid[found[s, 4]]
            else:
                q[a] += prob[node, a, j] * values[find(slots, following, found[s, 2], found[s, 3])]
        best = -np.inf
        for a in range(q.shape[0]):
            if q[a] > best:
                best = q[a]
        result[i] = best
    return result


@njit(cache=True)
def terminal_values(layer, objective_by_mid, radix, n_delays):
    """The objective of each state of the last layer."""
    m = np.empty(n_delays, dtype=np.int64)
    out = np.empty(layer.shape[0])
    for i in range(layer.shape[0]):
        _decode(layer[i, 1], m, radix)
        out[i] = objective_by_mid[np.min(m)]
    return out


drop_stale_caches(__name__)
