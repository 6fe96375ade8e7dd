"""The exact optimum by dynamic programming over the product state, layer by layer.

The product state after sample k is (the class of the last max(h - 1, 1) nodes in the minimal
machine of phi's windows, M_0..M_delta), coded as the learner's kernels code it
(stlc.learn.qtable_kernel, stlc.mdp.quotient), and moved by the one product step
(stlc.mdp.product_kernel). Only what is reachable from the start is built:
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
from stlc.mdp import product_kernel as P


@njit(cache=True)
def initial_state(t):
    """The first layer: (class code, M code) of s0 s0 ... s0, by the product state's start.

    Parameters
    ----------
    t : Tables (stlc.mdp.layout) of a product-state row.
    """
    m = np.empty(t.active.shape[1], dtype=np.int64)
    c = P.start(t, m)[0]
    out = np.empty((1, 2), dtype=np.int64)
    out[0, 0], out[0, 1] = c, P.m_code(t, m)
    return out


@njit(cache=True)
def _buffers(t):
    """The scratch arrays of `_expand`: M, the successor's M, and a row per successor."""
    n_delays = t.active.shape[1]
    m = np.empty(n_delays, dtype=np.int64)
    out = np.empty(n_delays, dtype=np.int64)
    return m, out, np.empty((t.succ.shape[1] * t.succ.shape[2], 6), dtype=np.int64)


@njit(cache=True)
def _expand(t, state, k, m, out, found):
    """Every successor of the product state `state` (class code, M code) of sample k, under
    every action, in order, by the one product step (stlc.mdp.product_kernel).

    Parameters
    ----------
    t : Tables.
    state : (2,) int64, (class code, M code).
    k : its sample.
    m, out : (D,) int64 scratch: its M and a successor's M.
    found : (A * K, 6) int64, filled: found[s] = (action, successor index, class code, M code,
        min_d M_d, settled: 1 when min_d M_d fixes the objective).

    Returns
    -------
    (the number of rows filled, the world node of `state`).
    """
    w = state[0]
    P.decode(t, state[1], m)
    node = w & ((1 << t.ip[L.BITS]) - 1)
    succ = t.succ
    n = 0
    for a in range(succ.shape[1]):
        for j in range(succ.shape[2]):
            nb = succ[node, a, j]
            if nb < 0:
                continue
            out[:] = m
            w2, low = P.step(t, w, out, k + 1, nb)
            found[n, 0], found[n, 1], found[n, 2] = a, j, w2
            found[n, 3], found[n, 4], found[n, 5] = P.m_code(t, out), low, P.settled(t, low)
            n += 1
    return n, node


@njit(cache=True)
def forward_layer(t, layer, k, max_states):
    """The distinct unsettled states reached from `layer` (sample k) at sample k + 1, under
    every action.

    Parameters
    ----------
    t : Tables.
    layer : (n, 2) int64, the layer's states (class code, M code).
    k : its sample.
    max_states : the most states the next layer may hold (the memory budget).

    Returns
    -------
    (codes, True), or (empty, False) beyond `max_states`.
    """
    m, out, found = _buffers(t)
    cap = 1024
    while cap < 4 * layer.shape[0]:
        cap *= 2
    slots = np.full(cap, -1, dtype=np.int64)
    keys = np.empty((cap // 2, 2), dtype=np.int64)
    count = np.zeros(1, dtype=np.int64)
    for i in range(layer.shape[0]):
        n, _ = _expand(t, layer[i], k, m, out, found)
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
def backward_layer(t, layer, k, following, values):
    """The optimal values of `layer` (sample k) from those of the next layer.

    Parameters
    ----------
    t : Tables; the objective is `objective_by_mid` at min_d M_d, the model `prob`.
    layer : (n, 2) int64, the layer's states; k : its sample.
    following : (n', 2) int64, the next layer's states; values : (n',) their optimal values.

    Returns
    -------
    (n,) float64, the optimal value of each state of `layer`.
    """
    m, out, found = _buffers(t)
    prob = t.prob
    cap = 16
    while cap < 2 * following.shape[0] + 2:
        cap *= 2
    slots = np.full(cap, -1, dtype=np.int64)
    rehash(slots, following, following.shape[0])
    q = np.empty(t.succ.shape[1])
    result = np.empty(layer.shape[0])
    for i in range(layer.shape[0]):
        n, node = _expand(t, layer[i], k, m, out, found)
        q[:] = 0.0
        for s in range(n):
            a, j = found[s, 0], found[s, 1]
            if found[s, 5]:
                q[a] += prob[node, a, j] * t.objective_by_mid[found[s, 4]]
            else:
                q[a] += prob[node, a, j] * values[find(slots, following, found[s, 2], found[s, 3])]
        best = -np.inf
        for a in range(q.shape[0]):
            if q[a] > best:
                best = q[a]
        result[i] = best
    return result


@njit(cache=True)
def terminal_values(t, layer):
    """The objective of each state of the last layer: (n,) float64.

    Parameters
    ----------
    t : Tables; layer : (n, 2) int64, the last layer's states.
    """
    m = np.empty(t.active.shape[1], dtype=np.int64)
    out = np.empty(layer.shape[0])
    for i in range(layer.shape[0]):
        P.decode(t, layer[i, 1], m)
        out[i] = t.objective_by_mid[np.min(m)]
    return out


drop_stale_caches(__name__)
