"""phi's window machine for one exact objective, layered by time: what the optimum's dynamic
program of Problem 2 reads where the time-free machine (stlc.mdp.machine) is too large.

The time-free machine must be right for every window a stream can complete, at any time. The
dynamic program needs phi's value only on the windows the objective counts: those ending at
samples R..T (R the first window some delay counts, T the last sample). Knowing the sample
index t, each operator's memory can forget what no needed window can tell apart. Every
sub-formula's outputs are needed at stream times [R_op, D_op] (the root's [R, T]; an F/G over
w values needs its operand over [R_op - w + 1, D_op]; an operand d steps ahead of its Boolean
operator, d steps earlier), and an F/G staircase at time t keeps:

- no entry older than R_op - w + 1 (it is in no needed window);
- of the entries at positions >= D_op - w + 1 only the oldest, the most extreme, at the age of
  position D_op - w + 1: every needed window still to come holds all of them;

and when phi is F[0,w) chi (G) with chi free of time under the outer F (G), the union of the
windows one delay counts is every sample from the start, so the staircase is a running max
(min) since the start: `F[0,H) F[0,w) A` reads as `F[0,H+w-1) A`.

The objective's own running summary is known too: under G[0,H) it is m, the min of phi over the
windows counted so far, and a later window matters only through min(its value, m); under F[0,H)
only max(its value, l) matters, l the least M_d over the delays d that still count a window.
Every staircase (and every queue of a faster operand's values) whose path to the root passes
only min/max operators (and, or, F, G, U, O, H, S) is clamped to that level, and so is the
output: a nondecreasing map of the chain commutes with min and max, so the clamped outputs fold
into the same M_d (and the same min_d M_d) as phi's own values; entries the clamp makes equal
keep only the newest. The summary (m, or M_0..M_delta) is part of the state. The outputs at
samples no delay counts are read by no one: they are left out of phi's values. phi's
sub-formulas free of time are one leaf each, evaluated by stlc's semantics per world node.

Each reduction keeps the objective on every path, so the (sample, state, node) triples
reachable from the start, minimised layer by layer (the machine is acyclic), give the same
optimum as the time-free machine: the dynamic program sums the same values in the same order,
and stops at the same states, wherever phi's extreme value in the direction M moves (its max
under F, its min under G) is reached on a counted window, as on the tests' worlds (they check
it bit for bit against the window construction); where only an uncounted window reaches it,
the time-free machine's program sums a few more terms of the same value. A triple's class
carries its sample: a class is used at one layer only. Where the time-free machine is small,
the layered one is larger (it repeats it per sample): `optimum_machine` builds the layered one
only where the time-free one passes FREE_PAIRS.

The construction and the minimisation are compiled (stlc.mdp.staged_kernel): per layer the
distinct (machine state, letter) steps are stepped once each into that sample's store of
states, the next layer's triples and every move's successor are found by direct indexing, int32
per move, and each layer is refined in one hashed pass; only two samples' machine states are
held at a time. The budget follows the memory limit (`triple_limit`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from stlc._arrays import Array, IntArray
from stlc.compiler.exact import ExactObjective
from stlc.limits import memory_limit
from stlc.mdp import machine as M
from stlc.mdp import staged_kernel as K
from stlc.mdp.layered import Layer, assemble
from stlc.mdp.machine import (
    FormulaMachine,
    MachineTooLarge,
    _compile,
    _Op,
    formula_machine,
    leaf_values,
)
from stlc.mdp.machine_program import Store, compile_program, saturated, state_limit
from stlc.mdp.quotient import successor_table
from stlc.syntax import ast as A
from stlc.worlds.world import World

#: The most (sample, state, node) triples built (within half the memory budget, see
#: `triple_limit`): beyond them the dynamic program would take minutes.
MAX_TRIPLES = 10_000_000
#: Bytes a triple costs while the machine is built and minimised (its node, class and
#: representative), and each of its moves (its step and successor, int32, and its class's row of
#: the quotient, int64 each, at most one per triple).
TRIPLE_BYTES = 24
MOVE_BYTES = 24
#: The most triples of the layered machine `optimum_machine` tries before the time-free one
#: within FALLBACK_PAIRS (the delivery family's is faster from the 7 x 7 grid on: at 10 x 10
#: its 71 396 pairs against 3 320 077 triples); the dry run builds no more.
FIRST_TRIPLES = 400_000
#: The most machine states of one sample (a row each, within 1/STORE_SHARE of the memory
#: budget: two samples' stores are held at once).
MAX_STATES = 400_000
STORE_SHARE = 8
#: The most (state, node) pairs of the time-free machine `optimum_machine` tries first: below
#: it the time-free machine is the smaller (the layered one repeats it per sample), beyond it
#: the layered one, which serves only the counted windows, is usually the smaller.
FREE_PAIRS = 20_000
#: The most pairs of the time-free machine tried where the layered one passes FIRST_TRIPLES:
#: the delivery family's reach about 70 000 on the 10 x 10 grid; beyond it (rho over long
#: windows: patrolling on the follow-up's 10 x 10 grid at tau = 20 passes 250 000) the layered
#: machine is built within its whole budget.
FALLBACK_PAIRS = 100_000
_NEVER = -(1 << 40)
_WIDTH_KINDS = ("F", "G")
_MONOTONE = ("and", "or", "F", "G", "U", "O", "H", "S")


def counted_from(objective: ExactObjective) -> int:
    """R: the first sample whose window some delay counts (0: the window s0 ... s0)."""
    h, delta = objective.hrz_inner, objective.delta
    if delta >= h - 1:
        return 0
    return next(e for e in range(1, objective.last + 1) if objective.active(e).any())


def staged_ops(objective: ExactObjective) -> tuple[list[_Op], list[A.Formula]]:
    """phi compiled, with a root F[0,w) (G) over a time-free operand under the outer F (G)
    read as a running max (min) since the start."""
    ops, leaves = _compile(objective.inner, whole=True)
    root = ops[-1]
    if root.kind == objective.outer and root.a == 0 and ops[root.kids[0]].lag == 0:
        ops[-1] = replace(root, kind="O" if root.kind == "F" else "H", a=0, b=0)
    return ops, leaves


def _windows(op: _Op) -> int:
    """How many of its operands' latest values the operator's output reads (0: all)."""
    if op.kind in ("F", "G"):
        return op.b - op.a
    if op.kind in ("U", "O", "H", "S"):
        return op.b
    return 1


def needed(ops: list[_Op], first: int, last: int) -> tuple[list[int], list[int]]:
    """[R_op, D_op] per operator: the stream times its outputs are needed at."""
    low: dict[int, int] = {len(ops) - 1: first}
    high: dict[int, int] = {len(ops) - 1: last}
    for i in range(len(ops) - 1, -1, -1):
        op, r, d = ops[i], low[i], high[i]
        width = _windows(op)
        for kid, ahead in zip(op.kids, op.delays, strict=True):
            kr = r - width + 1 - ahead if width else _NEVER
            low[kid] = min(kr, low.get(kid, kr))
            high[kid] = max(d - ahead, high.get(kid, d - ahead))
    return [low[i] for i in range(len(ops))], [high[i] for i in range(len(ops))]


def clamped(ops: list[_Op]) -> list[bool]:
    """Per operator: whether every path from it to the root passes only min/max operators."""
    ok: list[bool | None] = [None] * len(ops)
    ok[-1] = True
    for i in range(len(ops) - 1, -1, -1):
        here = bool(ok[i]) and ops[i].kind in _MONOTONE
        for kid in ops[i].kids:
            ok[kid] = here if ok[kid] is None else bool(ok[kid]) and here
    return [bool(x) for x in ok]


def _cuts(ops: list[_Op], first: int, last: int) -> list[tuple[int, int, int, bool, bool]]:
    """(state slot, oldest position kept, position from which entries merge, clamped) per
    staircase (queue False), and (slot, 0, 0, True, True) per clamped queue of a faster
    operand's values."""
    low, high = needed(ops, first, last)
    ok = clamped(ops)
    cuts = []
    for i, op in enumerate(ops):
        queues = sum(1 for d in op.delays if d > 0)
        if queues and ok[i] and op.kind in _MONOTONE:  # a faster operand's values: clamped
            cuts += [(op.slot + q, 0, 0, True, True) for q in range(queues)]
        if op.kind in _WIDTH_KINDS:
            width = op.b - op.a
            slot = op.slot + sum(1 for d in op.delays if d > 0)
            cuts.append((slot, low[i] - width + 1, high[i] - width + 1, ok[i], False))
    return cuts


