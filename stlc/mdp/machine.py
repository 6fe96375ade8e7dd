"""The minimal window machine of phi, built from phi itself: no window is ever enumerated.

The product state needs the past only for what it still means for phi's verdicts on the windows
to come. This module builds that memory by progression: phi is compiled into its sub-formulas,
children first, and the machine reads the stream one node at a time. After a sample, every
sub-formula psi has produced its value at one more instant (its lag behind the stream is
hrz(psi) - 1), and the machine's state is the least each operator must remember to produce the
next values:

- `F[a,b) chi` / `G[a,b) chi`: the monotone staircase of chi's last b - a values (the entries
  that can still be the max, or the min, of a window to come) with their ages: under Problem 1
  (values +-1) "how long since chi last held"; under Problem 2 the running max/min that the
  pending windows need;
- a Boolean operator whose operands lag differently: the recent values of the faster operand;
- `l U[a,b) r`: the last b aligned (l, r) pairs (exact, and small for the usual windows).

The leaves (comparisons, atoms, constants) are evaluated once per world node by stlc's
semantics; a node is then just the vector of its leaf values (its letter), so nodes with the
same labels share transitions. Only the states reachable from the padded start (the stream
holds s0 before it begins: Remark 1's padding) are built, breadth-first over the world graph as
(machine state, node) pairs, and these are then minimised by Moore partition refinement
(stlc.mdp.quotient): the result is the unique minimal machine, the same classes as minimising
every window of hrz(phi) - 1 nodes would give, at the cost of the reachable pairs only.
Every value is produced by min, max and negation of leaf values, so it is the same float the
offline semantics computes on the same window.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stlc._arrays import Array, IntArray
from stlc.errors import StlcError
from stlc.limits import memory_limit
from stlc.mdp.machine_program import (
    CodeSet,
    Store,
    compile_program,
    free_summary,
    saturated,
    state_limit,
)
from stlc.mdp.quotient import WindowQuotient, quotient_of, successor_table
from stlc.semantics.robustness import rho_signal, sat_signal
from stlc.syntax import ast as A
from stlc.worlds.world import World

#: Bytes a reachable (machine state, node) pair costs while the machine is built and minimised
#: (its successors, outputs and the refinement's arrays), for the memory budget; the state
#: rows (stlc.mdp.machine_program.Store) are per machine state, fewer.
PAIR_BYTES = 400
#: The most (state, node) pairs built: beyond it (rho of many distinct values remembered over
#: long windows) its product state would not fit a dynamic program anyway.
MAX_PAIRS = 250_000


class MachineTooLarge(StlcError):
    """phi's window machine on a world has more reachable states than stlc builds."""


#: The operators that remember something of their own (b = 0: a past operator without bound).
STATEFUL = ("F", "G", "U", "O", "H", "S")


@dataclass(frozen=True)
class _Op:
    """One sub-formula of phi, compiled: its kind, children (indices), lag and parameters."""

    kind: str  # leaf, not, and, or, implies, iff, F, G, U
    kids: tuple[int, ...]
    lag: int
    a: int = 0
    b: int = 0
    leaf: int = -1  # index into the letter's values (leaves)
    slot: int = -1  # the first of this operator's state components
    delays: tuple[int, ...] = ()  # per child: how many steps it is ahead of the operator's input


def _compile(phi: A.Formula, whole: bool = False) -> tuple[list[_Op], list[A.Formula]]:
    """phi's distinct sub-formulas as operators, children first, and its leaves (`whole`:
    every sub-formula free of temporal operators is one leaf, evaluated by stlc's semantics)."""
    ops: list[_Op] = []
    leaves: list[A.Formula] = []
    index: dict[A.Formula, int] = {}
    slots = 0
    stack: list[tuple[A.Formula, bool]] = [(phi, False)]
    while stack:
        node, ready = stack.pop()
        if node in index:
            continue
        kids = () if whole and _time_free(node) else _kids(node)
        if kids and not ready:
            stack.append((node, True))
            stack.extend((k, False) for k in reversed(kids) if k not in index)
            continue
        if not kids:
            leaves.append(node)
            op = _Op("leaf", (), 0, leaf=len(leaves) - 1)
        else:
            ks = tuple(index[k] for k in kids)
            lags = [ops[k].lag for k in ks]
            base = max(lags)
            kind, a, b = _kind(node)
            lag = base + (b - 1 if kind in ("F", "G", "U") else 0)
            delays = tuple(base - x for x in lags) if len(ks) > 1 else (0,)
            n_slots = sum(1 for d in delays if d > 0) + (1 if kind in STATEFUL else 0)
            op = _Op(kind, ks, lag, a, b, slot=slots, delays=delays)
            slots += n_slots
        index[node] = len(ops)
        ops.append(op)
    return ops, leaves


