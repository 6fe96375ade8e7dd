"""The layered machine's construction and minimisation, compiled (stlc.mdp.staged drives them).

The machine layered by sample is a graph of (sample, machine state, node) triples, layer by
layer. Per layer these kernels find the distinct (machine state, letter) steps its moves need
(the machine kernel, stlc.mdp.machine_kernel, runs once per step), then the next layer's
distinct triples and, per move, the index of the triple it reaches; the minimisation runs one
layer at a time from the last (the machine is acyclic, so one backward pass of Moore's
refinement is its fixed point): two triples of a layer are one class when they have the same
node, the same outputs and successors in the same classes. Everything is hashed in the order
met, in int32 arrays of one row per triple and one cell per move: no sorting, no rows of
Python objects.
"""

import numpy as np
from numba import njit

from stlc.kernel_cache import drop_stale_caches


@njit(cache=True, inline="always")
def _mix(h):
    """murmur3's finaliser: a hash of an int64 whose low bits are spread."""
    h ^= h >> 33
    h *= -49064778989728563  # 0xff51afd7ed558ccd
    h ^= h >> 33
    h *= -4265267296055464877  # 0xc4ceb9fe1a85ec53
    return h ^ (h >> 33)


@njit(cache=True)
def _slots(n):
    """An empty open addressing index for up to n entries (a power of two, at least 2n)."""
    cap = 16
    while cap < 2 * n:
        cap *= 2
    return np.full(cap, -1, dtype=np.int64)


#: The largest code space indexed densely (an int32 per code) rather than hashed.
DENSE = 1 << 24


@njit(cache=True)
def _distinct(codes, index, space, keys):
    """The distinct codes >= 0 (all below `space`) of `codes` into keys; index[i] the position
    of codes[i] among them (-1 where codes[i] < 0). Returns how many. A code space of at most
    DENSE codes is indexed directly and listed ascending, a larger one hashed and listed in
    the order met."""
    n = codes.shape[0]
    count = 0
    if space <= DENSE:  # ascending: a layer's steps then read its states in order
        where = np.full(space, -1, dtype=np.int32)
        for i in range(n):
            if codes[i] >= 0:
                where[codes[i]] = 0
        for c in range(space):
            if where[c] == 0:
                where[c] = count
                keys[count] = c
                count += 1
        for i in range(n):
            index[i] = where[codes[i]] if codes[i] >= 0 else -1
        return count
    slots = _slots(n)
    mask = slots.shape[0] - 1
    for i in range(n):
        c = codes[i]
        if c < 0:
            index[i] = -1
            continue
        j = _mix(c) & mask
        while True:
            k = slots[j]
            if k < 0:
                slots[j] = count
                keys[count] = c
                index[i] = count
                count += 1
                break
            if keys[k] == c:
                index[i] = k
                break
            j = (j + 1) & mask
    return count


@njit(cache=True)
def layer_steps(z, states, node, table, succ_letter, n_letters, step_of):
    """The distinct (machine state, letter) steps of a layer's moves, as codes
    state * n_letters + letter in the order met; step_of[i, j] (int32) the step of triple i's
    move to the j-th successor of its node (-1 where there is none).

    Parameters
    ----------
    z, node : (L,) int64, the layer's triples' machine states (below `states`) and nodes.
    table : (N, D) int64, the successors of each node, -1 padded (stlc.mdp.quotient).
    succ_letter : (N, D) int64, their letters, -1 padded.
    n_letters : the letters; step_of : (L, D) int32, filled.
    """
    size, width = z.shape[0], table.shape[1]
    codes = np.empty(size * width, dtype=np.int64)
    for i in range(size):
        u = node[i]
        for j in range(width):
            v = table[u, j]
            codes[i * width + j] = z[i] * n_letters + succ_letter[u, j] if v >= 0 else -1
    index = np.empty(size * width, dtype=np.int64)
    keys = np.empty(size * width, dtype=np.int64)
    count = _distinct(codes, index, states * n_letters, keys)
    for i in range(size):
        for j in range(width):
            step_of[i, j] = index[i * width + j]
    return keys[:count].copy()


