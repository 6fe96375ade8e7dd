"""phi on every window of h = hrz(phi) nodes a world can produce, computed once.

A window of L nodes is coded by packing its nodes into b = bits(N - 1) bits each (N world
nodes, oldest node most significant), so that appending a node is ((code & mask) << b) | node.
The windows reachable from the padded start s0 s0 ... s0 are found breadth-first over the
world's transition graph; phi's value on each (its rho, or +-1 for satisfaction) comes from
stlc's semantics in vectorised blocks. Every window-based quantity of learning follows from
these values: the tau-reward of a window of h + delta nodes is a function of the values of its
delta + 1 sub-windows, and the product state's M_0..M_delta are running maxima or minima of
them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stlc._arrays import Array, IntArray
from stlc.errors import ConfigError
from stlc.limits import check_memory
from stlc.semantics.robustness import rho_signal, sat_signal
from stlc.syntax import ast as A
from stlc.worlds.world import World

#: Window codes are int64: a code may use at most this many bits.
MAX_BITS = 62
#: Windows evaluated per vectorised call.
BLOCK = 1 << 15


@dataclass(frozen=True, eq=False)
class PhiWindows:
    """The reachable windows of h nodes and phi's value on each, as ids into `values`."""

    length: int
    codes: IntArray  # (S,) sorted window codes
    ids: IntArray  # (S,) index into `values` of phi's value on each window
    values: Array  # (V,) phi's distinct values, ascending

    @property
    def count(self) -> int:
        return int(self.codes.shape[0])


def node_bits(n_nodes: int) -> int:
    """Bits per node in a window code."""
    return max(1, (n_nodes - 1).bit_length())


def code_bits(n_nodes: int, length: int, what: str = "windows") -> int:
    """Bits of a window code of `length` nodes, refused when they would not fit an int64."""
    bits = node_bits(n_nodes) * length
    if bits > MAX_BITS:
        raise ConfigError(
            f"{what} of {length} nodes over a world of {n_nodes} nodes need {bits}-bit codes, "
            f"more than the {MAX_BITS} an int64 holds",
            hint="use a smaller world, a shorter horizon hrz(phi) or a smaller delta",
        )
    return bits


def neighbours(world: World) -> list[IntArray]:
    """For each node, the nodes it can reach in one step under some action."""
    succ = world.successors.reshape(world.n_nodes, -1)
    return [np.unique(row[row >= 0]) for row in succ]


def reachable_windows(world: World, length: int) -> IntArray:
    """Sorted codes of the windows of `length` nodes reachable from s0 s0 ... s0."""
    bits = node_bits(world.n_nodes)
    keep = (1 << (code_bits(world.n_nodes, length) - bits)) - 1
    start = 0
    for _ in range(length):
        start = (start << bits) | world.start
    nbrs = neighbours(world)
    degree = np.array([len(x) for x in nbrs])
    flat = np.concatenate(nbrs)
    offsets = np.concatenate([[0], np.cumsum(degree)])
    seen = np.array([start], dtype=np.int64)
    frontier = seen
    while frontier.size:
        last = frontier & ((1 << bits) - 1)
        counts = degree[last]
        check_memory(  # the candidates of the next layer and their sorting
            f"enumerating the windows of {length} nodes (over {seen.size} found so far)",
            (int(counts.sum()) + seen.size) * 8 * 6,
            "use a smaller world or a formula with a shorter hrz(phi)",
        )
        base = np.repeat((frontier & keep) << bits, counts)
        index = np.repeat(offsets[last], counts) + _ranges(counts)
        new = np.unique(base | flat[index])
        new = new[~np.isin(new, seen, assume_unique=True)]
        seen = np.union1d(seen, new)
        frontier = new
    return seen


def _ranges(counts: IntArray) -> IntArray:
    """0..c-1 for each count c, concatenated."""
    total = int(counts.sum())
    starts = np.repeat(np.cumsum(counts) - counts, counts)
    out: IntArray = np.arange(total) - starts
    return out


def digits(codes: IntArray, n_nodes: int, length: int) -> IntArray:
    """The nodes of each window, oldest first: shape (S, length)."""
    bits = node_bits(n_nodes)
    mask = (1 << bits) - 1
    cols = [(codes >> (bits * (length - 1 - i))) & mask for i in range(length)]
    return np.stack(cols, axis=1).astype(np.int64)


def encode(nodes: IntArray, n_nodes: int) -> IntArray:
    """The codes of windows given as nodes, oldest first: shape (S, L) -> (S,)."""
    bits = node_bits(n_nodes)
    code = np.zeros(nodes.shape[0], dtype=np.int64)
    for i in range(nodes.shape[1]):
        code = (code << bits) | nodes[:, i]
    return code


def phi_windows(
    world: World, inner: A.Formula, signals: tuple[str, ...], h: int, boolean: bool
) -> PhiWindows:
    """phi's value (rho, or +-1 where it holds / fails) on every reachable window of h nodes."""
    codes = reachable_windows(world, h)
    columns = [world.signals.index(s) for s in signals]
    labels = world.labels[:, columns]
    out = np.empty(codes.shape[0])
    for start in range(0, codes.shape[0], BLOCK):
        nodes = digits(codes[start : start + BLOCK], world.n_nodes, h)
        batch = labels[nodes]
        cols = {name: batch[:, :, j] for j, name in enumerate(signals)}
        if boolean:
            sat = sat_signal(inner, cols, nodes.shape)[:, 0]
            out[start : start + len(nodes)] = np.where(sat, 1.0, -1.0)
        else:
            out[start : start + len(nodes)] = rho_signal(inner, cols, nodes.shape)[:, 0]
    values, ids = np.unique(out, return_inverse=True)
    return PhiWindows(length=h, codes=codes, ids=ids.reshape(-1).astype(np.int64), values=values)