class Summary:
    """The objective's running summary of the counted windows, as the dynamic program folds
    it: (m,) under G (the min so far), M_0..M_delta under F; per sample whether some delay
    counts its window, per delay the last sample it counts."""

    def __init__(self, objective: ExactObjective) -> None:
        h, delta = objective.hrz_inner, objective.delta
        self.minimum = objective.outer == "G"
        act = np.zeros((objective.last + 1, delta + 1), dtype=bool)
        act[0] = np.arange(delta + 1) >= h - 1  # windows ending at e <= 0 read only s0
        for e in range(1, objective.last + 1):
            act[e] = objective.active(e)
        self.active = act
        self.counted = act.any(axis=1)
        #: per delay, the last sample whose window it counts
        self.ends = np.array([np.flatnonzero(act[:, d])[-1] for d in range(delta + 1)])
        self.size = 1 if self.minimum else delta + 1

    def kernel(self, at: int) -> tuple:
        """The kernel's summary argument, the summary at cells at.. of a state's row."""
        return (at, self.size, self.minimum, self.counted, self.active, self.ends.astype(np.int64))

    def identity(self) -> Array:
        """The summary before the first sample: every M_d unstarted."""
        return np.full(self.size, np.inf if self.minimum else -np.inf)


def staged_machine(
    world: World, objective: ExactObjective, boolean: bool, max_triples: int | None = None
) -> FormulaMachine:
    """phi's machine for `objective`'s counted windows, layered by sample, minimised.

    Layer by layer (stlc.mdp.staged_kernel): the distinct (machine state, letter) steps of the
    layer's moves, stepped by the machine kernel into the next sample's store of states (one
    store per sample: a sample's states are read only by the next one's steps), then the next
    layer's distinct triples and each move's successor among them."""
    ops, leaves = staged_ops(objective)
    last = objective.last
    cuts = np.array(_cuts(ops, counted_from(objective), last), dtype=np.int64).reshape(-1, 5)
    program = compile_program(ops)
    rows, letter_of = np.unique(leaf_values(world, leaves, boolean), axis=0, return_inverse=True)
    letter_of = letter_of.reshape(-1).astype(np.int64)
    letters = np.ascontiguousarray(rows, dtype=np.float64)
    n_letters, n = len(letters), world.n_nodes
    table, _ = successor_table(world)
    width = table.shape[1]
    succ_letter = np.where(table >= 0, letter_of[np.maximum(table, 0)], -1)
    limit = triple_limit(width, max_triples)
    summary = Summary(objective)
    cells = program.cells + summary.size
    kernel_summary = summary.kernel(program.cells)
    most = state_limit(cells, MAX_STATES, share=STORE_SHARE)
    states = 0

    def advance(src: Array, zs: IntArray, ls: IntArray, t: int) -> tuple[Store, IntArray, Array]:
        store = Store(cells, most)
        done = store.advance(program, src, zs, ls, letters, t, cuts, kernel_summary)
        if done is None:
            raise _too_large(most, boolean, n_letters, t)
        return store, *done

    start_letter = int(letter_of[world.start])
    first = saturated(program, letters[start_letter], cells)
    first[program.cells :] = summary.identity()
    store, ids, outs = advance(first[None, :], np.zeros(1, np.int64), np.array([start_letter]), 0)
    z, node = ids.astype(np.int64), np.array([world.start], dtype=np.int64)
    layers: list[Layer] = []
    total = 1
    for t in range(1, last + 1):
        step_of = np.empty((z.size, width), dtype=np.int32)
        steps = K.layer_steps(z, store.size, node, table, succ_letter, n_letters, step_of)
        states += store.size
        store, step_next, step_out = advance(store.rows, steps // n_letters, steps % n_letters, t)
        succ = np.empty((z.size, width), dtype=np.int32)
        codes = K.layer_moves(node, step_of, step_next, store.size, table, n, succ)
        layers.append(Layer(node, step_of, step_out, succ))
        total += codes.size
        if total > limit:
            raise TriplesPassed(_too_large(limit, boolean, n_letters, width=width), t, last)
        z, node = codes // n, codes % n
    states += store.size
    none = np.full((z.size, width), -1, dtype=np.int32)  # after the last sample: no move
    layers.append(Layer(node, none, np.zeros(0), none))
    return assemble(world, layers, float(outs[0]), total, states)


def triple_limit(width: int, max_triples: int | None = None) -> int:
    """The most (sample, state, node) triples built: `max_triples`, else MAX_TRIPLES and what
    half the memory budget holds at TRIPLE_BYTES a triple and MOVE_BYTES a move (`width`: the
    most successors of a node)."""
    if max_triples is not None:
        return max_triples
    return min(MAX_TRIPLES, memory_limit() // 2 // (TRIPLE_BYTES + MOVE_BYTES * width))


def budget(limit: int, width: int) -> str:
    """What sets a triples' `limit` on a world of `width` successors a node, for messages."""
    if limit != triple_limit(width):
        return "the limit given"
    return "stlc.mdp.staged.MAX_TRIPLES" if limit == MAX_TRIPLES else "half of STLC_MAX_MEMORY"


def _too_large(
    limit: int, boolean: bool, letters: int, sample: int = -1, width: int = 0
) -> MachineTooLarge:
    """`limit` triples passed (`width`: the most successors of a node), or (at `sample` >= 0)
    `limit` machine states at one sample."""
    if sample < 0:
        which = budget(limit, width)
        what = f"{limit} reachable (sample, state, node) triples ({which})"
    else:
        which = "stlc.mdp.staged.MAX_STATES" if limit == MAX_STATES else "1/8 of STLC_MAX_MEMORY"
        what = f"{limit} machine states at sample {sample} ({which})"
    memory = "STLC_MAX_MEMORY" in which
    return MachineTooLarge(
        f"phi's window machine layered by sample has more than {what} "
        f"({'+-1' if boolean else 'rho'} values over {letters} distinct labellings)",
        hint="use a world with fewer distinct labels or a shorter hrz(phi)"
        + ("; or raise STLC_MAX_MEMORY, e.g. STLC_MAX_MEMORY=16G" if memory else ""),
    )


class TriplesPassed(MachineTooLarge):
    """The layered machine has more triples than its limit by sample `sample` of `last`."""

    def __init__(self, error: MachineTooLarge, sample: int, last: int) -> None:
        super().__init__(error.message, hint=error.hint)
        self.sample, self.last = sample, last


class NotBuilt(MachineTooLarge):
    """`stlc optimum --dry-run` built FIRST_TRIPLES of phi's layered machine and stopped; the
    run builds it further, within its own budget."""


def optimum_machine(
    world: World, objective: ExactObjective, boolean: bool, dry_run: bool = False
) -> FormulaMachine:
    """The machine the optimum's dynamic program reads, the first that fits of: phi's time-free
    machine within FREE_PAIRS (state, node) pairs, the one layered by sample within
    FIRST_TRIPLES triples, the time-free one within FALLBACK_PAIRS, the layered one within its
    budget (`triple_limit`). `dry_run`: raise NotBuilt instead of building the last."""
    try:
        return formula_machine(world, objective.inner, boolean, min(FREE_PAIRS, M.MAX_PAIRS))
    except MachineTooLarge:
        pass
    width = successor_table(world)[0].shape[1]
    limit = triple_limit(width)
    try:
        return staged_machine(world, objective, boolean, min(FIRST_TRIPLES, limit))
    except MachineTooLarge as first:  # kept without its traceback: its frames hold the build
        layered = first.with_traceback(None)
    try:
        return formula_machine(world, objective.inner, boolean, min(FALLBACK_PAIRS, M.MAX_PAIRS))
    except MachineTooLarge as free:
        fallback = free.message
    if limit <= FIRST_TRIPLES or not isinstance(layered, TriplesPassed):
        # the layered machine gets no further: both refusals, the time-free one's too
        raise MachineTooLarge(f"{layered.message}; {fallback}", hint=layered.hint)
    if dry_run:
        raise NotBuilt(
            f"phi's window machine layered by sample has more than {FIRST_TRIPLES} (sample, "
            f"state, node) triples by sample {layered.sample} of {layered.last}, and the "
            f"time-free one more than {FALLBACK_PAIRS} (state, node) pairs; the run builds the "
            f"layered one within {limit} triples ({budget(limit, width)}) and its dynamic "
            "program over their classes (at most as many product states); --dry-run does not",
            hint="`stlc optimum` without --dry-run builds and reports it",
        )
    return staged_machine(world, objective, boolean, limit)


__all__ = [
    "FALLBACK_PAIRS",
    "FIRST_TRIPLES",
    "FREE_PAIRS",
    "MAX_STATES",
    "MAX_TRIPLES",
    "NotBuilt",
    "counted_from",
    "optimum_machine",
    "staged_machine",
    "staged_ops",
]
