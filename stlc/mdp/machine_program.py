"""phi's compiled operators as the arrays the machine kernel (stlc.mdp.machine_kernel) steps, the
layout of a state as one float64 row, and the store the states are interned in.

A state row holds one slot per state component of phi's operators, in the order of
stlc.mdp.machine._compile's slots: per operator the queues of its faster operands (d values
each), then its own memory (a staircase of (age, value) pairs, led by the count of its floats;
the last b (l, r) pairs of U and bounded S; the last b values of O/H[a,b) with a > 0; one
running value of unbounded O/H/S). The layered machine appends the objective's summary.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array, IntArray
from stlc.limits import memory_limit
from stlc.mdp import machine_kernel as K

#: Bytes per interned state beyond its row: its hash and two hash table slots.
STATE_OVERHEAD = 8 + 16


@dataclass(frozen=True, eq=False)
class Program:
    """phi's operators as the kernel's arrays (see machine_kernel.step) and the state layout."""

    prog: IntArray  # (ops, 7): kind, leaf, a, b, first kid row, past-last kid row, first slot
    kids: IntArray  # (kids, 2): kid, delay (steps ahead of the operator's input)
    off: IntArray  # (slots,): a slot's first cell (its count, for a staircase)
    cap: IntArray  # (slots,): a slot's values (a staircase: its most floats)
    stair: NDArray[np.bool_]  # (slots,): whether the slot is a staircase (a count, then pairs)
    cells: int  # a state's cells before any summary


def compile_program(ops: list) -> Program:
    """The kernel's arrays of phi's compiled operators (stlc.mdp.machine._Op, children first)."""
    prog = np.zeros((len(ops), 7), dtype=np.int64)
    kids: list[tuple[int, int]] = []
    caps: list[tuple[int, bool]] = []
    for i, op in enumerate(ops):
        first = len(kids)
        kids += list(zip(op.kids, op.delays, strict=True))
        caps += [(d, False) for d in op.delays if d > 0]
        if op.kind in ("F", "G"):
            caps.append((2 * (op.b - op.a), True))
        elif op.kind in ("O", "H"):
            caps.append((2 * op.b, True) if op.b and not op.a else (max(op.b, 1), False))
        elif op.kind in ("U", "S"):
            caps.append((2 * op.b, False) if op.b else (1, False))
        prog[i] = (K.KINDS.index(op.kind), op.leaf, op.a, op.b, first, len(kids), op.slot)
    cap = np.array([c for c, _ in caps], dtype=np.int64)
    stair = np.array([s for _, s in caps], dtype=bool)
    sizes = cap + stair
    off = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    return Program(
        prog=prog,
        kids=np.array(kids, dtype=np.int64).reshape(-1, 2),
        off=off,
        cap=cap,
        stair=stair,
        cells=int(sizes.sum()),
    )


def saturated(program: Program, letter: Array, width: int) -> Array:
    """The state (a row of `width` cells) after the stream has held one letter forever: the
    padding by s0."""
    prog, kids = program.prog, program.kids
    vals = np.empty(prog.shape[0])
    row = np.zeros(width)
    for i, (kind, leaf, a, b, first, last, slot) in enumerate(prog.tolist()):
        if kind == K.LEAF:
            vals[i] = letter[leaf]
            continue
        inputs = vals[kids[first:last, 0]]
        for d, v in zip(kids[first:last, 1].tolist(), inputs.tolist(), strict=True):
            if d > 0:
                row[program.off[slot] : program.off[slot] + d] = v
                slot += 1
        o = int(program.off[slot]) if slot < program.off.size else 0
        if kind in (K.EVENTUALLY, K.ALWAYS, K.ONCE, K.HISTORICALLY):
            vals[i] = inputs[0]
            if program.stair[slot]:
                row[o : o + 3] = (2.0, 0.0, inputs[0])
            else:
                row[o : o + program.cap[slot]] = inputs[0]
        elif kind == K.UNTIL or (kind == K.SINCE and b):
            pairs = np.tile(inputs, b)
            row[o : o + 2 * b] = pairs
            of = K.until_value if kind == K.UNTIL else K.since_value
            vals[i] = of(pairs, 0, a, b)
        elif kind == K.SINCE:  # the unbounded since over a constant past: the right operand
            row[o] = vals[i] = inputs[1]
        else:
            vals[i] = K.combine(kind, inputs, inputs.size)
    return row


class Store:
    """The interned states of one machine: rows in the order met, and their hash table."""

    def __init__(self, width: int, limit: int) -> None:
        self.limit = limit
        self.rows = np.zeros((1024, width))
        self.hashes = np.zeros(1024, dtype=np.int64)
        self.table = np.full(2048, -1, dtype=np.int64)
        self.count = np.zeros(1, dtype=np.int64)

    @property
    def size(self) -> int:
        return int(self.count[0])

    def _ensure(self, extra: int) -> None:
        need = min(self.size + extra, self.limit)
        if need <= self.rows.shape[0]:
            return
        grow = max(need, 2 * self.rows.shape[0])
        rows = np.zeros((grow, self.rows.shape[1]))
        rows[: self.size] = self.rows[: self.size]
        hashes = np.zeros(grow, dtype=np.int64)
        hashes[: self.size] = self.hashes[: self.size]
        self.rows, self.hashes = rows, hashes
        self.table = np.full(1 << (2 * grow - 1).bit_length(), -1, dtype=np.int64)
        K.rehash(self.hashes, self.size, self.table)

    def advance(
        self,
        program: Program,
        src: Array | None,
        zs: IntArray,
        ls: IntArray,
        letters: Array,
        t: int,
        cuts: IntArray,
        summary: tuple,
    ) -> tuple[IntArray, Array] | None:
        """Every state src[zs[i]] (None: the store's own states) stepped by letter ls[i] at
        sample t and interned: (ids, phi's values); None where the store's limit is reached."""
        self._ensure(zs.size)
        nxt = np.empty(zs.size, dtype=np.int64)
        outs = np.empty(zs.size)
        done = K.advance(
            program.prog, program.kids, program.off, program.cap,
            self.rows if src is None else src,
            zs, ls, letters, t, cuts, summary,
            self.rows, self.hashes, self.table, self.count, self.limit, nxt, outs,
        )  # fmt: skip
        return (nxt, outs) if done == zs.size else None


class CodeSet:
    """A growing set of int64 codes >= 0 (hashed): what a breadth-first search has met."""

    def __init__(self) -> None:
        self.table = np.full(1024, -1, dtype=np.int64)
        self.parts: list[IntArray] = []
        self.size = 0

    def add(self, codes: IntArray) -> IntArray:
        """The codes not met before, in the order given (each once); they are met now."""
        if 2 * (self.size + codes.size) > self.table.size:
            self.table = np.full(1 << (4 * (self.size + codes.size)).bit_length(), -1, np.int64)
            for part in self.parts:
                K.fresh(self.table, part, np.empty_like(part))
        out = np.empty_like(codes)
        new = out[: K.fresh(self.table, codes, out)]
        self.parts.append(new)
        self.size += new.size
        return new

    def codes(self) -> IntArray:
        """Every code met, ascending."""
        return np.sort(np.concatenate(self.parts)) if self.parts else np.zeros(0, np.int64)


def free_summary(width: int) -> tuple:
    """The kernel's summary argument of a machine without one (the time-free machine)."""
    never = np.zeros(1, dtype=bool)
    return (width, 0, False, never, never.reshape(1, 1), np.zeros(1, dtype=np.int64))


def state_limit(width: int, most: int, share: int = 4) -> int:
    """The most states of `width` cells a store may hold: `most`, and 1/`share` of the memory
    budget."""
    return max(1, min(most, memory_limit() // share // (8 * width + STATE_OVERHEAD)))


__all__ = [
    "CodeSet",
    "Program",
    "Store",
    "compile_program",
    "free_summary",
    "saturated",
    "state_limit",
]