_TEMPORAL = (A.Eventually, A.Always, A.Until, A.Once, A.Historically, A.Since)


def _time_free(node: A.Formula) -> bool:
    return not any(isinstance(x, _TEMPORAL) for x in A.walk(node))


def _kids(node: A.Formula) -> tuple[A.Formula, ...]:
    if isinstance(node, A.And | A.Or):
        return tuple(A.operands(node))
    if isinstance(node, A.Const | A.Atom | A.Compare):
        return ()
    return A.children(node)


def _kind(node: A.Formula) -> tuple[str, int, int]:
    match node:
        case A.Not():
            return "not", 0, 0
        case A.And():
            return "and", 0, 0
        case A.Or():
            return "or", 0, 0
        case A.Implies():
            return "implies", 0, 0
        case A.Iff():
            return "iff", 0, 0
        case A.Eventually(interval=i):
            return "F", i.start, i.end
        case A.Always(interval=i):
            return "G", i.start, i.end
        case A.Until(interval=i):
            return "U", i.start, i.end
        case A.Once(interval=i):
            return ("O", i.start, i.end) if i is not None else ("O", 0, 0)
        case A.Historically(interval=i):
            return ("H", i.start, i.end) if i is not None else ("H", 0, 0)
        case A.Since(interval=i):
            return ("S", i.start, i.end) if i is not None else ("S", 0, 0)
    raise TypeError(f"the window machine has no operator for {type(node).__name__}")


def leaf_values(world: World, leaves: list[A.Formula], boolean: bool) -> Array:
    """(n_nodes, n_leaves): every leaf's value at every world node, by stlc's semantics
    (+-1 under the Boolean semantics, constants included)."""
    cols = {s: world.labels[:, j].reshape(-1, 1) for j, s in enumerate(world.signals)}
    out = np.empty((world.n_nodes, len(leaves)))
    for j, leaf in enumerate(leaves):
        if boolean:
            out[:, j] = np.where(sat_signal(leaf, cols, (world.n_nodes, 1))[:, 0], 1.0, -1.0)
        else:
            out[:, j] = rho_signal(leaf, cols, (world.n_nodes, 1))[:, 0]
    return out


@dataclass(frozen=True, eq=False)
class FormulaMachine:
    """phi's minimal window machine over a world, and phi's distinct values."""

    quotient: WindowQuotient
    values: Array  # (V,) phi's distinct values on the windows the world can produce, ascending
    pairs: int  # reachable (machine state, node) pairs before minimisation
    states: int  # distinct machine states among them (layered by sample: per sample, summed)


