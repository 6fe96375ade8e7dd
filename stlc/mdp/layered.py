"""The machine layered by sample (stlc.mdp.staged) as one minimal machine: its (sample, state,
node) triples, layer by layer, minimised by Moore's refinement one layer at a time from the last
(the machine is acyclic, so one backward pass is its fixed point; stlc.mdp.staged_kernel runs
each layer's pass) into the window quotient the product state moves through."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array, IntArray
from stlc.mdp import staged_kernel as K
from stlc.mdp.machine import FormulaMachine
from stlc.mdp.quotient import WindowQuotient, successor_table
from stlc.mdp.windows import node_bits
from stlc.worlds.world import World


class Layer(NamedTuple):
    """One sample's triples: their nodes, each move's step (its output: `step_out`) and the
    index of the triple it reaches in the next layer (int32, -1 where there is none)."""

    node: IntArray
    step_of: NDArray[np.int32]
    step_out: Array
    succ: NDArray[np.int32]


def assemble(
    world: World, layers: list[Layer], start_value: float, size: int, states: int
) -> FormulaMachine:
    """The layered triples as one machine (successor -1 after the last sample), minimised
    layer by layer from the last: the machine is acyclic, so one backward pass of Moore's
    refinement is its fixed point. The classes of the last layer come first."""
    read = [x.step_out[~np.isnan(x.step_out)] for x in layers]  # the others are read by no one
    values = np.unique(np.concatenate([*read, [start_value]]))
    values = values[~np.isnan(values)]
    # each step's output as a mid; 1 where no delay counts the sample (read by no one)
    step_mid = [
        np.where(np.isnan(x.step_out), 0, np.searchsorted(values, x.step_out)) + 1 for x in layers
    ]
    classes: list[NDArray[np.int32]] = [np.zeros(0, np.int32)] * len(layers)
    reps: list[IntArray] = [np.zeros(0, np.int64)] * len(layers)
    following = np.zeros(0, dtype=np.int32)
    for t in range(len(layers) - 1, -1, -1):
        x = layers[t]
        classes[t] = np.empty(x.node.size, dtype=np.int32)
        reps[t] = K.layer_classes(x.node, x.step_of, step_mid[t], x.succ, following, classes[t])
        following = classes[t]
    counts = np.array([r.size for r in reps])
    first = np.concatenate([np.cumsum(counts[::-1])[::-1][1:], [0]])  # first class per layer
    count = int(counts.sum())
    bits = node_bits(world.n_nodes)
    table, position = successor_table(world)
    trans = np.empty((count, table.shape[1]), dtype=np.int64)
    mids = np.empty((count, table.shape[1]), dtype=np.int64)
    for t, x in enumerate(layers):
        rows = slice(int(first[t]), int(first[t]) + int(counts[t]))
        after = classes[t + 1] if t + 1 < len(layers) else np.zeros(0, dtype=np.int32)
        base = int(first[t + 1]) if t + 1 < len(layers) else 0
        K.class_rows(
            reps[t], x.node, x.step_of, step_mid[t], x.succ, after, base, table, bits,
            trans[rows], mids[rows],
        )  # fmt: skip
    start_mid = 1 if np.isnan(start_value) else int(np.searchsorted(values, start_value)) + 1
    quotient = WindowQuotient(
        trans=trans,
        mids=mids,
        position=position,
        start=(int(first[0]) << bits) | world.start,
        start_mid=start_mid,
        n_windows=size,
        layered=True,
    )
    return FormulaMachine(quotient, values, size, states)


__all__ = ["Layer", "assemble"]
