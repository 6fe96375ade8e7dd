"""The compiled core of learning: Q-learning episodes, rollouts and exact policy values.

One implementation, compiled with numba (`@njit(cache=True)`), over integer codes only:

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

Integer parameters travel in one array `ip` (indices below), the state's full description is
(k, window w of W nodes, M as "mids" = id + 1 with 0 for -inf and V + 1 for +inf).
"""

import numpy as np
from numba import njit

from stlc.worlds.world import sample_successor

# learner state kinds
TAU, TAU_TIME, PRODUCT = 0, 1, 2

# indices into the integer parameter array `ip`
KIND, BITS, WINDOW, HRZ, DELTA, LAST, RADIX, START, MAXIMUM, STEPS = range(10)
EXPLORE_UNTRIED, TIES_RANDOM, BOOTSTRAP_LAST, DECAY_BEFORE, BACKWARD, OPTIMISTIC = range(10, 16)
SHIFT_K, START_STATE, START_MID = range(16, 19)
N_IP = 19

# indices into the float parameter array `fp`
GAMMA, ALPHA_DECAY, ALPHA_MIN, EPS_DECAY, EPS_MIN, ALPHA_POWER, UPPER = range(7)
N_FP = 7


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
    """The row of key (a, b), or -1."""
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
    """The row of key (a, b), appended as row count[0] if it is new (the caller keeps room)."""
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
    """Fill empty `slots` (all -1) with rows 0..n-1 of `keys`."""
    mask = slots.shape[0] - 1
    for r in range(n):
        i = _slot(keys[r, 0], keys[r, 1], mask)
        while slots[i] >= 0:
            i = (i + 1) & mask
        slots[i] = r


# ---------------------------------------------------------------- the full state and its moves


@njit(cache=True, inline="always")
def _masks(ip):
    """Masks of the last W - 1 and h - 1 nodes of a window, and the node mask."""
    bits = ip[BITS]
    keep_w = (1 << (bits * (ip[WINDOW] - 1))) - 1
    keep_h = (1 << (bits * (ip[HRZ] - 1))) - 1
    return keep_w, keep_h, (1 << bits) - 1


@njit(cache=True, inline="always")
def _mid(hcodes, hid, code):
    """phi's value on the window `code` of h nodes, as a mid (id + 1). With no codes given,
    `hid` is a dense table indexed by the code itself."""
    if hcodes.shape[0] == 0:
        return hid[code] + 1
    return hid[np.searchsorted(hcodes, code)] + 1


@njit(cache=True, inline="always")
def _initial(ip, act, m, recent):
    """Fill M and the recent window ids for the padded start s0 s0 ... s0; returns its code."""
    i0 = ip[START_MID]
    identity = 0 if ip[MAXIMUM] == 1 else ip[RADIX] - 1
    for d in range(m.shape[0]):
        m[d] = identity
        recent[d] = i0
        if act[0, d]:
            m[d] = i0
    return ip[START_STATE]


@njit(cache=True, inline="always")
def _advance(ip, lookup, act, w, k, node, m, recent, with_m, with_recent):
    """The state after the world moves to `node` at sample k (>= 1): returns the new code;
    M (`with_m`) and the recent window ids (`with_recent`) are updated in place. `lookup` is
    (hcodes, hid, trans, tmids, position): phi's ids by window code, and the window quotient
    (stlc.learn.quotient) that the product state moves through instead of windows.

    Under G the objective is min_d M_d, the minimum over every window that counts for some
    delay, so that running minimum is a sufficient statistic: every M_d that has started holds
    it (the canonical form merges states with the same future)."""
    hcodes, hid, trans, tmids, position = lookup
    bits = ip[BITS]
    if ip[KIND] == PRODUCT:
        ci, j = w >> bits, position[w & ((1 << bits) - 1), node]
        mid, w2 = tmids[ci, j], trans[ci, j]
    else:
        keep_w, keep_h, _ = _masks(ip)
        mid = _mid(hcodes, hid, ((w & keep_h) << bits) | node)
        w2 = ((w & keep_w) << bits) | node
    if with_recent:
        for d in range(recent.shape[0] - 1, 0, -1):
            recent[d] = recent[d - 1]
        recent[0] = mid
    if with_m:
        if ip[MAXIMUM] == 1:
            for d in range(m.shape[0]):
                if act[k, d] and mid > m[d]:
                    m[d] = mid
        else:
            identity = ip[RADIX] - 1
            low = identity
            for d in range(m.shape[0]):
                if act[k, d] and mid < m[d]:
                    m[d] = mid
                if m[d] < low:
                    low = m[d]
            for d in range(m.shape[0]):
                if m[d] != identity:
                    m[d] = low
    return w2


