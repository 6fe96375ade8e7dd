"""The online monitor's program: a formula compiled into the flat arrays the engine runs.

This module owns the translation of an expanded formula into integers and floats, and the
layout of the monitor's state in them; `stlc.monitor.engine` owns what one step does.

Time. The engine counts *steps* e = 0, 1, 2, ...: the monitor first feeds `pre` copies of the
first sample (the hold padding before the start that theta- and rho_delta read), so step e is
time t = e - pre. Every node has a *lag* L = hrz(node) - 1: after step e it has its value at
e - L. A node's value at time t is kept in a ring buffer for as long as a parent reads it (plus one
block of E.BLOCK steps), so the state is O(size * (hrz + delta)), whatever the stream's length.

Every node carries one number per time: rho, a zero signed by the Boolean semantics (the
engine's docstring says why that is both recursions of `stlc.semantics.robustness`). An until
with a > 0 is compiled as `G[0,a) l & F[a,a+1) (l U[0,b-a) r)`, the same numbers.

Memory. The layout is computed as sizes first; `compile_program` refuses, through
`stlc.limits`, a program whose state (rings, deques, until blocks, the delay queue) and whose
`finish()` (hrz - 1 verdict rows) would not fit the budget, before anything is allocated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stlc.errors import StlcError
from stlc.limits import check_memory, size_text
from stlc.monitor import engine as E
from stlc.syntax import ast as A
from stlc.syntax.horizon import hrz
from stlc.syntax.printer import to_text
from stlc.syntax.structure import postorder

CMP_KINDS = {">": 0, ">=": 1, "<": 2, "<=": 3}
_BINOPS = {"+": E.ADD, "-": E.SUB, "*": E.MUL, "/": E.DIV, "min": E.MIN, "max": E.MAX}
#: The engine's operator of each kind of formula node: (bounded, unbounded); only a past-time
#: operator has an unbounded form (no interval).
_KINDS: dict[type, tuple[int, int]] = {
    A.Const: (E.CONST, E.CONST),
    A.Atom: (E.ATOM, E.ATOM),
    A.Compare: (E.COMPARE, E.COMPARE),
    A.Not: (E.NOT, E.NOT),
    A.And: (E.AND, E.AND),
    A.Or: (E.OR, E.OR),
    A.Implies: (E.IMPLIES, E.IMPLIES),
    A.Iff: (E.IFF, E.IFF),
    A.Eventually: (E.EVENTUALLY, E.EVENTUALLY),
    A.Always: (E.ALWAYS, E.ALWAYS),
    A.Until: (E.UNTIL, E.UNTIL),
    A.Once: (E.ONCE, E.ONCE_ALL),
    A.Historically: (E.HISTORICALLY, E.HISTORICALLY_ALL),
    A.Since: (E.SINCE, E.SINCE_ALL),
}


def _kind(node: A.Formula) -> int:
    """The engine's operator of a (lowered) formula node."""
    kinds = _KINDS.get(type(node))
    if kinds is None:
        raise StlcError(
            f"the online monitor does not support {type(node).__name__} "
            f"({to_text(node)}); the offline functions do"
        )
    return kinds[isinstance(node, A.PAST_TYPES) and node.interval is None]


