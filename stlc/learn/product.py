"""The product of a window chain with the exact objective's running M_0..M_delta.

A joint state is (base window state, M); k advances with every step. Enumerated layer by layer
over all actions it is a finite-horizon MDP whose terminal reward is the exact objective
(Problem 1 or 2): the `product` state option, and the model on which dynamic programming gives
the true optimum. Propagated along one policy it gives that policy's exact value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stlc.compiler.exact import ExactObjective
from stlc.learn.tables import WindowTables
from stlc.worlds.world import World

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]


def window_values(base: WindowTables, world: World, objective: ExactObjective) -> Array:
    """phi's value (rho, or +-1 for Problem 1) on the last h nodes of every base state."""
    h = objective.hrz_inner
    if base.length < h:
        raise ValueError(f"windows of {base.length} nodes cannot decide phi (hrz = {h})")
    labels = _labels(world, objective.signals)
    return objective.window_values(labels[base.windows[:, -h:]])


def _labels(world: World, signals: tuple[str, ...]) -> Array:
    from stlc.semantics.trace import require_signals

    require_signals({s: None for s in world.signals}, list(signals))
    cols = [world.signals.index(s) for s in signals]
    return world.labels[:, cols]


@dataclass(frozen=True, eq=False)
class ProductTables:
    """The joint (base state, M) MDP, all actions, layers 0..T."""

    objective: ExactObjective
    base_state: IntArray  # (J,)
    m: Array  # (J, delta + 1)
    layer: IntArray  # (J,)
    next_state: IntArray  # (J, A, K), -1 where none (and everywhere in the last layer)
    prob: Array  # (J, A, K)
    reward: Array  # (J,): the objective in the last layer, 0 before
    initial: int
    horizon: int

    @property
    def n_states(self) -> int:
        return int(self.base_state.shape[0])


def _group(rows: Array) -> tuple[Array, IntArray]:
    unique, inverse = np.unique(rows, axis=0, return_inverse=True)
    return unique, inverse.reshape(-1)


def product_tables(base: WindowTables, world: World, objective: ExactObjective) -> ProductTables:
    """Enumerate the reachable joint states under all actions."""
    v = window_values(base, world, objective)
    horizon = objective.last
    m0 = objective.initial(v[[base.initial]])
    layers_b, layers_m = [np.array([base.initial])], [m0]
    links: list[tuple[IntArray, Array]] = []
    for k in range(horizon):
        b, m = layers_b[-1], layers_m[-1]
        nb = base.next_state[b]  # (m, A, K)
        valid = nb >= 0
        safe = np.maximum(nb, 0)
        flat_m = np.repeat(m, nb.shape[1] * nb.shape[2], axis=0)
        new_m = objective.update(flat_m, v[safe.reshape(-1)], k + 1)
        rows = np.concatenate([safe.reshape(-1, 1).astype(np.float64), new_m], axis=1)
        unique, inverse = _group(rows[valid.reshape(-1)])
        nxt = np.full(nb.shape, -1, dtype=np.int64)
        nxt[valid] = inverse
        links.append((nxt, np.where(valid, base.prob[b], 0.0)))
        layers_b.append(unique[:, 0].astype(np.int64))
        layers_m.append(unique[:, 1:])
    sizes = [len(b) for b in layers_b]
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    a, k_max = base.next_state.shape[1], base.next_state.shape[2]
    next_state = np.full((offsets[-1], a, k_max), -1, dtype=np.int64)
    prob = np.zeros((offsets[-1], a, k_max))
    for k, (nxt, p) in enumerate(links):
        layer_rows = slice(offsets[k], offsets[k + 1])
        next_state[layer_rows] = np.where(nxt >= 0, nxt + offsets[k + 1], -1)
        prob[layer_rows] = p
    reward = np.zeros(offsets[-1])
    reward[offsets[-2] :] = objective.terminal(layers_m[-1])
    return ProductTables(
        objective=objective,
        base_state=np.concatenate(layers_b),
        m=np.concatenate(layers_m),
        layer=np.repeat(np.arange(horizon + 1), sizes),
        next_state=next_state,
        prob=prob,
        reward=reward,
        initial=0,
        horizon=horizon,
    )


def optimal_values(tables: ProductTables) -> tuple[Array, IntArray]:
    """Backward induction: the optimal value of every joint state and a greedy optimal policy."""
    value = tables.reward.copy()
    policy = np.zeros(tables.n_states, dtype=np.int64)
    for k in range(tables.horizon - 1, -1, -1):
        rows = np.flatnonzero(tables.layer == k)
        nxt = tables.next_state[rows]
        q = np.sum(tables.prob[rows] * value[np.maximum(nxt, 0)] * (nxt >= 0), axis=2)
        policy[rows] = np.argmax(q, axis=1)
        value[rows] = q[np.arange(len(rows)), policy[rows]]
    return value, policy


def chain_value(tables: ProductTables, policy: IntArray) -> float:
    """The exact expected terminal reward of a policy over the joint states."""
    dist = np.zeros(tables.n_states)
    dist[tables.initial] = 1.0
    for k in range(tables.horizon):
        rows = np.flatnonzero((tables.layer == k) & (dist > 0))
        a = policy[rows]
        nxt, p = tables.next_state[rows, a], tables.prob[rows, a]
        ok = nxt >= 0
        step = np.zeros(tables.n_states)
        np.add.at(step, nxt[ok], (dist[rows][:, None] * p)[ok])
        dist = step
    return float(dist @ tables.reward)


def exact_policy_value(
    base: WindowTables, world: World, objective: ExactObjective, policy: IntArray
) -> float:
    """The exact value of the objective under a deterministic policy over base states
    (the tau or tau+time tables of a learner): the distribution over (state, M) is
    propagated step by step with the known transition model; no sampling."""
    v = window_values(base, world, objective)
    b = np.array([base.initial])
    m = objective.initial(v[b])
    w = np.ones(1)
    for k in range(objective.last):
        a = policy[b]
        nb, p = base.next_state[b, a], base.prob[b, a]  # (m, K)
        ok = nb >= 0
        nb_f, p_f = nb[ok], (w[:, None] * p)[ok]
        m_f = objective.update(np.repeat(m, nb.shape[1], axis=0)[ok.reshape(-1)], v[nb_f], k + 1)
        rows = np.concatenate([nb_f[:, None].astype(np.float64), m_f], axis=1)
        unique, inverse = _group(rows)
        w = np.zeros(len(unique))
        np.add.at(w, inverse, p_f)
        b, m = unique[:, 0].astype(np.int64), unique[:, 1:]
    return float(w @ objective.terminal(m))