@njit(cache=True, inline="always")
def _rowmax(q, r):
    best = q[r, 0]
    for a in range(1, q.shape[1]):
        if q[r, a] > best:
            best = q[r, a]
    return best


@njit(cache=True, inline="always")
def _key(ip, k, w, m):
    kind = ip[KIND]
    if kind == TAU:
        return w, 0
    a = (k << ip[SHIFT_K]) | w
    if kind == TAU_TIME:
        return a, 0
    b = 0
    for d in range(m.shape[0]):
        b = b * ip[RADIX] + m[d]
    return a, b


@njit(cache=True, inline="always")
def _min(values):
    out = values[0]
    for i in range(1, values.shape[0]):
        if values[i] < out:
            out = values[i]
    return out


@njit(cache=True, inline="always")
def _potential(ip, potential, m, k):
    if ip[KIND] != PRODUCT or k == ip[LAST]:
        return 0.0
    total = 0.0
    for d in range(m.shape[0]):
        total += potential[m[d]]
    return total / m.shape[0]


@njit(cache=True, inline="always")
def _prior(ahead, k, ci, m, maximum, identity, terminal_by_mid):
    """The optimistic prior of a product state: the terminal reward at the best case of its
    objective, min_d max(M_d, best) under F, min(min_d M_d, best) under G (see
    stlc.learn.quotient.best_case)."""
    b = ahead[k, ci]
    bound = identity
    for d in range(m.shape[0]):
        v = (m[d] if m[d] > b else b) if maximum else min(m[d], b)
        if v < bound:
            bound = v
    return terminal_by_mid[bound]


@njit(cache=True, inline="always")
def _choose(q, r, explore, ties_random, untried_first, rng):
    """The epsilon-greedy action at row r (r < 0: an unseen state, all zeros): if `explore`,
    uniformly among the actions whose Q is exactly 0 (`untried_first`) or among all; else
    greedy, ties broken uniformly at random (`ties_random`) or towards the first action.
    (One body, no nested calls: numba refcounts arrays passed into calls inside branches.)"""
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


# ---------------------------------------------------------------- Q-learning