@njit(cache=True)
def layer_moves(node, step_of, step_next, states, table, n_nodes, succ):
    """The next layer's distinct triples, as codes machine state * n_nodes + node in the order
    met; succ[i, j] (int32) the index among them of the triple triple i's j-th move reaches
    (-1 where there is none).

    Parameters
    ----------
    node : (L,) int64, the layer's nodes; step_of : (L, D) int32, as `layer_steps` fills it.
    step_next : (K,) int64, the machine state after each step (below `states`); table :
    (N, D) int64.
    n_nodes : N; succ : (L, D) int32, filled.
    """
    size, width = step_of.shape[0], step_of.shape[1]
    codes = np.empty(size * width, dtype=np.int64)
    for i in range(size):
        for j in range(width):
            s = step_of[i, j]
            codes[i * width + j] = step_next[s] * n_nodes + table[node[i], j] if s >= 0 else -1
    index = np.empty(size * width, dtype=np.int64)
    keys = np.empty(size * width, dtype=np.int64)
    count = _distinct(codes, index, states * n_nodes, keys)
    for i in range(size):
        for j in range(width):
            succ[i, j] = index[i * width + j]
    return keys[:count].copy()


@njit(cache=True, inline="always")
def _mid(step_of, step_mid, i, j):
    s = step_of[i, j]
    return step_mid[s] if s >= 0 else -1


@njit(cache=True, inline="always")
def _after(succ, following, i, j):
    s = succ[i, j]
    return following[s] if s >= 0 else -1


@njit(cache=True)
def layer_classes(node, step_of, step_mid, succ, following, classes):
    """Moore's refinement of one layer, given the next layer's classes: classes[i] (int32, 0..C-1
    in the order met) of triple i, the class of every triple with the same node, the same
    outputs and its successors in the same classes. Returns a representative triple per class.

    Parameters
    ----------
    node : (L,) int64; step_of : (L, D) int32, each move's step; step_mid : (K,) int64, each
    step's output as a mid (stlc.mdp.layout); succ : (L, D) int32, each move's triple in the
    next layer; following : (L',) int32, the next layer's classes; classes : (L,) int32, filled.
    """
    size, width = step_of.shape[0], step_of.shape[1]
    slots = _slots(size)
    mask = slots.shape[0] - 1
    reps = np.empty(size, dtype=np.int64)
    count = 0
    for i in range(size):
        h = node[i]
        for j in range(width):
            h = h * 1000003 + _mid(step_of, step_mid, i, j)
            h = h * 1000003 + _after(succ, following, i, j)
        p = _mix(h) & mask
        while True:
            k = slots[p]
            if k < 0:
                slots[p] = count
                reps[count] = i
                classes[i] = count
                count += 1
                break
            r = reps[k]
            same = node[r] == node[i]
            for j in range(width):
                if not same:
                    break
                same = _mid(step_of, step_mid, r, j) == _mid(step_of, step_mid, i, j) and (
                    _after(succ, following, r, j) == _after(succ, following, i, j)
                )
            if same:
                classes[i] = k
                break
            p = (p + 1) & mask
    return reps[:count].copy()


@njit(cache=True)
def class_rows(reps, node, step_of, step_mid, succ, following, base, table, bits, trans, mids):
    """The quotient's rows of one layer's classes: trans[c, j] the class code
    ((class << bits) | node) after the j-th successor of the class's node, mids[c, j] the output
    of that move, from each class's representative; `base` the next layer's first class."""
    width = step_of.shape[1]
    for c in range(reps.shape[0]):
        i = reps[c]
        for j in range(width):
            after = _after(succ, following, i, j)
            if after < 0:
                trans[c, j] = -1
            else:
                trans[c, j] = ((base + after) << bits) | table[node[i], j]
            mids[c, j] = _mid(step_of, step_mid, i, j)


drop_stale_caches(__name__)