@dataclass(frozen=True)
class Program:
    """A compiled formula: the engine's initial state and what the monitor needs to talk."""

    ints: NDArray[np.int64]
    floats: NDArray[np.float64]
    signals: tuple[str, ...]
    hrz: int
    pre: int
    leaf_texts: tuple[str, ...]
    shown: int  # how many node values each verdict row carries after the COLUMNS

    def last_sample(self, floats: NDArray[np.float64]) -> NDArray[np.float64]:
        """The last accepted sample in a state, as a (1, signals) array."""
        at = int(self.ints[E.H_LAST])
        return floats[at : at + len(self.signals)].reshape(1, -1).copy()

    def fresh_state(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """A copy of the initial state: nothing seen yet."""
        return self.ints.copy(), self.floats.copy()


def _pow2(n: int) -> int:
    return 1 << max(n - 1, 0).bit_length()


def _from_zero(
    node: A.Until | A.Since, kids: list[A.Formula], hold: type, reach: type
) -> A.Formula:
    """l U[a,b) r (a > 0) as G[0,a) l & F[a,a+1) (l U[0,b-a) r) (module docstring), and S as
    its mirror image with H and O."""
    assert node.interval is not None  # only bounded operators with a > 0 are rewritten
    a, b = node.interval.start, node.interval.end
    left, right = kids
    shifted = type(node)(A.Interval(0, b - a), left, right)
    return A.And(hold(A.Interval(0, a), left), reach(A.Interval(a, a + 1), shifted))


def _lower(phi: A.Formula) -> dict[A.Formula, A.Formula]:
    """Each sub-formula of phi -> what the engine runs: U[a,b) with a > 0 rewritten (module
    docstring), everything else rebuilt over its rewritten children. No recursion."""
    out: dict[A.Formula, A.Formula] = {}
    for node in postorder(phi):
        if node in out:
            continue
        kids = [out[c] for c in A.children(node)]
        new: A.Formula
        match node:
            case A.Until(interval=A.Interval(start=a)) if a > 0:
                new = _from_zero(node, kids, A.Always, A.Eventually)
            case A.Until():
                new = A.Until(node.interval, *kids)
            case A.Since(interval=A.Interval(start=a)) if a > 0:  # the mirror image of until's
                new = _from_zero(node, kids, A.Historically, A.Once)
            case A.Since():
                new = A.Since(node.interval, *kids)
            case A.Once() | A.Historically():
                new = type(node)(node.interval, kids[0])
            case A.Eventually() | A.Always():
                new = type(node)(node.interval, kids[0])
            case A.Not():
                new = A.Not(kids[0])
            case A.Binary():
                new = type(node)(*kids)
            case A.Const() | A.Atom() | A.Compare():  # leaves: as they are
                new = node
            case _:  # a node the engine does not compile: refused by compile_program
                new = node
        out[node] = new
    return out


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
    """Lays out nodes, rings, window/until state and comparison code as sizes and offsets
    (nothing is allocated until the whole layout is known and checked)."""

    def __init__(self, signals: tuple[str, ...]) -> None:
        self.column = {name: j for j, name in enumerate(signals)}
        self.n_floats = 0
        self.numbers: list[tuple[int, float]] = []
        self.code: list[int] = []
        self.n_ints = 0
        self.stack = 1

    def floats_at(self, count: int) -> int:
        start, self.n_floats = self.n_floats, self.n_floats + count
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
                at = self.floats_at(1)
                self.numbers.append((at, float(v)))
                self.code += [E.PUSH_NUM, at]
                return 1
            case A.Var(name=n):
                self.code += [E.PUSH_VAR, self.column[n]]
                return 1
            case A.Neg(arg=a):
                depth = self._expr(a)
                self.code += [E.NEG, 0]
                return depth
            case A.BinOp(op=op, left=l, right=r) | A.Call(func=op, args=(l, r)):
                depth = max(self._expr(l), 1 + self._expr(r))
                self.code += [_BINOPS[op], 0]
                return depth
            case A.Call(func="abs", args=(a,)):
                depth = self._expr(a)
                self.code += [E.ABS, 0]
                return depth
        raise StlcError(
            f"the online monitor does not support {type(e).__name__} in an expression; "
            "the offline functions do"
        )


def _lags(kind: int, node: A.Formula, kid_lags: list[int]) -> tuple[int, int]:
    """(first step the node runs = the lag of its inputs, its own lag = hrz - 1)."""
    if kind in (E.CONST, E.ATOM, E.COMPARE):
        return 0, 0
    start = max(kid_lags)
    if kind in (E.EVENTUALLY, E.ALWAYS, E.UNTIL):
        assert isinstance(node, A.Eventually | A.Always | A.Until)
        return start, start + node.interval.end - 1
    return start, start  # the others, past-time operators too, have the lag of their inputs


def _reach(row: list[int]) -> int:
    """How far back a node reads its inputs: its start, and a bounded O[a,b) / H[a,b) a more."""
    return row[E.F_START] + (row[E.F_A] if row[E.F_OP] in (E.ONCE, E.HISTORICALLY) else 0)


def _ring_needs(rows: list[list[int]], kids: list[list[int]], shown: list[int]) -> list[int]:
    """How many values of each node its readers need (ring buffer capacity): its parents, and
    the root's verdict rows for a shown node."""
    need = [E.BLOCK] * len(rows)
    readers = [(_reach(row), children) for row, children in zip(rows, kids, strict=True)]
    readers.append((rows[-1][E.F_LAG], shown))
    for start, children in readers:
        for c in children:
            # at step e a reader reads its inputs at time e - start: a window its child's
            # newest value, a Boolean node or until the child's value start - lag(child)
            # steps back; a block of BLOCK steps runs node after node, so BLOCK more
            need[c] = max(need[c], start - rows[c][E.F_LAG] + E.BLOCK)
    return need


def compile_program(phi: A.Formula, delta: int | None, show: tuple[A.Formula, ...] = ()) -> Program:
    """Compile an expanded formula (and the delay bound of rho_delta) for the engine; each
    verdict row also carries the values of the sub-formulas `show`, in that order."""
    atoms, variables = A.names(phi)
    signals = tuple(sorted(atoms | variables))
    b = _Builder(signals)
    lowered = _lower(phi)
    nodes = _distinct_nodes(lowered[phi])
    index = {node: i for i, node in enumerate(nodes)}
    rows: list[list[int]] = []
    kids: list[list[int]] = []
    for node in nodes:
        row = [0] * E.NF
        children = [index[c] for c in A.children(node)]
        row[E.F_OP] = _kind(node)
        row[E.F_LEFT], row[E.F_RIGHT] = [*children, 0, 0][:2]
        interval = getattr(node, "interval", None)
        if interval is not None:
            row[E.F_A], row[E.F_B] = interval.start, interval.end
        row[E.F_START], row[E.F_LAG] = _lags(
            row[E.F_OP], node, [rows[c][E.F_LAG] for c in children]
        )
        rows.append(row)
        kids.append(children)
    shown = [index[lowered[s]] for s in show]
    for row, need, node in zip(rows, _ring_needs(rows, kids, shown), nodes, strict=True):
        _layout(b, row, need, node)
    return _assemble(b, rows, nodes, phi, signals, delta, shown)


def _layout(b: _Builder, row: list[int], need: int, node: A.Formula) -> None:
    """Place one node's ring buffer, operator state and code."""
    cap = _pow2(need)
    row[E.F_RING], row[E.F_MASK] = b.floats_at(cap), cap - 1
    kind = row[E.F_OP]
    if kind in (E.EVENTUALLY, E.ALWAYS):
        cap = _pow2(row[E.F_B] - row[E.F_A])  # the deque holds at most b - a entries
        row[E.F_FST], row[E.F_IST], row[E.F_SMASK] = b.floats_at(cap), b.ints_at(2 + cap), cap - 1
    elif kind in (E.UNTIL, E.SINCE):  # l and r (then Lb and V, or Q) of a block, two numbers
        row[E.F_FST] = b.floats_at(2 * row[E.F_B] + 2)
    elif kind in (E.ONCE, E.HISTORICALLY):  # the deque, then the child's value at 0
        cap = _pow2(row[E.F_B] - row[E.F_A])
        row[E.F_FST], row[E.F_IST], row[E.F_SMASK] = (
            b.floats_at(cap + 1),
            b.ints_at(2 + cap),
            cap - 1,
        )
    elif kind in (E.ONCE_ALL, E.HISTORICALLY_ALL, E.SINCE_ALL):  # the running value
        row[E.F_FST] = b.floats_at(1)
        b.numbers.append((row[E.F_FST], np.inf if kind == E.HISTORICALLY_ALL else -np.inf))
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
    shown: list[int],
) -> Program:
    h = hrz(phi)
    pre = max(h - 1, delta or 0)
    dq_cap = _pow2((delta or 0) + 1)
    dq_ints = b.ints_at(2 + dq_cap)
    dq_vals = b.floats_at(dq_cap)
    show_at = b.ints_at(len(shown))
    stack_at = b.floats_at(b.stack)
    last_at = b.floats_at(len(signals))
    row_at = b.floats_at(len(signals))
    n_leaves = sum(1 for r in rows if r[E.F_OP] in (E.CONST, E.ATOM, E.COMPARE))
    # integer layout: header, node table, comparison code, then the int state
    table = E.HEADER + E.NF * len(rows)
    state = table + len(b.code)
    by_delta = None if delta is None or 4 * dq_cap < state + b.n_ints + b.n_floats else delta
    _check_size(8 * (state + b.n_ints + b.n_floats), h, len(shown), to_text(phi), by_delta)
    for r in rows:
        r[E.F_CODE] += table
        r[E.F_IST] += state
    ints = np.zeros(state + b.n_ints, dtype=np.int64)
    ints[E.H_NODES], ints[E.H_LEAVES], ints[E.H_ROOT] = len(rows), n_leaves, len(rows) - 1
    ints[E.H_PRE], ints[E.H_DELTA], ints[E.H_CHI] = pre, -1 if delta is None else delta, 0
    ints[E.H_DQ], ints[E.H_DQ_MASK], ints[E.H_DQ_VALS] = dq_ints + state, dq_cap - 1, dq_vals
    ints[E.H_NSIG], ints[E.H_STACK] = len(signals), stack_at
    ints[E.H_SHOW], ints[E.H_NSHOW], ints[E.H_LAST] = show_at + state, len(shown), last_at
    ints[E.H_ROW] = row_at
    ints[E.HEADER : table] = np.asarray(rows, dtype=np.int64).reshape(-1)
    ints[table:state] = b.code
    ints[show_at + state : show_at + state + len(shown)] = shown
    floats = np.zeros(b.n_floats, dtype=np.float64)
    for at, value in b.numbers:
        floats[at] = value
    texts = tuple(to_text(n) for n in nodes[:n_leaves])
    return Program(ints, floats, signals, h, pre, texts, len(shown))


def _check_size(state: int, h: int, shown: int, text: str, delta: int | None) -> None:
    """Refuse a monitor whose state, and the hrz - 1 verdict rows `finish()` returns, would
    not fit the memory budget (stlc.limits); `delta` is given where its deque (2 numbers per
    delay) is most of the state, and is then what the message blames."""
    tail = 8 * (E.COLUMNS + shown) * (h - 1)
    short = text if len(text) <= 60 else text[:57] + "..."
    parts = f"hrz {h}: state {size_text(state)}, {h - 1} final verdicts"
    if delta is None:
        what, advice = f"an online monitor of {short!r} ({parts})", "shorten the formula's windows"
    else:
        what = f"a monitor with delta = {delta}"
        advice = f"the monitor of {short!r} ({parts}): monitor with a smaller delta"
    check_memory(what, state + tail, advice)