@njit(cache=True)
def train_episodes(
    ip,
    fp,
    succ,
    cum,
    hcodes,
    hid,
    trans,
    tmids,
    position,
    ahead,
    act,
    reward_by_mid,
    terminal_by_mid,
    potential,
    slots,
    keys,
    count,
    q,
    acted,
    visits,
    schedule,
    returns,
    paths,
    first,
    start,
    stop,
    rng,
):
    """Episodes start..stop-1 of epsilon-greedy Q-learning, updating q in place.

    `schedule` holds (alpha, epsilon), updated before or after each episode (ip[DECAY_BEFORE]).
    With fp[ALPHA_POWER] > 0 the learning rate of (s, a) is (1 + n)^-power instead, n the
    number of its earlier updates (counted in `visits`). returns[e - first] and paths[e - first]
    get each episode's return and world nodes. Stops early, returning the next episode to run,
    when the table could overflow in an episode.

    The state's move is written out in this body on purpose: numba increments and decrements
    the reference count of arrays passed into some calls (those that write into several of
    them), which would cost more than the step itself (measured; `sample_successor`, `insert` and
    `_choose` cost little and are called).
    """
    steps, last, bits = ip[STEPS], ip[LAST], ip[BITS]
    keep_w, keep_h, node_mask = _masks(ip)
    shift_k = ip[SHIFT_K]
    gamma, power = fp[GAMMA], fp[ALPHA_POWER]
    kind, maximum, radix = ip[KIND], ip[MAXIMUM] == 1, ip[RADIX]
    identity = radix - 1
    product = kind == PRODUCT
    ties_random, untried_first = ip[TIES_RANDOM], ip[EXPLORE_UNTRIED]
    backward, bootstrap_last = ip[BACKWARD] == 1, ip[BOOTSTRAP_LAST] == 1
    optimistic, upper = ip[OPTIMISTIC] == 1, fp[UPPER]
    n_actions, n_delays = q.shape[1], act.shape[1]
    dense = hcodes.shape[0] == 0
    m = np.empty(n_delays, dtype=np.int64)
    recent = np.empty(n_delays, dtype=np.int64)
    rates = (1.0 + np.arange(1 << 12)) ** -power  # visit-count learning rates
    trail = np.empty((steps, 3), dtype=np.int64)  # (s, a, s2) of each step, for `backward`
    trail_r = np.empty(steps)
    trail_end = np.empty(steps, dtype=np.bool_)
    for e in range(start, stop):
        if count[0] + steps + 2 > keys.shape[0]:
            return e
        if ip[DECAY_BEFORE] == 1:
            schedule[0] = max(schedule[0] * fp[ALPHA_DECAY], fp[ALPHA_MIN])
            schedule[1] = max(schedule[1] * fp[EPS_DECAY], fp[EPS_MIN])
        alpha, eps = schedule[0], schedule[1]
        w = _initial(ip, act, m, recent)
        a0, b0 = _key(ip, 0, w, m)
        seen = count[0]
        s = insert(slots, keys, count, a0, b0)
        phi_s = _potential(ip, potential, m, 0)
        if optimistic and count[0] > seen:
            if product:
                q[s, :] = _prior(ahead, 0, w >> bits, m, maximum, identity, terminal_by_mid) - phi_s
            else:
                q[s, :] = upper * steps
        total = 0.0
        paths[e - first, 0] = ip[START]
        k = 0
        for step in range(steps):
            action = _choose(q, s, rng.random() <= eps, ties_random, untried_first, rng)
            acted[s] = True
            # -- the world moves: the successor for a uniform draw
            nxt = sample_successor(succ, cum, w & node_mask, action, rng.random())
            k = min(k + 1, last)
            # -- the new window, phi on the newest h nodes, and M or the recent values
            if product:  # through the window quotient
                ci, j = w >> bits, position[w & node_mask, nxt]
                mid, w = tmids[ci, j], trans[ci, j]
            else:
                hcode = ((w & keep_h) << bits) | nxt
                mid = (hid[hcode] if dense else hid[np.searchsorted(hcodes, hcode)]) + 1
                w = ((w & keep_w) << bits) | nxt
            if product:
                low = identity
                for d in range(n_delays):
                    if act[k, d] and ((mid > m[d]) if maximum else (mid < m[d])):
                        m[d] = mid
                    if m[d] < low:
                        low = m[d]
                if not maximum:  # under G the minimum over all delays is what counts
                    for d in range(n_delays):
                        if m[d] != identity:
                            m[d] = low
            else:
                for d in range(n_delays - 1, 0, -1):
                    recent[d] = recent[d - 1]
                recent[0] = mid
            # -- the state's row: found, or added as the authors' quiryQ adds a key
            key_a = w if kind == TAU else (k << shift_k) | w
            key_b = 0
            if product:
                for d in range(n_delays):
                    key_b = key_b * radix + m[d]
            seen = count[0]
            s2 = insert(slots, keys, count, key_a, key_b)
            # -- the reward of entering it, and the shaping
            low_m, low_recent = m[0], recent[0]
            for d in range(1, n_delays):
                low_m, low_recent = min(low_m, m[d]), min(low_recent, recent[d])
            if product:
                reward = terminal_by_mid[low_m] if k == last else 0.0
                phi_s2 = 0.0
                if k != last:
                    for d in range(n_delays):
                        phi_s2 += potential[m[d]]
                    phi_s2 /= n_delays
            else:
                reward = reward_by_mid[low_recent]
                phi_s2 = 0.0
            if optimistic and count[0] > seen:
                # a new state: its Q starts at an upper bound of the (shaped) return from it
                if product:
                    prior = _prior(ahead, k, w >> bits, m, maximum, identity, terminal_by_mid)
                    q[s2, :] = prior - phi_s2
                elif kind == TAU_TIME:
                    q[s2, :] = upper * (steps - step - 1)
                else:
                    q[s2, :] = upper * steps
            total += reward
            shaped = reward + gamma * phi_s2 - phi_s
            # an episode ends at the horizon (time-indexed states) or after its last action,
            # where the untimed tau state bootstraps only when asked to (the scripts do)
            ends = (step == steps - 1 and not bootstrap_last) if kind == TAU else k == last
            trail[step, 0], trail[step, 1], trail[step, 2] = s, action, s2
            trail_r[step], trail_end[step] = shaped, ends
            # -- the update of this step now, or (backward) of every step after the last one,
            # from the last back to the first
            first_u, last_u = step, step
            if backward:
                first_u, last_u = (0, steps - 1) if step == steps - 1 else (1, 0)
            for u in range(last_u, first_u - 1, -1):
                us, ua, u2 = trail[u, 0], trail[u, 1], trail[u, 2]
                target = trail_r[u]
                if not trail_end[u]:
                    best = q[u2, 0]
                    for a in range(1, n_actions):
                        if q[u2, a] > best:
                            best = q[u2, a]
                    target += gamma * best
                rate = alpha
                if power > 0.0:
                    n_sa = int(visits[us, ua])
                    rate = rates[n_sa] if n_sa < rates.shape[0] else (1.0 + n_sa) ** -power
                visits[us, ua] += 1.0
                q[us, ua] += rate * (target - q[us, ua])  # the Q-learning update
            paths[e - first, step + 1] = nxt
            s, phi_s = s2, phi_s2
        returns[e - first] = total
        if ip[DECAY_BEFORE] == 0:
            schedule[0] = max(schedule[0] * fp[ALPHA_DECAY], fp[ALPHA_MIN])
            schedule[1] = max(schedule[1] * fp[EPS_DECAY], fp[EPS_MIN])
    return stop


