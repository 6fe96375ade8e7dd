"""The compiled Q-learning episodes: epsilon-greedy episodes over a row's learner state,
updating its Q table in place (the readable driver around them is stlc.learn.qlearning).

The learner state, its hash table and the choice of action are stlc.learn.qtable_kernel'; the
product state's step is stlc.mdp.product_kernel's; the tables it reads are one `Tables` record
(stlc.mdp.layout).
"""

import numpy as np
from numba import njit

from stlc.kernel_cache import drop_stale_caches
from stlc.learn.qtable_kernel import _choose, _initial, _key, _masks, insert
from stlc.mdp import layout as L
from stlc.mdp import product_kernel as P
from stlc.worlds.world import sample_successor


@njit(cache=True, inline="always")
def _prior(t, k, ci, m):
    """The optimistic prior of a product state: the terminal reward at the best case of its
    objective, min_d max(M_d, best) under F, min(min_d M_d, best) under G (see
    stlc.mdp.quotient.best_case)."""
    b = t.ahead[k, ci]
    maximum = t.ip[L.MAXIMUM] == 1
    bound = t.ip[L.RADIX] - 1
    for d in range(m.shape[0]):
        v = (m[d] if m[d] > b else b) if maximum else min(m[d], b)
        if v < bound:
            bound = v
    return t.terminal_by_mid[bound]


@njit(cache=True)
def train_episodes(
    t, slots, keys, count, q, acted, visits, schedule, returns, paths, first, start, stop, rng
):
    """Episodes start..stop-1 of epsilon-greedy Q-learning, updating the Q table in place.

    Parameters
    ----------
    t : Tables (stlc.mdp.layout), the row's tables and scalars; the learner's switches,
        gamma and the schedules' factors are its ip/fp slots.
    slots : (2 * capacity,) int32, the open-addressing index over `keys` (-1 empty).
    keys : (capacity, 2) int64, the learner state of each row, rows in the order first seen.
    count : (1,) int64, the rows in use; a new state is appended (stlc.learn.qtable_kernel).
    q : (capacity, A) float64, the Q table.
    acted : (capacity,) bool, set where the learner chose an action.
    visits : (capacity, A) float32, the updates of each (s, a), for visit-count rates.
    schedule : (2,) float64, (alpha, epsilon), updated before or after each episode
        (ip[DECAY_BEFORE]).
    returns : (stop - first,) float64, returns[e - first] gets episode e's unshaped return.
    paths : (stop - first, STEPS + 1) int64, paths[e - first] gets episode e's world nodes.
    first : the episode that returns[0] and paths[0] belong to.
    start, stop : the episodes to run.
    rng : np.random.Generator, every draw of the run.

    Returns
    -------
    The next episode to run: `stop`, or earlier when the table could overflow in an episode
    (the caller grows it and calls again).

    With fp[ALPHA_POWER] > 0 the learning rate of (s, a) is (1 + n)^-power instead of alpha,
    n its earlier updates. The product state moves by a copy of the one product step
    (stlc.mdp.product_kernel.step, measured below); the tau states' window shift is written
    out here.
    """
    ip, fp, act = t.ip, t.fp, t.active
    succ, cum, hcodes, hid = t.succ, t.cum, t.hcodes, t.hid
    # the tables the loop reads, in locals: a field of `t` read in the loop costs a reference
    # count increment and decrement each time (the product step through `t` took 2.3 times
    # as long, measured)
    position, tmids, trans = t.position, t.tmids, t.trans
    reward_by_mid, terminal_by_mid, potential = t.reward_by_mid, t.terminal_by_mid, t.potential
    maximum, radix = ip[L.MAXIMUM] == 1, ip[L.RADIX]
    top, shift_k = radix - 1, ip[L.SHIFT_K]
    steps, last, bits = ip[L.STEPS], ip[L.LAST], ip[L.BITS]
    keep_w, keep_h, node_mask = _masks(t)
    gamma, power = fp[L.GAMMA], fp[L.ALPHA_POWER]
    kind = ip[L.KIND]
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
    # the start state, the same in every episode: its M, recent values, key, potential, prior
    w0 = _initial(t, m, recent)
    m0, recent0 = m.copy(), recent.copy()
    a0, b0 = _key(t, 0, w0, m0)
    phi0 = P.potential(t, m0, 0) if product else 0.0
    prior0 = (_prior(t, 0, w0 >> bits, m0) - phi0) if product else upper * steps
    for e in range(start, stop):
        if count[0] + steps + 2 > keys.shape[0]:
            return e
        if ip[L.DECAY_BEFORE] == 1:
            schedule[0] = max(schedule[0] * fp[L.ALPHA_DECAY], fp[L.ALPHA_MIN])
            schedule[1] = max(schedule[1] * fp[L.EPS_DECAY], fp[L.EPS_MIN])
        alpha, eps = schedule[0], schedule[1]
        w, phi_s = w0, phi0
        for d in range(n_delays):
            m[d], recent[d] = m0[d], recent0[d]
        seen = count[0]
        s = insert(slots, keys, count, a0, b0)
        if optimistic and count[0] > seen:
            q[s, :] = prior0
        total = 0.0
        paths[e - first, 0] = ip[L.START]
        k = 0
        for step in range(steps):
            action = _choose(q, s, rng.random() <= eps, ties_random, untried_first, rng)
            acted[s] = True
            # -- the world moves: the successor for a uniform draw
            nxt = sample_successor(succ, cum, w & node_mask, action, rng.random())
            k = min(k + 1, last)
            # -- the new state, its reward and potential
            if product:
                # the product step, the one copy of stlc.mdp.product_kernel.step outside it
                # (tests/test_product_step.py holds the two together): called instead, the
                # step and its fold into M take 1.2 times as long per episode (0.86 s against
                # 0.73 s of CPU for 600,000 episodes of patrol-2A), as numba counts references
                # to the arrays that a call writes into
                ci, j = w >> bits, position[w & node_mask, nxt]
                mid, w = tmids[ci, j], trans[ci, j]
                low = top
                for d in range(n_delays):
                    if act[k, d] and ((mid > m[d]) if maximum else (mid < m[d])):
                        m[d] = mid
                    if m[d] < low:
                        low = m[d]
                if not maximum:  # every started M_d holds the running minimum
                    for d in range(n_delays):
                        if m[d] != top:
                            m[d] = low
                reward = P.terminal_reward(terminal_by_mid, low, k == last)
                phi_s2 = P.mean_potential(potential, m, k == last)
            else:  # the tau window: phi on its newest h nodes, the recent values
                hcode = ((w & keep_h) << bits) | nxt
                mid = (hid[hcode] if dense else hid[np.searchsorted(hcodes, hcode)]) + 1
                w = ((w & keep_w) << bits) | nxt
                low = mid
                for d in range(n_delays - 1, 0, -1):
                    recent[d] = recent[d - 1]
                    low = min(low, recent[d])
                recent[0] = mid
                reward, phi_s2 = reward_by_mid[low], 0.0
            # -- the state's row: found, or added as the authors' quiryQ adds a key
            key_a = w if kind == L.TAU else (k << shift_k) | w
            key_b = P.code(radix, m) if product else 0
            seen = count[0]
            s2 = insert(slots, keys, count, key_a, key_b)
            if optimistic and count[0] > seen:
                # a new state: its Q starts at an upper bound of the (shaped) return from it
                if product:
                    q[s2, :] = _prior(t, k, w >> bits, m) - phi_s2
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