def formula_machine(
    world: World, phi: A.Formula, boolean: bool, max_pairs: int | None = None
) -> FormulaMachine:
    """The minimal machine whose input is the next node and whose output is phi's value (rho,
    or +-1 under `boolean`) on the window of hrz(phi) nodes that node completes.

    The (machine state, node) pairs reachable from the start are found breadth-first in numpy;
    the compiled step (stlc.mdp.machine_kernel) runs once per distinct (state, letter) pair met."""
    ops, leaves = _compile(phi)
    program = compile_program(ops)
    rows, letter_of = np.unique(leaf_values(world, leaves, boolean), axis=0, return_inverse=True)
    letter_of = letter_of.reshape(-1).astype(np.int64)
    letters = np.ascontiguousarray(rows, dtype=np.float64)
    n_letters = len(letters)
    table, _ = successor_table(world)  # (N, D), -1 padded
    valid = table >= 0
    succ_letter = np.where(valid, letter_of[np.maximum(table, 0)], -1)
    limit = max_pairs if max_pairs is not None else min(memory_limit() // PAIR_BYTES, MAX_PAIRS)
    width = max(program.cells, 1)
    most = state_limit(width, limit)
    store = Store(width, most)  # each new state: stop at the limit
    summary, no_cuts = free_summary(width), np.zeros((0, 5), dtype=np.int64)

    def advance(src: Array | None, zs: IntArray, ls: IntArray) -> tuple[IntArray, Array]:
        done = store.advance(program, src, zs, ls, letters, 0, no_cuts, summary)
        if done is None:  # the store is full: `most` machine states, within `limit` or not
            raise _too_large(limit, store.size, boolean, n_letters, most if most < limit else 0)
        return done

    # the memo of steps, as growing arrays indexed by state * n_letters + letter
    step_next = np.full(0, -1, dtype=np.int64)
    step_out = np.full(0, np.nan)

    def steps(keys: IntArray) -> None:
        """Fill the memo for (state, letter) keys not yet stepped."""
        nonlocal step_next, step_out
        need = store.size * n_letters
        if step_next.size < need:
            grow = max(need, 2 * step_next.size)
            step_next = np.concatenate([step_next, np.full(grow - step_next.size, -1)])
            step_out = np.concatenate([step_out, np.full(grow - step_out.size, np.nan)])
        todo = keys[step_next[keys] < 0]
        step_next[todo], step_out[todo] = advance(None, todo // n_letters, todo % n_letters)

    start_letter = int(letter_of[world.start])
    first = saturated(program, letters[start_letter], width)[None, :]
    ids, outs = advance(first, np.zeros(1, dtype=np.int64), np.array([start_letter]))
    z0, start_value = int(ids[0]), float(outs[0])
    n = world.n_nodes
    met = CodeSet()
    frontier = met.add(np.array([z0 * n + world.start], dtype=np.int64))  # pair = z * N + node
    while frontier.size:
        z, node = frontier // n, frontier % n
        keys = z[:, None] * n_letters + succ_letter[node]
        steps(np.unique(keys[valid[node]]))
        z2 = step_next[np.where(valid[node], keys, 0)]
        codes = np.where(valid[node], z2 * n + table[node], -1)
        frontier = met.add(codes[codes >= 0])
        if met.size > limit:
            raise _too_large(limit, store.size, boolean, n_letters)
    pair_codes = met.codes()
    # the pairs in order, the start first; their successors and outputs
    start_code = z0 * n + world.start
    order = np.concatenate([[start_code], pair_codes[pair_codes != start_code]])
    z, node = order // n, order % n
    keys = z[:, None] * n_letters + succ_letter[node]
    ok = valid[node]
    nxt_codes = np.where(ok, step_next[np.where(ok, keys, 0)] * n + table[node], -1)
    sorter = np.argsort(order)
    nxt = np.where(ok, sorter[np.searchsorted(order, nxt_codes, sorter=sorter)], -1)
    outs = np.where(ok, step_out[np.where(ok, keys, 0)], np.nan)
    values = np.unique(np.concatenate([outs[ok], [start_value]]))
    mids = np.where(ok, np.searchsorted(values, np.where(ok, outs, 0.0)) + 1, -1)
    quotient = quotient_of(
        world,
        node.astype(np.int64),
        mids.astype(np.int64),
        nxt.astype(np.int64),
        start=0,
        start_mid=int(np.searchsorted(values, start_value)) + 1,
    )
    return FormulaMachine(quotient, values, int(order.size), store.size)


def _too_large(
    limit: int, states: int, boolean: bool, letters: int, store: int = 0
) -> MachineTooLarge:
    """`limit` pairs passed, or (`store` > 0) the `store` machine states 1/4 of the memory
    budget holds."""
    values = f"{'+-1' if boolean else 'rho'} values over {letters} distinct labellings"
    what = (
        f"more than {store} machine states (1/4 of STLC_MAX_MEMORY; {values})"
        if store
        else f"more than {limit} reachable (state, node) pairs ({states} machine states so "
        f"far, {values})"
    )
    return MachineTooLarge(
        f"phi's window machine on this world has {what}",
        hint="Problem 1 (Boolean values) keeps the machine small; for Problem 2 use a world "
        "with fewer distinct labels or a shorter hrz(phi)"
        + ("; or raise STLC_MAX_MEMORY, e.g. STLC_MAX_MEMORY=16G" if store else ""),
    )


__all__ = ["MAX_PAIRS", "FormulaMachine", "MachineTooLarge", "formula_machine", "leaf_values"]
