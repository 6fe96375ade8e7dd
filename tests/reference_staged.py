"""The machine layered by sample as stlc built it before its construction was compiled: numpy
sorting of the triples' codes, one store of every sample's machine states, and Moore's
refinement by numpy's unique per layer. Kept as a reference the compiled construction
(stlc.mdp.staged) is checked against: the same classes, bit-identical optima."""

from __future__ import annotations

import numpy as np

from stlc._arrays import Array, IntArray
from stlc.compiler.exact import ExactObjective
from stlc.limits import memory_limit
from stlc.mdp.machine import PAIR_BYTES, FormulaMachine, MachineTooLarge, leaf_values
from stlc.mdp.machine_program import Store, compile_program, saturated, state_limit
from stlc.mdp.quotient import quotient_of, relabel, successor_table
from stlc.mdp.staged import Summary, _cuts, counted_from, staged_ops
from stlc.worlds.world import World

MAX_TRIPLES = 10**8
MAX_STATES = 10**7


def _too_large(limit: int, states: int, boolean: bool, letters: int) -> MachineTooLarge:
    return MachineTooLarge(f"more than {limit} triples or {MAX_STATES} states ({states})")


def reference_staged_machine(
    world: World, objective: ExactObjective, boolean: bool, max_triples: int | None = None
) -> FormulaMachine:
    """phi's machine for `objective`'s counted windows, layered by sample, minimised."""
    ops, leaves = staged_ops(objective)
    last = objective.last
    cuts = np.array(_cuts(ops, counted_from(objective), last), dtype=np.int64).reshape(-1, 5)
    program = compile_program(ops)
    rows, letter_of = np.unique(leaf_values(world, leaves, boolean), axis=0, return_inverse=True)
    letter_of = letter_of.reshape(-1).astype(np.int64)
    letters = np.ascontiguousarray(rows, dtype=np.float64)
    n_letters, n = len(letters), world.n_nodes
    table, _ = successor_table(world)
    valid = table >= 0
    succ_letter = np.where(valid, letter_of[np.maximum(table, 0)], -1)
    limit = max_triples or min(memory_limit() // PAIR_BYTES, MAX_TRIPLES)
    summary = Summary(objective)
    width = program.cells + summary.size
    store = Store(width, state_limit(width, MAX_STATES))
    kernel_summary = summary.kernel(program.cells)

    def advance(src: Array | None, zs: IntArray, ls: IntArray, t: int) -> tuple[IntArray, Array]:
        done = store.advance(program, src, zs, ls, letters, t, cuts, kernel_summary)
        if done is None:
            raise _too_large(limit, store.size, boolean, n_letters)
        return done

    start_letter = int(letter_of[world.start])
    first = saturated(program, letters[start_letter], width)
    first[program.cells :] = summary.identity()
    ids, outs = advance(first[None, :], np.zeros(1, dtype=np.int64), np.array([start_letter]), 0)
    start, start_value = int(ids[0]), float(outs[0])
    layers = [np.array([start * n + world.start], dtype=np.int64)]
    moves: list[tuple[np.ndarray, np.ndarray]] = []  # per layer: (next code, output) per (pair, j)
    total = 1
    for t in range(1, last + 1):
        codes = layers[-1]
        z, node = codes // n, codes % n
        ok = valid[node]
        keys = np.where(ok, z[:, None] * n_letters + succ_letter[node], -1)
        unique = np.unique(keys[ok])
        nxt_z, out = advance(None, unique // n_letters, unique % n_letters, t)
        where = np.searchsorted(unique, np.where(ok, keys, unique[0]))
        nxt_codes = np.where(ok, nxt_z[where] * n + table[node], -1)
        layer = np.unique(nxt_codes[ok])
        total += layer.size
        if total > limit:
            raise _too_large(limit, store.size, boolean, n_letters)
        moves.append((nxt_codes, np.where(ok, out[where], np.nan)))
        layers.append(layer)
    return _assemble(world, layers, moves, start_value, store.size)


def _assemble(
    world: World,
    layers: list[np.ndarray],
    moves: list[tuple[np.ndarray, np.ndarray]],
    start_value: float,
    n_states: int,
) -> FormulaMachine:
    """The layered triples as one machine (successor -1 after the last sample), minimised
    layer by layer from the last: the machine is acyclic, so one backward pass of Moore's
    refinement is its fixed point."""
    n = world.n_nodes
    width = successor_table(world)[0].shape[1]
    offsets = np.concatenate([[0], np.cumsum([x.size for x in layers])])
    size = int(offsets[-1])
    node = np.concatenate(layers) % n
    nxt = np.full((size, width), -1, dtype=np.int64)
    outs = np.full((size, width), np.nan)
    for t, (codes, out) in enumerate(moves):
        ok = codes >= 0
        rows = slice(int(offsets[t]), int(offsets[t + 1]))
        index = np.searchsorted(layers[t + 1], np.where(ok, codes, 0)) + offsets[t + 1]
        nxt[rows] = np.where(ok, index, -1)
        outs[rows] = out
    ok = nxt >= 0
    read = ok & ~np.isnan(outs)  # the outputs at samples no delay counts are read by no one
    values = np.unique(np.concatenate([outs[read], [start_value]]))
    values = values[~np.isnan(values)]
    found = np.searchsorted(values, np.where(read, outs, 0.0))
    mids = np.where(ok, np.where(read, found, 0) + 1, -1)
    classes = np.empty(size, dtype=np.int64)
    count = 0
    for t in range(len(layers) - 1, -1, -1):
        rows = slice(int(offsets[t]), int(offsets[t + 1]))
        after = np.where(ok[rows], classes[np.maximum(nxt[rows], 0)], -1)
        here = relabel(np.column_stack([node[rows], mids[rows], after]))
        classes[rows] = here + count
        count += int(here.max()) + 1
    quotient = quotient_of(
        world,
        node.astype(np.int64),
        mids.astype(np.int64),
        nxt,
        start=0,
        start_mid=1 if np.isnan(start_value) else int(np.searchsorted(values, start_value)) + 1,
        classes=classes,
    )
    return FormulaMachine(quotient, values, size, n_states)
