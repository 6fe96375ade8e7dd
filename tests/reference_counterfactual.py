"""A literal product-state Q-learner with counterfactual updates, written as the protocol
describes it (stlc.learn.protocols, `cfer`).

Slow on purpose: a dict keyed by (k, window class code, M as a tuple), the seen states of each
(k, node) in lists in the order first seen (the kernel walks its lists newest first: the
updates of one layer read only the next layer, so the order cannot change a value), and the
same random draws in the same order as the compiled kernel. The machine moves by the shared
product step (stlc.mdp.product_kernel.step, which tests/test_product_step.py checks against
the semantics); everything the learner does around it is written out here.
"""

from __future__ import annotations

import numpy as np

from stlc.learn import qlearning_kernel as Q
from stlc.learn.config import QLearningConfig
from stlc.mdp import layout as L
from stlc.mdp import product_kernel as P
from stlc.mdp.tables import LearningMDP
from tests.reference_learning import successor

State = tuple[int, int, tuple[int, ...]]


def reference_product_train(mdp: LearningMDP, config: QLearningConfig, seed: int):
    """(Q: state -> list of action values, visits: (state, action) -> updates, returns)."""
    t = mdp.tables(config)
    world, rng = mdp.world, np.random.default_rng(seed)
    n_actions, last, steps = world.n_actions, mdp.last, mdp.steps(config)
    bits = int(t.ip[L.BITS])
    node_mask = (1 << bits) - 1
    gamma, power = config.gamma, config.alpha_visits_power
    alpha_decay, eps_decay = config.decays()
    alpha, eps = config.alpha0, config.epsilon
    q: dict[State, list[float]] = {}
    visits: dict[tuple[State, int], int] = {}
    seen: dict[tuple[int, int], list[State]] = {}
    returns = []

    def potential(m, k):
        return 0.0 if k == last else float(np.mean(mdp.potential[list(m)]))

    def enter(state: State) -> None:
        """A state's row, made (with its prior) the first time it is seen."""
        if state in q:
            return
        k, w, m = state
        prior = 0.0
        if config.optimistic:
            prior = Q._prior(t, k, w >> bits, np.array(m, dtype=np.int64)) - potential(m, k)
        q[state] = [prior] * n_actions
        seen.setdefault((k, w & node_mask), []).append(state)

    def move(state: State, node: int):
        """The successor of `state` when the world moves to `node`, and the step's reward."""
        k, w, m = state
        mm = np.array(m, dtype=np.int64)
        w2, low = P.step(t, w, mm, k + 1, node)
        reward = float(mdp.terminal_by_mid[low]) if k + 1 == last else 0.0
        return (k + 1, int(w2), tuple(int(x) for x in mm)), reward

    def update(s: State, a: int, s2: State, reward: float) -> None:
        target = reward + gamma * potential(s2[2], s2[0]) - potential(s[2], s[0])
        if s2[0] != last:
            target += gamma * max(q[s2])
        rate = alpha
        if power is not None:
            rate = (1.0 + visits.get((s, a), 0)) ** -power
        visits[(s, a)] = visits.get((s, a), 0) + 1
        q[s][a] += rate * (target - q[s][a])

    m0 = np.empty(mdp.delta + 1, dtype=np.int64)
    w0 = int(P.start(t, m0)[0])
    start: State = (0, w0, tuple(int(x) for x in m0))
    for _ in range(config.episodes):
        if config.decay_before:
            alpha = max(alpha * alpha_decay, config.alpha_min)
            eps = max(eps * eps_decay, config.epsilon_min)
        s = start
        enter(s)
        total, trail = 0.0, []
        for _step in range(steps):
            row = q[s]
            # explore uniformly (explore = "uniform"), else the first maximal action (ties =
            # "first")
            explore = rng.random() <= eps
            a = int(rng.random() * n_actions) if explore else row.index(max(row))
            node = successor(world, s[1] & node_mask, a, rng.random())
            s2, reward = move(s, node)
            enter(s2)
            total += reward
            trail.append((s, a, s2, reward))
            if not config.backward:
                update(s, a, s2, reward)
            s = s2
        if config.backward:
            for args in reversed(trail):
                update(*args)
        # the counterfactual updates: each step, from the last back to the first, for every
        # other state seen at its (k, node)
        for s, a, s2, _ in reversed(trail):
            k, w, _m = s
            for other in list(seen[(k, w & node_mask)]):
                if other != s:
                    o2, reward = move(other, s2[1] & node_mask)
                    enter(o2)
                    update(other, a, o2, reward)
        returns.append(total)
        if not config.decay_before:
            alpha = max(alpha * alpha_decay, config.alpha_min)
            eps = max(eps * eps_decay, config.epsilon_min)
    return q, visits, returns
