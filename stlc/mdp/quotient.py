"""The product state's memory of the past, minimised: windows of h - 1 nodes up to equivalence.

The exact product state needs the last h - 1 nodes (h = hrz(phi)) only to know phi's values on
the windows still to come. Read as a machine whose input is the next node and whose output is
phi's value on the window that node completes, the windows are its states, and two of them are
equivalent when they end at the same node (so they move alike) and every input sequence gives
the same outputs. The coarsest such partition is the smallest exact memory; it is found by
partition refinement (Moore's algorithm): split by (node, outputs), then by the classes of the
successors, until nothing splits. The classes replace the windows in the product state of the
learner and of the dynamic program, with the same values, on far fewer states: on a 5 x 5 grid
with the delivery spec of the README, 5173 windows of 4 nodes fall into 26 classes for Boolean
satisfaction and 572 for robustness.

A class is coded (class index << b) | its node, b = bits per node, so that the node the world
moves from is the code's low bits, as it is for a window.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import IntArray
from stlc.limits import check_memory
from stlc.mdp.windows import PhiWindows, neighbours, node_bits
from stlc.worlds.world import World


@dataclass(frozen=True, eq=False)
class WindowQuotient:
    """The minimal machine of phi's windows over a world."""

    trans: IntArray  # (C, D): the class code after the j-th successor of the class's node
    mids: IntArray  # (C, D): phi's value (as id + 1) on the window that move completes
    position: IntArray  # (N, N): j of node x among the successors of node u, -1 if none
    start: int  # the class code of s0 s0 ... s0
    start_mid: int  # phi's value on the h-window s0 ... s0, as id + 1
    n_windows: int  # the windows of max(h - 1, 1) nodes that were minimised
    layered: bool = False  # n_windows counts (sample, state, node) triples (stlc.mdp.layered)

    @property
    def n_classes(self) -> int:
        return int(self.trans.shape[0])

    @property
    def code_bits(self) -> int:
        """Bits of a class code."""
        return max(1, (self.n_classes - 1).bit_length()) + node_bits(self.position.shape[0])


def minimise(world: World, windows: PhiWindows) -> WindowQuotient:
    """The classes of the reachable windows of max(h - 1, 1) nodes, h = windows.length: the
    window construction, kept as the oracle the formula machine (stlc.mdp.machine) is tested
    against."""
    h, n = windows.length, world.n_nodes
    bits = node_bits(n)
    node_mask = (1 << bits) - 1
    length = max(h - 1, 1)
    keep_h = (1 << (bits * (h - 1))) - 1  # the last h - 1 nodes of a state
    keep_s = (1 << (bits * (length - 1))) - 1  # the last length - 1 nodes of a state
    states = np.unique(windows.codes >> bits) if h > 1 else windows.codes
    table, _ = successor_table(world)
    node = states & node_mask
    succ = table[node]  # (S, D)
    check_memory(
        f"minimising {states.size} windows of {length} nodes",
        states.size * (2 * succ.shape[1] + 1) * 8 * 4,
        "use a smaller world or a formula with a shorter hrz(phi)",
    )
    valid = succ >= 0
    x = np.maximum(succ, 0)
    hcode = ((states[:, None] & keep_h) << bits) | x
    ids = windows.ids[np.minimum(np.searchsorted(windows.codes, hcode), windows.count - 1)]
    mids = np.where(valid, ids + 1, -1)
    nxt = np.searchsorted(states, ((states[:, None] & keep_s) << bits) | x)
    nxt = np.where(valid, np.minimum(nxt, states.size - 1), -1)
    start_state = 0
    for _ in range(length):
        start_state = (start_state << bits) | world.start
    start_h = 0
    for _ in range(h):
        start_h = (start_h << bits) | world.start
    return quotient_of(
        world,
        node,
        mids,
        nxt,
        start=int(np.searchsorted(states, start_state)),
        start_mid=int(windows.ids[np.searchsorted(windows.codes, start_h)]) + 1,
    )


