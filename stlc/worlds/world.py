"""A world: a networkx graph of locations labelled with signal values, with a move per action.

Nodes carry a `labels` dict (signal -> value); an edge (u, v, action=a) says that executing a
at u leads to v. An action without an edge leaves the agent where it is. With a slip model the
successor distribution of every (node, intended action) follows; it is kept as successor lists
(at most K successors per node and action) and their cumulative probabilities, and
`sample_successor` is the one sampler that the Gymnasium environment, the learner and the
rollouts all draw from.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import networkx as nx
import numpy as np
from numba import njit
from numpy.typing import NDArray

from stlc.errors import ConfigError
from stlc.limits import check_memory
from stlc.worlds.slip import SlipModel


@dataclass(frozen=True, eq=False)
class World:
    """A finite world with known transition probabilities (read only by exact methods)."""

    nodes: tuple[Hashable, ...]
    actions: tuple[str, ...]
    start: int
    signals: tuple[str, ...]
    labels: NDArray[np.float64]  # (n_nodes, n_signals)
    moves: NDArray[np.int64]  # (n_nodes, n_actions): node reached by executing each action
    successors: NDArray[np.int64]  # (n_nodes, n_actions, K), padded with -1
    probabilities: NDArray[np.float64]  # (n_nodes, n_actions, K), 0 where padded
    cumulative: NDArray[np.float64]  # (n_nodes, n_actions, K): running sums of probabilities

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    @property
    def n_actions(self) -> int:
        return len(self.actions)

    def trace(self, path: NDArray[np.int64]) -> dict[str, NDArray[np.float64]]:
        """The signals along node-index paths of shape (..., T+1)."""
        return {s: self.labels[path, j] for j, s in enumerate(self.signals)}

    def step(self, node: int, action: int, u: float) -> int:
        """The successor of `node` under `action` for a uniform draw u in [0, 1)."""
        return int(sample_successor(self.successors, self.cumulative, node, action, u))


@njit(cache=True, inline="always")
def sample_successor(succ, cum, node, a, u):  # type: ignore[no-untyped-def]
    """The first successor whose cumulative probability exceeds u times the total."""
    last = cum.shape[2] - 1
    x = u * cum[node, a, last]
    j = 0
    while j < last and succ[node, a, j + 1] >= 0 and x >= cum[node, a, j]:
        j += 1
    return succ[node, a, j]


#: Bytes a networkx node with its ~9 labelled edges takes, for the size estimate.
GRAPH_BYTES_PER_NODE = 8 << 10


def check_world_size(n_nodes: int, n_actions: int) -> None:
    """Refuse a world whose graph and tables would not fit the memory budget."""
    tables = n_nodes * n_actions * n_actions * 24  # successors, probabilities, cumulative
    need = n_nodes * GRAPH_BYTES_PER_NODE + tables
    check_memory(f"a world of {n_nodes} nodes", need, "use a smaller world")


def world_from_graph(
    graph: nx.MultiDiGraph, start: Hashable, actions: Sequence[str], slip: SlipModel
) -> World:
    """Build a World from a graph whose nodes carry `labels` and whose edges carry `action`."""
    nodes = tuple(graph.nodes)
    if not nodes:
        raise ConfigError("the world graph has no nodes")
    check_world_size(len(nodes), len(actions))
    index = {n: i for i, n in enumerate(nodes)}
    if start not in index:
        raise ConfigError(f"the start {start!r} is not a node of the world")
    if tuple(slip.actions) != tuple(actions):
        raise ConfigError("the slip model and the world have different actions")
    labels0 = graph.nodes[nodes[0]].get("labels")
    if not isinstance(labels0, dict) or not labels0:
        raise ConfigError(f"node {nodes[0]!r} has no 'labels' dict of signal values")
    signals = tuple(sorted(labels0))
    labels = np.empty((len(nodes), len(signals)))
    for i, n in enumerate(nodes):
        lab = graph.nodes[n].get("labels")
        if not isinstance(lab, dict) or set(lab) != set(signals):
            raise ConfigError(f"node {n!r} must label the signals {list(signals)}, got {lab!r}")
        labels[i] = [float(lab[s]) for s in signals]
    if not np.all(np.isfinite(labels)):
        raise ConfigError("world labels must be finite numbers")
    action_index = {a: k for k, a in enumerate(actions)}
    moves = np.tile(np.arange(len(nodes))[:, None], (1, len(actions)))
    for u, v, data in graph.edges(data=True):
        a = data.get("action")
        if a not in action_index:
            raise ConfigError(f"edge {u!r} -> {v!r} has an unknown action {a!r}")
        moves[index[u], action_index[a]] = index[v]
    successors, probabilities = _successor_lists(moves, slip.matrix)
    return World(
        nodes=nodes,
        actions=tuple(actions),
        start=index[start],
        signals=signals,
        labels=labels,
        moves=moves,
        successors=successors,
        probabilities=probabilities,
        cumulative=np.cumsum(probabilities, axis=2),
    )


def _successor_lists(
    moves: NDArray[np.int64], slip: NDArray[np.float64]
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """For each node and intended action a, the distinct nodes reached by the executed
    actions b (slip[a, b] > 0) with their summed probabilities, in ascending node order."""
    n, n_actions = moves.shape
    succ = np.full((n, n_actions, n_actions), -1, dtype=np.int64)
    prob = np.zeros((n, n_actions, n_actions))
    width = 1
    for a in range(n_actions):
        for b in np.flatnonzero(slip[a] > 0):
            target = moves[:, b]
            slot = np.zeros(n, dtype=np.int64)  # where target goes in each node's list
            found = np.zeros(n, dtype=bool)
            for j in range(width):
                hit = ~found & (succ[:, a, j] == target)
                slot[hit], found[hit] = j, True
            free = (succ[:, a, :] < 0).argmax(axis=1)
            slot[~found] = free[~found]
            rows = np.arange(n)
            succ[rows, a, slot] = target
            prob[rows, a, slot] += slip[a, b]
            width = max(width, int(slot.max()) + 1)
    succ, prob = succ[:, :, :width], prob[:, :, :width]
    order = np.argsort(np.where(succ < 0, n, succ), axis=2, kind="stable")
    return np.take_along_axis(succ, order, axis=2), np.take_along_axis(prob, order, axis=2)
