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

Both kernels read one record, `FlagTables`: the world's and the flag automaton's tables, read
by name (numba compiles a named tuple into a struct). A state is node * n_combos + combination.
"""

import math
from typing import NamedTuple

from numba import njit

from stlc._arrays import Array, IntArray
from stlc.kernel_cache import drop_stale_caches
from stlc.worlds.world import sample_successor

NAIVE, NAIVE_ER, CFER = 0, 1, 2


class FlagTables(NamedTuple):
    """The tables every flag-state kernel reads (N world nodes, A actions, K successors at
    most per node and action, C flag combinations, P = 2 ** (sub-formulas) predicate
    patterns); built by stlc.learn.flag_learn.flag_tables, in this field order.

    succ: (N, A, K) int64 the world's successors of each node and action, -1 where padded.
    cum: (N, A, K) float64 their cumulative probabilities (what the sampler draws from).
    start: the world's start node.
    initial: the flag combination at the start (flags 0, g = -1).
    pattern: (N,) int64 the predicate pattern of each node: bit i set iff P_i holds there.
    next_flag: (C, P) int64 the combination after a move to a node of pattern p.
    reward: (C,) float64 the step reward of arriving in a combination (getReward).
    steps: actions per episode and rollout, H = T + max(tau).
    """

    succ: IntArray
    cum: Array
    start: int
    initial: int
    pattern: IntArray
    next_flag: IntArray
    reward: Array
    steps: int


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
def train_block(t, kind, cf, hp, first, count, q, seen, buf, buf_r, fill, rng):
    """Episodes first .. first + count - 1 of one learner, updating its tables in place.

    Parameters
    ----------
    t : FlagTables.
    kind : NAIVE, NAIVE_ER or CFER, the learner.
    cf : (n,) int64 the flag combinations CFER adds an experience for at every step.
    hp : (7,) float64 (lr, gamma, eps_start, eps_end, eps_decay, batch, period).
    first, count : the episodes done before this block, and the block's episodes.
    q : (N * C, A) float64 the Q table, updated in place.
    seen : (N * C,) bool the states looked up, updated in place.
    buf, buf_r : (B, 3) int64 the replay buffer's rows (s, a, s2), (B,) float64 their
        rewards, updated in place.
    fill : (2,) int64 [rows stored, next write position], updated in place.
    rng : np.random.Generator, every draw.
    """
    lr, gamma = hp[0], hp[1]
    batch, period = int(hp[5]), int(hp[6])
    succ, cum, pattern, next_flag, reward = t.succ, t.cum, t.pattern, t.next_flag, t.reward
    n_combos = next_flag.shape[0]
    n_actions = q.shape[1]
    size = buf.shape[0]
    for episode in range(first, first + count):
        eps = hp[3] + (hp[2] - hp[3]) * math.exp(-episode / hp[4])
        node, combo = t.start, t.initial
        for step in range(t.steps):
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
def greedy_paths(t, q, n, rng, out):
    """n rollouts of the greedy flag-state policy (ties uniform).

    Parameters
    ----------
    t : FlagTables.
    q : (N * C, A) float64 the Q table, read only.
    n : the rollouts.
    rng : np.random.Generator, every draw.
    out : (n, steps + 1) int64, filled with the world nodes of rollout k in row k.
    """
    n_combos = t.next_flag.shape[0]
    for k in range(n):
        node, combo = t.start, t.initial
        out[k, 0] = node
        for step in range(t.steps):
            a = _greedy(q, node * n_combos + combo, rng)
            node = sample_successor(t.succ, t.cum, node, a, rng.random())
            combo = t.next_flag[combo, t.pattern[node]]
            out[k, step + 1] = node


drop_stale_caches(__name__)