def successor_table(world: World) -> tuple[IntArray, IntArray]:
    """The distinct successors of each node under any action, padded with -1: (N, D), and
    `position` (N, N): j of node x among the successors of node u, -1 if none."""
    nbrs = neighbours(world)
    n = world.n_nodes
    width = max(int(max(len(x) for x in nbrs)), 1)
    check_memory(
        f"the successor tables of a world of {n} nodes", n * (n + width) * 8, "use a smaller world"
    )
    table = np.full((n, width), -1, dtype=np.int64)
    position = np.full((n, n), -1, dtype=np.int64)
    for u, row in enumerate(nbrs):
        table[u, : row.size] = row
        position[u, row] = np.arange(row.size)
    return table, position


def quotient_of(
    world: World,
    node: IntArray,
    mids: IntArray,
    nxt: IntArray,
    start: int,
    start_mid: int,
    classes: IntArray | None = None,
) -> WindowQuotient:
    """The minimal machine of a machine given by its states' nodes (S,), the outputs (S, D) as
    mids and the successor states (S, D) of the j-th successor of each state's node (-1 where
    the node has fewer), `start` the start state and `start_mid` phi's value on s0 ... s0;
    `classes` (S,): the states' classes 0..C-1 where the caller has found them."""
    bits = node_bits(world.n_nodes)
    _, position = successor_table(world)
    if classes is None:
        classes = _refine(node, mids, nxt)
    count = int(classes.max()) + 1
    first = np.full(count, -1, dtype=np.int64)  # a representative state of each class
    first[classes[::-1]] = np.arange(node.size)[::-1]
    code = (np.arange(count, dtype=np.int64) << bits) | node[first]
    rep_next = nxt[first]
    trans = np.where(rep_next >= 0, code[classes[np.maximum(rep_next, 0)]], -1)
    return WindowQuotient(
        trans=trans,
        mids=mids[first],
        position=position,
        start=int(code[classes[start]]),
        start_mid=start_mid,
        n_windows=int(node.size),
    )


def _refine(node: IntArray, mids: IntArray, nxt: IntArray) -> IntArray:
    """The coarsest partition of the states that separates different nodes and outputs and is
    stable under the successor map (class ids 0..C-1)."""
    classes = relabel(np.column_stack([node, mids]))
    while True:
        successor_class = np.where(nxt >= 0, classes[np.maximum(nxt, 0)], -1)
        refined = relabel(np.column_stack([classes, successor_class]))
        if refined.max() == classes.max():
            return refined
        classes = refined


def relabel(rows: IntArray) -> IntArray:
    """Class ids 0..C-1 of the distinct rows, folded in column by column as 1-D int64 keys
    (a 1-D unique per column is much faster than a unique over rows)."""
    key = np.zeros(rows.shape[0], dtype=np.int64)
    for column in rows.T:
        base = int(column.max()) + 2  # values are >= -1
        _, key = np.unique(key * base + (column + 1), return_inverse=True)
        key = key.reshape(-1).astype(np.int64)
    return key


def best_case(quotient: WindowQuotient, counted: NDArray[np.bool_], maximum: bool) -> IntArray:
    """best[k, c]: over every path of the graph from class c after sample k, the best (largest)
    max (F, `maximum`) or min (G) of phi's values, as mids, on the windows completed at samples
    k + 1.. that count (`counted[e]`: the window ending at e counts for some delay). It uses
    the graph, never a probability, and bounds the objective: the optimistic learner's prior."""
    last = counted.shape[0] - 1
    n = quotient.n_classes
    bits = quotient.code_bits - max(1, (n - 1).bit_length())
    none = -1 if maximum else np.iinfo(np.int64).max
    best = np.full((last + 1, n), none, dtype=np.int64)
    valid = quotient.trans >= 0
    nxt = np.where(valid, quotient.trans >> bits, 0)
    for k in range(last - 1, -1, -1):
        here = quotient.mids if counted[k + 1] else np.full_like(quotient.mids, none)
        later = best[k + 1][nxt]
        joined = np.maximum(here, later) if maximum else np.minimum(here, later)
        best[k] = np.where(valid, joined, -1).max(axis=1)
    return best
