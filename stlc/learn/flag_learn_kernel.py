# mypy: allow-untyped-defs
# (numba types the kernels when it compiles them; the driver passes checked arrays)
"""The follow-up's three learners on the flag state, compiled: naive, naiveER and cfer.

One kernel runs a block of episodes and updates the Q table, the seen mask and the replay
buffer in place (the driver is stlc.learn.flag_learn). Per episode i (episodes done before it):
eps = eps_end + (eps_start - eps_end) exp(-i / eps_decay); the learning rate is constant.
Per step: the greedy action is uniform among the maximal Q values of the row, used if
u > eps, else an action uniform over all; the world moves (slip from the world's tables),
the flags update from the new node, the reward is that of the new flags. Then

* naive (kind 0): q += lr (r + gamma max Q(s') - q), every step, no terminal state;
* naiveER (kind 1): no update on the real step; the transition enters a FIFO buffer and,
  at steps 0, period, 2 period, ... of the episode, `batch` transitions drawn uniformly with
  replacement are applied one after another;
* cfer (kind 2): the real update, then one experience per counterfactual flag combination
  (`cf`: with the real node, action and next node; next flags and reward from the tables)
  enters the buffer, then the same replay.

Looking a state up marks it seen (the authors' table gains a zero row).
"""

import math

from numba import njit

from stlc.kernel_cache import drop_stale_caches
from stlc.worlds.world import sample_successor

NAIVE, NAIVE_ER, CFER = 0, 1, 2


@njit(cache=True, inline="always")
def _greedy(q, s, rng):
    row = q[s]
    best = row[0]
    for a in range(1, row.shape[0]):
        if row[a] > best:
            best = row[a]
    ties = 0
    for a in range(row.shape[0]):
        if row[a] == best:
            ties += 1
    pick = int(rng.random() * ties)
    for a in range(row.shape[0]):
        if row[a] == best:
            if pick == 0:
                return a
            pick -= 1
    return row.shape[0] - 1


@njit(cache=True, inline="always")
def _update(q, seen, s, a, r, s2, lr, gamma):
    seen[s] = True
    seen[s2] = True
    best = q[s2, 0]
    for b in range(1, q.shape[1]):
        if q[s2, b] > best:
            best = q[s2, b]
    q[s, a] += lr * (r + gamma * best - q[s, a])


@njit(cache=True)
def train_block(
    kind,
    succ,
    cum,
    start,
    initial,
    pattern,
    next_flag,
    reward,
    cf,
    steps,
    first,
    count,
    hp,
    q,
    seen,
    buf,
    buf_r,
    fill,
    rng,
):
    """Episodes first .. first + count - 1. hp = (lr, gamma, eps_start, eps_end, eps_decay,
    batch, period); buf (B, 3) int64 rows (s, a, s2) with rewards buf_r; fill = [stored,
    next write position]. A state is node * n_combos + combination."""
    lr, gamma = hp[0], hp[1]
    batch, period = int(hp[5]), int(hp[6])
    n_combos = next_flag.shape[0]
    n_actions = q.shape[1]
    size = buf.shape[0]
    for episode in range(first, first + count):
        eps = hp[3] + (hp[2] - hp[3]) * math.exp(-episode / hp[4])
        node, combo = start, initial
        for step in range(steps):
            s = node * n_combos + combo
            seen[s] = True
            a = _greedy(q, s, rng)
            if rng.random() <= eps:
                a = int(rng.random() * n_actions)
            new = sample_successor(succ, cum, node, a, rng.random())
            combo2 = next_flag[combo, pattern[new]]
            s2 = new * n_combos + combo2
            if kind != NAIVE_ER:
                _update(q, seen, s, a, reward[combo2], s2, lr, gamma)
            if kind == NAIVE_ER:
                _push(buf, buf_r, fill, s, a, s2, reward[combo2])
            elif kind == CFER:
                for c in cf:
                    c2 = next_flag[c, pattern[new]]
                    _push(buf, buf_r, fill, node * n_combos + c, a, new * n_combos + c2, reward[c2])
            if kind != NAIVE and step % period == 0 and fill[0] > 0:
                for _ in range(batch):
                    k = int(rng.random() * fill[0])
                    k = (fill[1] - fill[0] + k) % size  # uniform over the stored ones
                    _update(q, seen, buf[k, 0], buf[k, 1], buf_r[k], buf[k, 2], lr, gamma)
            node, combo = new, combo2


@njit(cache=True, inline="always")
def _push(buf, buf_r, fill, s, a, s2, r):
    at = fill[1]
    buf[at, 0], buf[at, 1], buf[at, 2] = s, a, s2
    buf_r[at] = r
    fill[1] = (at + 1) % buf.shape[0]
    if fill[0] < buf.shape[0]:
        fill[0] += 1


@njit(cache=True)
def greedy_paths(succ, cum, start, initial, pattern, next_flag, q, steps, n, rng, out):
    """n rollouts of the greedy flag-state policy (ties uniform): node paths into out."""
    n_combos = next_flag.shape[0]
    for k in range(n):
        node, combo = start, initial
        out[k, 0] = node
        for step in range(steps):
            a = _greedy(q, node * n_combos + combo, rng)
            node = sample_successor(succ, cum, node, a, rng.random())
            combo = next_flag[combo, pattern[node]]
            out[k, step + 1] = node


drop_stale_caches(__name__)
