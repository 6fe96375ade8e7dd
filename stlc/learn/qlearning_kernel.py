"""The compiled Q-learning episodes: epsilon-greedy episodes over a row's learner state,
updating its Q table in place (the readable driver around them is stlc.learn.qlearning), and
the product state's counterfactual updates after each episode (`replay`).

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


@njit(cache=True, inline="always")
def room(steps, longest):
    """The rows an episode of `steps` actions may add: one per state it enters, and with
    counterfactual updates (longest >= 0, the most rows at one (k, node)) one successor per
    replayed row of each step."""
    return steps + 2 + (steps * (longest + 1) if longest >= 0 else 0)


@njit(cache=True)
def train_episodes(
    t,
    slots,
    keys,
    count,
    q,
    acted,
    visits,
    head,
    link,
    sizes,
    schedule,
    returns,
    paths,
    first,
    start,
    stop,
    rng,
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
    head, link, sizes : the rows of each (k, node), for ip[COUNTERFACTUAL] (else unread):
        head (T + 1, N) int64 the last row added at (k, node) or -1, link (capacity,) int64
        the row added there before each row, sizes (T + 1, N) int64 the rows at (k, node)
        (`link_rows` builds them from `keys`).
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
    (the caller grows it and calls again): an episode may add steps + 1 rows, and with
    counterfactual updates steps x (the longest list + 1) more (`room`).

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
    counterfactual = product and ip[L.COUNTERFACTUAL] == 1
    longest = sizes.max() if counterfactual else 0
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
        if count[0] + room(steps, longest if counterfactual else -1) > keys.shape[0]:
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
        if counterfactual and count[0] > seen:
            link[s], head[0, ip[L.START]] = head[0, ip[L.START]], s
            sizes[0, ip[L.START]] += 1
            longest = max(longest, sizes[0, ip[L.START]])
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
            if counterfactual and count[0] > seen:
                link[s2], head[k, nxt] = head[k, nxt], s2
                sizes[k, nxt] += 1
                longest = max(longest, sizes[k, nxt])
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
        if counterfactual:
            longest = replay(
                t, slots, keys, count, q, visits, head, link, sizes, trail, alpha, rates
            )
        returns[e - first] = total
        if ip[L.DECAY_BEFORE] == 0:
            schedule[0] = max(schedule[0] * fp[L.ALPHA_DECAY], fp[L.ALPHA_MIN])
            schedule[1] = max(schedule[1] * fp[L.EPS_DECAY], fp[L.EPS_MIN])
    return stop


@njit(cache=True)
def replay(t, slots, keys, count, q, visits, head, link, sizes, trail, alpha, rates):
    """The counterfactual updates of one product-state episode (ip[COUNTERFACTUAL]).

    Step u of the episode moved the world from node v to node v' under action a, from the
    learner's row trail[u, 0] at sample u. The world's move depends on (v, a) alone and the
    machine's on its state and v' alone, so the same step is a sample of the transition of every
    other machine state (window class, M) at (u, v): each row at (u, v) but the real one gets
    its Q-learning update for a with that move's successor, reward and shaping, as the real
    update computes them (the successor gets a row, and its prior, if it is new). The steps go
    from the last back to the first, so a reward reaches the earlier layers in one episode.

    Parameters
    ----------
    t : Tables; slots, keys, count, q, visits : the Q table, as `train_episodes` takes it.
    head, link, sizes : the rows of each (k, node), as `train_episodes` takes them; updated.
    trail : (steps, 3) int64, the episode's (row, action, next row) of each step.
    alpha : the episode's learning rate; rates : the visit-count rates (1 + n)^-power of
        n = 0, 1, ... (with fp[ALPHA_POWER] > 0), as `train_episodes` computes them.

    Returns
    -------
    The most rows at one (k, node) after the updates.
    """
    ip, fp = t.ip, t.fp
    bits, shift_k, last, radix = ip[L.BITS], ip[L.SHIFT_K], ip[L.LAST], ip[L.RADIX]
    node_mask, w_mask = (1 << bits) - 1, (1 << shift_k) - 1
    gamma, power = fp[L.GAMMA], fp[L.ALPHA_POWER]
    optimistic = ip[L.OPTIMISTIC] == 1
    n_actions = q.shape[1]
    m = np.empty(t.active.shape[1], dtype=np.int64)
    for u in range(trail.shape[0] - 1, -1, -1):
        real, action = trail[u, 0], trail[u, 1]
        node, nxt = keys[real, 0] & node_mask, keys[trail[u, 2], 0] & node_mask
        k2 = u + 1
        r = head[u, node]
        while r >= 0:
            if r != real:
                P.decode(t, keys[r, 1], m)
                phi_r = P.potential(t, m, u)
                w2, low = P.step(t, keys[r, 0] & w_mask, m, k2, nxt)
                phi_r2 = P.potential(t, m, k2)
                seen = count[0]
                r2 = insert(slots, keys, count, (k2 << shift_k) | w2, P.code(radix, m))
                if count[0] > seen:
                    link[r2], head[k2, nxt] = head[k2, nxt], r2
                    sizes[k2, nxt] += 1
                    if optimistic:
                        q[r2, :] = _prior(t, k2, w2 >> bits, m) - phi_r2
                target = P.reward(t, low, k2) + gamma * phi_r2 - phi_r
                # the same update as train_episodes' real one, written out: shared through
                # inline="always" helpers both kernels ran slower (cfer 1.23x, long 1.04-1.07x)
                if k2 != last:
                    best = q[r2, 0]
                    for a in range(1, n_actions):
                        if q[r2, a] > best:
                            best = q[r2, a]
                    target += gamma * best
                rate = alpha
                if power > 0.0:
                    n_sa = int(visits[r, action])
                    rate = rates[n_sa] if n_sa < rates.shape[0] else (1.0 + n_sa) ** -power
                visits[r, action] += 1.0
                q[r, action] += rate * (target - q[r, action])
            r = link[r]
    return sizes.max()


@njit(cache=True)
def link_rows(keys, n, shift_k, node_mask, head, link, sizes):
    """Fill head, link and sizes (as `train_episodes` takes them, head all -1 and sizes all 0)
    with rows 0..n-1 of `keys`, in the order the kernel adds them."""
    for r in range(n):
        k, node = keys[r, 0] >> shift_k, keys[r, 0] & node_mask
        link[r], head[k, node] = head[k, node], r
        sizes[k, node] += 1


drop_stale_caches(__name__)
