"""A literal tabular Q-learner on the untimed tau state, written as the protocols describe it.

Slow on purpose: a dict keyed by tau-tuples, rewards from stlc's semantics on each window, and
the same random draws in the same order as the compiled kernel, so that the kernel's Q table,
keys and returns are checked against it.
"""

from __future__ import annotations

import math

import numpy as np

import stlc
from stlc.learn.config import QLearningConfig
from stlc.worlds.world import World


def window_reward(world, f, problem, delta, beta, rewards, bounds, window) -> float:
    """The step reward of entering `window` (a tuple of tau nodes, newest last)."""
    h = f.require_fragment().hrz_inner
    tau = len(window)
    inner = f.require_fragment().inner_expanded
    sats, rhos = [], []
    for d in range(delta + 1):
        nodes = list(window[tau - h - d : tau - d])
        trace = {s: world.labels[nodes, j] for j, s in enumerate(world.signals)}
        sats.append(1.0 if stlc.satisfied(inner, trace) else -1.0)
        rhos.append(stlc.robustness(inner, trace))
    return value_reward(f, problem, beta, rewards, bounds, min(sats), min(rhos))


def value_reward(f, problem, beta, rewards, bounds, rb, rho_d) -> float:
    """The step reward for rb = min_d sat (in {-1, +1}) and rho_d = min_d rho."""
    if rewards == "authors":
        if problem == "1A" and f.require_fragment().outer == "F":
            return 100 / math.exp(beta) * math.exp(beta * rb) - 1
        if problem == "1A":
            return -100 / math.exp(beta) * math.exp(-beta * rb) + 10
        if f.require_fragment().outer == "F":
            return 100 / math.exp(beta / 2) * math.exp(beta * rho_d) - 1
        return rho_d - 0.40
    # normalized: the paper's definitions shifted by the upper (F) or lower (G) bound
    if problem == "1A":
        x, lo, hi = (1.0 if rb > 0 else 0.0), 0.0, 1.0
    else:
        lo, hi = bounds
        x = min(max(rho_d, lo), hi)
    if f.require_fragment().outer == "F":
        return math.exp(beta * (x - hi))
    return -math.exp(-beta * (x - lo))


def successor(world: World, node: int, a: int, u: float) -> int:
    """The successor for a uniform draw u: the first whose cumulative probability exceeds
    u times the total."""
    succ, prob = world.successors[node, a], world.probabilities[node, a]
    cum = np.cumsum(prob)
    x = u * cum[-1]
    j = 0
    while j < len(succ) - 1 and succ[j + 1] >= 0 and x >= cum[j]:
        j += 1
    return int(succ[j])


def reference_train(world, f, problem, delta, beta, config: QLearningConfig, seed, bounds):
    """Q table (dict: tau-tuple -> list), episodic returns."""
    rng = np.random.default_rng(seed)
    n_actions = world.n_actions
    upper = 0.0
    if config.optimistic:  # an upper bound of the return: steps x the largest step reward
        h, inner = f.require_fragment().hrz_inner, f.require_fragment().inner_expanded
        for w in reachable_windows(world, h):
            trace = {s: world.labels[list(w), j] for j, s in enumerate(world.signals)}
            rb = 1.0 if stlc.satisfied(inner, trace) else -1.0
            rho = stlc.robustness(inner, trace)
            r = value_reward(f, problem, beta, config.rewards, bounds, rb, rho)
            if math.isfinite(r):
                upper = max(upper, r)
    tau = f.require_fragment().hrz_inner + delta
    frag = f.require_fragment()
    steps = f.hrz - 1 if config.episode_length == "horizon" else frag.H + frag.hrz_inner
    alpha_decay, eps_decay = config.decays()
    alpha, eps = config.alpha0, config.epsilon
    q: dict[tuple[int, ...], list[float]] = {}
    visits: dict[tuple[tuple[int, ...], int], int] = {}
    returns = []

    def update(s, a, r, s2, last):
        target = r if last else r + config.gamma * max(q[s2])
        rate = alpha
        if config.alpha_visits_power is not None:
            n = visits.get((s, a), 0)
            rate = (1.0 + n) ** -config.alpha_visits_power
            visits[(s, a)] = n + 1
        q[s][a] += rate * (target - q[s][a])

    for _ in range(config.episodes):
        if config.decay_before:
            alpha = max(alpha * alpha_decay, config.alpha_min)
            eps = max(eps * eps_decay, config.epsilon_min)
        window = (world.start,) * tau
        q.setdefault(window, [upper * steps] * n_actions)
        total = 0.0
        trail = []
        for step in range(steps):
            row = q[window]
            if rng.random() > eps:  # greedy
                best = max(row)
                ties = [a for a in range(n_actions) if row[a] == best]
                if config.ties == "random" and len(ties) > 1:
                    a = ties[int(rng.random() * len(ties))]
                else:
                    a = ties[0]
            else:  # explore: among the untried actions first
                zeros = [a for a in range(n_actions) if row[a] == 0.0]
                untried = config.explore == "untried-first" and zeros
                pool = zeros if untried else list(range(n_actions))
                a = pool[int(rng.random() * len(pool))]
            node = successor(world, window[-1], a, rng.random())
            nxt = (*window[1:], node)
            q.setdefault(nxt, [upper * steps] * n_actions)
            r = window_reward(world, f, problem, delta, beta, config.rewards, bounds, nxt)
            total += r
            last = step == steps - 1 and not config.bootstrap_last
            trail.append((window, a, r, nxt, last))
            if not config.backward:
                update(window, a, r, nxt, last)
            window = nxt
        if config.backward:
            for args in reversed(trail):
                update(*args)
        returns.append(total)
        if not config.decay_before:
            alpha = max(alpha * alpha_decay, config.alpha_min)
            eps = max(eps * eps_decay, config.epsilon_min)
    return q, returns


def window_code(window: tuple[int, ...], n_nodes: int) -> int:
    """The kernels' code of a window: its nodes packed into bits(n - 1) bits each."""
    bits = max(1, (n_nodes - 1).bit_length())
    code = 0
    for node in window:
        code = (code << bits) | node
    return code


def reachable_windows(world: World, length: int) -> set[tuple[int, ...]]:
    """Windows of `length` nodes reachable from s0 s0 ... s0, by brute force over tuples."""
    start = (world.start,) * length
    seen, frontier = {start}, [start]
    while frontier:
        new = []
        for w in frontier:
            for nxt in {int(j) for j in world.successors[w[-1]].ravel() if j >= 0}:
                v = (*w[1:], nxt)
                if v not in seen:
                    seen.add(v)
                    new.append(v)
        frontier = new
    return seen


def rho_bounds(world: World, f) -> tuple[float, float]:
    """The range of phi's rho over the reachable windows of hrz(phi) nodes."""
    values = []
    for w in reachable_windows(world, f.require_fragment().hrz_inner):
        trace = {s: world.labels[list(w), j] for j, s in enumerate(world.signals)}
        values.append(stlc.robustness(f.require_fragment().inner_expanded, trace))
    finite = [v for v in values if math.isfinite(v)]
    return (min(finite), max(finite)) if finite else (0.0, 0.0)
