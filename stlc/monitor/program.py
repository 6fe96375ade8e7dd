"""The online monitor's program: a formula compiled into the flat arrays the engine runs.

This module owns the translation of an expanded formula into integers and floats, and the
layout of the monitor's state in them; `stlc.monitor.engine` owns what one step does.

Time. The engine counts *steps* e = 0, 1, 2, ...: the monitor first feeds `pre` copies of the
first sample (the hold padding before the start that theta- and rho_delta read), so step e is
time t = e - pre. Every node has a *lag* L = hrz(node) - 1: after step e it has its value at
e - L. A node's value at time t is kept in a ring buffer for as long as a parent reads it (plus one
block of E.BLOCK steps), so the state is O(size * (hrz + delta)), whatever the stream's length.

Every node carries two lanes: lane 0 is rho, lane 1 the Boolean semantics over +-1 (and +-inf
for constants), exactly the two recursions of `stlc.semantics.robustness`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stlc.errors import StlcError
from stlc.monitor import engine as E
from stlc.syntax import ast as A
from stlc.syntax.horizon import hrz
from stlc.syntax.printer import short_text, to_text

CMP_KINDS = {">": 0, ">=": 1, "<": 2, "<=": 3}
_BINOPS = {"+": E.ADD, "-": E.SUB, "*": E.MUL, "/": E.DIV}
#: The engine's operator of each kind of formula node.
_KINDS: dict[type, int] = {
    A.Const: E.CONST,
    A.Atom: E.ATOM,
    A.Compare: E.COMPARE,
    A.Not: E.NOT,
    A.And: E.AND,
    A.Or: E.OR,
    A.Implies: E.IMPLIES,
    A.Iff: E.IFF,
    A.Eventually: E.EVENTUALLY,
    A.Always: E.ALWAYS,
    A.Until: E.UNTIL,
}


@dataclass(frozen=True)
class Program:
    """A compiled formula: the engine's initial state and what the monitor needs to talk."""

    ints: NDArray[np.int64]
    floats: NDArray[np.float64]
    signals: tuple[str, ...]
    hrz: int
    pre: int
    leaf_texts: tuple[str, ...]

    def fresh_state(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """A copy of the initial state: nothing seen yet."""
        return self.ints.copy(), self.floats.copy()


def _pow2(n: int) -> int:
    return 1 << max(n - 1, 0).bit_length()


def _distinct_nodes(phi: A.Formula) -> list[A.Formula]:
    """Distinct sub-formulas, children before parents, leaves first (shared ones once)."""
    order: list[A.Formula] = []
    seen: set[A.Formula] = set()
    stack: list[tuple[A.Formula, bool]] = [(phi, False)]
    while stack:
        node, ready = stack.pop()
        if node in seen:
            continue
        kids = A.children(node)
        if ready or not kids:
            seen.add(node)
            order.append(node)
        else:
            stack.append((node, True))
            stack.extend((k, False) for k in reversed(kids) if k not in seen)
    leaves = [n for n in order if not A.children(n)]
    return leaves + [n for n in order if A.children(n)]


class _Builder:
    """Lays out nodes, rings, window/until state and comparison code in two growing arrays."""

    def __init__(self, signals: tuple[str, ...]) -> None:
        self.column = {name: j for j, name in enumerate(signals)}
        self.floats: list[float] = []
        self.code: list[int] = []
        self.n_ints = 0
        self.stack = 1

    def floats_at(self, count: int, fill: float = 0.0) -> int:
        start = len(self.floats)
        self.floats.extend([fill] * count)
        return start

    def ints_at(self, count: int) -> int:
        start, self.n_ints = self.n_ints, self.n_ints + count
        return start

    def compare(self, node: A.Compare) -> tuple[int, int]:
        """Append the reverse-Polish code of a comparison chain: (offset, instructions)."""
        start, depth = len(self.code), 0
        for k, term in enumerate(node.terms):
            depth = max(depth, self._expr(term) + (1 if k else 0))
            if k:
                self.code += [E.CMP, CMP_KINDS[node.ops[k - 1]]]
        self.stack = max(self.stack, depth)
        return start, (len(self.code) - start) // 2

    def _expr(self, e: A.Expr) -> int:
        """Append the code of one expression; return the stack depth it needs."""
        match e:
            case A.Num(value=v):
                self.code += [E.PUSH_NUM, self.floats_at(1, float(v))]
                return 1
            case A.Var(name=n):
                self.code += [E.PUSH_VAR, self.column[n]]
                return 1
            case A.Neg(arg=a):
                depth = self._expr(a)
                self.code += [E.NEG, 0]
                return depth
            case A.BinOp(op=op, left=l, right=r):
                depth = max(self._expr(l), 1 + self._expr(r))
                self.code += [_BINOPS[op], 0]
                return depth
        raise TypeError(f"not an expression: {e!r}")


def _lags(kind: int, node: A.Formula, kid_lags: list[int]) -> tuple[int, int]:
    """(first step the node runs = the lag of its inputs, its own lag = hrz - 1)."""
    if kind in (E.CONST, E.ATOM, E.COMPARE):
        return 0, 0
    start = max(kid_lags)
    if kind in (E.EVENTUALLY, E.ALWAYS, E.UNTIL):
        assert isinstance(node, A.Eventually | A.Always | A.Until)
        return start, start + node.interval.end - 1
    return start, start


def _ring_needs(rows: list[list[int]], kids: list[list[int]]) -> list[int]:
    """How many values of each node its parents read (ring buffer capacity)."""
    need = [E.BLOCK] * len(rows)
    for row, children in zip(rows, kids, strict=True):
        for c in children:
            # at step e a parent reads its inputs at time e - start: a window its child's
            # newest value, a Boolean node or until the child's value start - lag(child)
            # steps back; a block of BLOCK steps runs node after node, so BLOCK more
            need[c] = max(need[c], row[E.F_START] - rows[c][E.F_LAG] + E.BLOCK)
    return need


def compile_program(phi: A.Formula, delta: int | None) -> Program:
    """Compile an expanded formula (and the delay bound of rho_delta) for the engine."""
    for n in A.walk(phi):  # the offline semantics have these; the online engine not yet
        if isinstance(n, A.PAST_TYPES) or any(
            isinstance(e, A.Call) for t in getattr(n, "terms", ()) for e in A.walk_expr(t)
        ):
            raise StlcError(f"the online monitor does not support '{short_text(n)}' yet")
    atoms, variables = A.names(phi)
    signals = tuple(sorted(atoms | variables))
    b = _Builder(signals)
    nodes = _distinct_nodes(phi)
    index = {node: i for i, node in enumerate(nodes)}
    rows: list[list[int]] = []
    kids: list[list[int]] = []
    for node in nodes:
        row = [0] * E.NF
        children = [index[c] for c in A.children(node)]
        row[E.F_OP] = _KINDS[type(node)]
        row[E.F_LEFT], row[E.F_RIGHT] = [*children, 0, 0][:2]
        if isinstance(node, A.Eventually | A.Always | A.Until):
            row[E.F_A], row[E.F_B] = node.interval.start, node.interval.end
        row[E.F_START], row[E.F_LAG] = _lags(
            row[E.F_OP], node, [rows[c][E.F_LAG] for c in children]
        )
        rows.append(row)
        kids.append(children)
    for row, need, node in zip(rows, _ring_needs(rows, kids), nodes, strict=True):
        _layout(b, row, need, node)
    return _assemble(b, rows, nodes, phi, signals, delta)


def _layout(b: _Builder, row: list[int], need: int, node: A.Formula) -> None:
    """Place one node's ring buffer, operator state and code."""
    cap = _pow2(need)
    row[E.F_RING], row[E.F_MASK] = b.floats_at(2 * cap), cap - 1
    kind = row[E.F_OP]
    if kind in (E.EVENTUALLY, E.ALWAYS):
        cap = _pow2(row[E.F_B] - row[E.F_A])  # the deque holds at most b - a entries
        row[E.F_FST], row[E.F_IST], row[E.F_SMASK] = (
            b.floats_at(2 * cap),
            b.ints_at(4 + 2 * cap),
            cap - 1,
        )
    elif kind == E.UNTIL:
        cap = _pow2(row[E.F_B])  # one pending (acc, min of left) per start time in the window
        row[E.F_FST], row[E.F_SMASK] = b.floats_at(4 * cap), cap - 1
    elif kind == E.ATOM:
        assert isinstance(node, A.Atom)
        row[E.F_ARG] = b.column[node.name]
    elif kind == E.CONST:
        assert isinstance(node, A.Const)
        row[E.F_ARG] = 1 if node.value else -1
    elif kind == E.COMPARE:
        assert isinstance(node, A.Compare)
        row[E.F_CODE], row[E.F_LEN] = b.compare(node)


def _assemble(
    b: _Builder,
    rows: list[list[int]],
    nodes: list[A.Formula],
    phi: A.Formula,
    signals: tuple[str, ...],
    delta: int | None,
) -> Program:
    h = hrz(phi)
    pre = max(h - 1, delta or 0)
    dq_cap = _pow2((delta or 0) + 1)
    dq_ints = b.ints_at(2 + dq_cap)
    dq_vals = b.floats_at(dq_cap)
    n_leaves = sum(1 for r in rows if r[E.F_OP] in (E.CONST, E.ATOM, E.COMPARE))
    # integer layout: header, node table, comparison code, then the int state
    table = E.HEADER + E.NF * len(rows)
    state = table + len(b.code)
    for r in rows:
        r[E.F_CODE] += table
        r[E.F_IST] += state
    ints = np.zeros(state + b.n_ints, dtype=np.int64)
    ints[E.H_NODES], ints[E.H_LEAVES], ints[E.H_ROOT] = len(rows), n_leaves, len(rows) - 1
    ints[E.H_PRE], ints[E.H_DELTA], ints[E.H_CHI] = pre, -1 if delta is None else delta, 0
    ints[E.H_DQ], ints[E.H_DQ_MASK], ints[E.H_DQ_VALS] = dq_ints + state, dq_cap - 1, dq_vals
    ints[E.H_NSIG], ints[E.H_STACK] = len(signals), b.floats_at(b.stack)
    ints[E.HEADER : table] = np.asarray(rows, dtype=np.int64).reshape(-1)
    ints[table:state] = b.code
    texts = tuple(to_text(n) for n in nodes[:n_leaves])
    floats = np.asarray(b.floats, dtype=np.float64)
    return Program(ints, floats, signals, h, pre, texts)