@njit(cache=True, inline="always")
def _policy_row(ip, slots, keys, q, k, w, m, out):
    """The evaluation policy's action distribution at a state: greedy, with ties uniform
    (ip[TIES_RANDOM]) or broken towards the first action; an unseen state has all-zero Q."""
    a_, b_ = _key(ip, k, w, m)
    r = find(slots, keys, a_, b_)
    n_actions = out.shape[0]
    out[:] = 0.0
    if r < 0:
        if ip[TIES_RANDOM] == 1:
            out[:] = 1.0 / n_actions
        else:
            out[0] = 1.0
        return
    best = _rowmax(q, r)
    count = 0
    for a in range(n_actions):
        if q[r, a] == best:
            count += 1
            if ip[TIES_RANDOM] == 0:
                out[a] = 1.0
                return
    for a in range(n_actions):
        if q[r, a] == best:
            out[a] = 1.0 / count


@njit(cache=True)
def rollouts(ip, succ, cum, hcodes, hid, trans, tmids, position, act, slots, keys, q, paths, rng):
    """paths[i] = world nodes of rollout i of the greedy evaluation policy (ties per ip)."""
    steps, last = ip[STEPS], ip[LAST]
    node_mask = (1 << ip[BITS]) - 1
    lookup = (hcodes, hid, trans, tmids, position)
    m = np.empty(act.shape[1], dtype=np.int64)
    recent = np.empty(act.shape[1], dtype=np.int64)
    product = ip[KIND] == PRODUCT
    for i in range(paths.shape[0]):
        w = _initial(ip, act, m, recent)
        paths[i, 0] = ip[START]
        k = 0
        for step in range(steps):
            a_, b_ = _key(ip, k, w, m)
            r = find(slots, keys, a_, b_)
            a = _choose(q, r, False, ip[TIES_RANDOM], 0, rng)
            node = sample_successor(succ, cum, w & node_mask, a, rng.random())
            k = min(k + 1, last)
            w = _advance(ip, lookup, act, w, k, node, m, recent, product, False)
            paths[i, step + 1] = node


@njit(cache=True)
def exact_value(
    ip,
    succ,
    prob,
    hcodes,
    hid,
    trans,
    tmids,
    position,
    act,
    objective_by_mid,
    settle,
    slots,
    keys,
    q,
    max_states,
):
    """The exact expected objective of the evaluation policy: the distribution over
    (window, M) is propagated layer by layer with the known transition model, no sampling.

    M_d only grow (F) or shrink (G), so once min_d M_d is at or beyond `settle` the objective
    can no longer change: such a state's probability is booked and the state dropped. Returns
    (value, True), or (0, False) when a layer would hold more than `max_states` candidates
    (the memory budget)."""
    n, last = succ.shape[0], ip[LAST]
    keep_w, keep_h, node_mask = _masks(ip)
    radix = ip[RADIX]
    n_delays = act.shape[1]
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
    cur_w[0] = _initial(ip, act, m, recent)
    cur_m[0] = m
    pi = np.empty(n_actions)
    p_next = np.zeros(n)
    touched = np.empty(n, dtype=np.int64)
    maximum = ip[MAXIMUM] == 1
    identity = radix - 1  # +inf, the identity of G's minimum (and above every mid)
    bits = ip[BITS]
    dense = hcodes.shape[0] == 0
    product = ip[KIND] == PRODUCT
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
            _policy_row(ip, slots, keys, q, k, cur_w[i], cur_m[i], pi)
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
            w_i = cur_w[i]
            for t in range(n_touched):
                nb = touched[t]
                weight = cur_p[i] * p_next[nb]
                p_next[nb] = 0.0
                # the successor state, written out (see train_episodes on why)
                if product:
                    ci, jj = w_i >> bits, position[node, nb]
                    mid, w = tmids[ci, jj], trans[ci, jj]
                else:
                    hcode = ((w_i & keep_h) << bits) | nb
                    mid = (hid[hcode] if dense else hid[np.searchsorted(hcodes, hcode)]) + 1
                    w = ((w_i & keep_w) << bits) | nb
                low = identity
                for d in range(n_delays):
                    v = cur_m[i, d]
                    if act[k + 1, d] and ((mid > v) if maximum else (mid < v)):
                        v = mid
                    m[d] = v
                    if v < low:
                        low = v
                if not maximum:
                    for d in range(n_delays):
                        if m[d] != identity:
                            m[d] = low
                if (low >= settle) if maximum else (low <= settle):
                    total += weight * objective_by_mid[low]
                    continue
                code = 0
                for d in range(n_delays):
                    code = code * radix + m[d]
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
        total += cur_p[i] * objective_by_mid[_min(cur_m[i])]
    return total, True
