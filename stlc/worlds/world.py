"""A world: a networkx graph of locations labelled with signal values, with a move per action.

Nodes carry a `labels` dict (signal -> value); an edge (u, v, action=a) says that executing a
at u leads to v. An action without an edge leaves the agent where it is. With a slip model the
transition probabilities P[s, a, s'] follow; they are precomputed as dense arrays and as
successor lists (at most K successors per state and action).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import networkx as nx
import numpy as np
from numpy.typing import NDArray

from stlc.errors import ConfigError
from stlc.worlds.slip import SlipModel


@dataclass(frozen=True, eq=False)
class World:
    """A finite world with known transition probabilities (read only by exact methods)."""

    graph: nx.MultiDiGraph
    nodes: tuple[Hashable, ...]
    actions: tuple[str, ...]
    start: int
    signals: tuple[str, ...]
    labels: NDArray[np.float64]  # (n_nodes, n_signals)
    moves: NDArray[np.int64]  # (n_nodes, n_actions): node reached by executing each action
    slip: SlipModel
    transition: NDArray[np.float64]  # (n_nodes, n_actions, n_nodes)
    successors: NDArray[np.int64]  # (n_nodes, n_actions, K), padded with -1
    probabilities: NDArray[np.float64]  # (n_nodes, n_actions, K), 0 where padded

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    @property
    def n_actions(self) -> int:
        return len(self.actions)

    def signal_ranges(self) -> dict[str, tuple[float, float]]:
        return {
            s: (float(self.labels[:, j].min()), float(self.labels[:, j].max()))
            for j, s in enumerate(self.signals)
        }

    def trace(self, path: NDArray[np.int64]) -> dict[str, NDArray[np.float64]]:
        """The signals along node-index paths of shape (..., T+1)."""
        return {s: self.labels[path, j] for j, s in enumerate(self.signals)}


def world_from_graph(
    graph: nx.MultiDiGraph, start: Hashable, actions: Sequence[str], slip: SlipModel
) -> World:
    """Build a World from a graph whose nodes carry `labels` and whose edges carry `action`."""
    nodes = tuple(graph.nodes)
    if not nodes:
        raise ConfigError("the world graph has no nodes")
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
    transition = np.zeros((len(nodes), len(actions), len(nodes)))
    for b in range(len(actions)):  # executing b from every node, for every intended a
        for a in range(len(actions)):
            transition[np.arange(len(nodes)), a, moves[:, b]] += slip.matrix[a, b]
    successors, probabilities = _successor_lists(transition)
    return World(
        graph=graph,
        nodes=nodes,
        actions=tuple(actions),
        start=index[start],
        signals=signals,
        labels=labels,
        moves=moves,
        slip=slip,
        transition=transition,
        successors=successors,
        probabilities=probabilities,
    )


def _successor_lists(
    transition: NDArray[np.float64],
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    support = transition > 0
    k = int(support.sum(axis=2).max())
    order = np.argsort(~support, axis=2, kind="stable")[:, :, :k]
    probs = np.take_along_axis(transition, order, axis=2)
    succ = np.where(probs > 0, order, -1)
    return succ.astype(np.int64), np.where(probs > 0, probs, 0.0)
