"""The compiled Q-learning episodes: epsilon-greedy episodes over a row's learner state,
updating its Q table in place (the readable driver around them is stlc.learn.qlearning).

The learner state, its hash table and the choice of action are stlc.learn.qtable_kernel'; the
parameters' slots are stlc.mdp.layout's.
"""

import numpy as np
from numba import njit

from stlc.kernel_cache import drop_stale_caches
from stlc.learn.qtable_kernel import _choose, _initial, _key, _masks, insert
from stlc.mdp import layout as L
from stlc.worlds.world import sample_successor


@njit(cache=True, inline="always")
def _potential(ip, potential, m, k):
    if ip[L.KIND] != L.PRODUCT or k == ip[L.LAST]:
        return 0.0
    total = 0.0
    for d in range(m.shape[0]):
        total += potential[m[d]]
    return total / m.shape[0]


@njit(cache=True, inline="always")
def _prior(ahead, k, ci, m, maximum, identity, terminal_by_mid):
    """The optimistic prior of a product state: the terminal reward at the best case of its
    objective, min_d max(M_d, best) under F, min(min_d M_d, best) under G (see
    stlc.mdp.quotient.best_case)."""
    b = ahead[k, ci]
    bound = identity
    for d in range(m.shape[0]):
        v = (m[d] if m[d] > b else b) if maximum else min(m[d], b)
        if v < bound:
            bound = v
    return terminal_by_mid[bound]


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
    steps, last, bits = ip[L.STEPS], ip[L.LAST], ip[L.BITS]
    keep_w, keep_h, node_mask = _masks(ip)
    shift_k = ip[L.SHIFT_K]
    gamma, power = fp[L.GAMMA], fp[L.ALPHA_POWER]
    kind, maximum, radix = ip[L.KIND], ip[L.MAXIMUM] == 1, ip[L.RADIX]
    identity = radix - 1
    product = kind == L.PRODUCT
    ties_random, untried_first = ip[L.TIES_RANDOM], ip[L.EXPLORE_UNTRIED]
    backward, bootstrap_last = ip[L.BACKWARD] == 1, ip[L.BOOTSTRAP_LAST] == 1
    optimistic, upper = ip[L.OPTIMISTIC] == 1, fp[L.UPPER]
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
        if ip[L.DECAY_BEFORE] == 1:
            schedule[0] = max(schedule[0] * fp[L.ALPHA_DECAY], fp[L.ALPHA_MIN])
            schedule[1] = max(schedule[1] * fp[L.EPS_DECAY], fp[L.EPS_MIN])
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
        paths[e - first, 0] = ip[L.START]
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
            key_a = w if kind == L.TAU else (k << shift_k) | w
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
                elif kind == L.TAU_TIME:
                    q[s2, :] = upper * (steps - step - 1)
                else:
                    q[s2, :] = upper * steps
            total += reward
            shaped = reward + gamma * phi_s2 - phi_s
            # an episode ends at the horizon (time-indexed states) or after its last action,
            # where the untimed tau state bootstraps only when asked to (the scripts do)
            ends = (step == steps - 1 and not bootstrap_last) if kind == L.TAU else k == last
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
        if ip[L.DECAY_BEFORE] == 0:
            schedule[0] = max(schedule[0] * fp[L.ALPHA_DECAY], fp[L.ALPHA_MIN])
            schedule[1] = max(schedule[1] * fp[L.EPS_DECAY], fp[L.EPS_MIN])
    return stop


drop_stale_caches(__name__)
