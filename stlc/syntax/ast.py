"""The immutable AST of stlc formulas and arithmetic expressions.

Every node is a frozen, slotted dataclass with structural equality; the source `span` is
carried along for diagnostics but excluded from `==` and `hash`. Surface operators stay
nodes of their own (`Or`, `Implies`, `Iff`, `Eventually`, ...) so that printing and error
messages show what the user wrote. Invariants the parser guarantees and the constructors check:
`Num.value` is finite and >= 0 (a minus sign is a `Neg` node), intervals are half-open
`[start, end)` with integers 0 <= start < end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TypeAlias


@dataclass(frozen=True, slots=True)
class Span:
    """Where a node starts in its source text (1-based line and column)."""

    line: int
    column: int


@dataclass(frozen=True, slots=True)
class Node:
    """Base of all AST nodes; holds the optional source span."""

    span: Span | None = field(default=None, compare=False, repr=False, kw_only=True)


# ---------------------------------------------------------------- arithmetic expressions


@dataclass(frozen=True, slots=True)
class Num(Node):
    value: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.value) and self.value >= 0):
            raise ValueError(f"Num needs a finite value >= 0, got {self.value!r}")


@dataclass(frozen=True, slots=True)
class Var(Node):
    """A signal used as a number inside a comparison."""

    name: str


@dataclass(frozen=True, slots=True)
class Neg(Node):
    arg: Expr


@dataclass(frozen=True, slots=True)
class BinOp(Node):
    op: str  # one of + - * /
    left: Expr
    right: Expr

    def __post_init__(self) -> None:
        if self.op not in ("+", "-", "*", "/"):
            raise ValueError(f"unknown arithmetic operator {self.op!r}")


Expr: TypeAlias = Num | Var | Neg | BinOp


# ---------------------------------------------------------------- formulas


@dataclass(frozen=True, slots=True)
class Interval(Node):
    """The discrete half-open interval [start, end)."""

    start: int
    end: int

    def __post_init__(self) -> None:
        if not (0 <= self.start < self.end):
            raise ValueError(f"interval needs 0 <= a < b, got [{self.start},{self.end})")


@dataclass(frozen=True, slots=True)
class Const(Node):
    """`true` (robustness +inf) or `false` (robustness -inf)."""

    value: bool


@dataclass(frozen=True, slots=True)
class Atom(Node):
    """A bare name: a named predicate, or a signal whose value is its robustness."""

    name: str


@dataclass(frozen=True, slots=True)
class Compare(Node):
    """A chain `e0 op0 e1 op1 e2 ...`, the conjunction of its adjacent comparisons."""

    terms: tuple[Expr, ...]
    ops: tuple[str, ...]

    def __post_init__(self) -> None:
        if len(self.terms) != len(self.ops) + 1 or not self.ops:
            raise ValueError("Compare needs n+1 terms for n >= 1 operators")
        for op in self.ops:
            if op not in ("<", "<=", ">", ">="):
                raise ValueError(f"unknown comparison {op!r}")


@dataclass(frozen=True, slots=True)
class Not(Node):
    arg: Formula


@dataclass(frozen=True, slots=True)
class And(Node):
    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Or(Node):
    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Implies(Node):
    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Iff(Node):
    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Eventually(Node):
    interval: Interval
    arg: Formula


@dataclass(frozen=True, slots=True)
class Always(Node):
    interval: Interval
    arg: Formula


@dataclass(frozen=True, slots=True)
class Until(Node):
    """`left U[a,b) right`: right holds at some t' in [t+a, t+b), left on [t, t')."""

    interval: Interval
    left: Formula
    right: Formula


Formula: TypeAlias = (
    Const | Atom | Compare | Not | And | Or | Implies | Iff | Eventually | Always | Until
)
FORMULA_TYPES = (Const, Atom, Compare, Not, And, Or, Implies, Iff, Eventually, Always, Until)
EXPR_TYPES = (Num, Var, Neg, BinOp)

BINARY_TYPES = (And, Or, Implies, Iff)
TEMPORAL_TYPES = (Eventually, Always, Until)


def children(node: Formula) -> tuple[Formula, ...]:
    """The direct sub-formulas of a formula node."""
    match node:
        case Not(arg=a) | Eventually(arg=a) | Always(arg=a):
            return (a,)
        case And(left=l, right=r) | Or(left=l, right=r) | Implies(left=l, right=r):
            return (l, r)
        case Iff(left=l, right=r) | Until(left=l, right=r):
            return (l, r)
        case _:
            return ()


def expr_children(node: Expr) -> tuple[Expr, ...]:
    match node:
        case Neg(arg=a):
            return (a,)
        case BinOp(left=l, right=r):
            return (l, r)
        case _:
            return ()


def depth(node: Formula) -> int:
    """Nesting depth of a formula (an atom has depth 1), computed without recursion."""
    best = 0
    stack: list[tuple[Formula, int]] = [(node, 1)]
    while stack:
        current, d = stack.pop()
        best = max(best, d)
        stack.extend((child, d + 1) for child in children(current))
    return best


def size_and_depth(node: Formula) -> tuple[int, int]:
    """Number of nodes and nesting depth of the formula as a tree, computed over the shared
    structure (memoised by identity): linear in the distinct nodes even when a formula built by
    inlining predicates shares sub-formulas exponentially often."""
    memo: dict[int, tuple[int, int]] = {}
    stack: list[tuple[Formula, bool]] = [(node, False)]
    while stack:
        current, ready = stack.pop()
        if id(current) in memo:
            continue
        kids = children(current)
        if ready or not kids:
            sizes = [memo[id(c)] for c in kids]
            memo[id(current)] = (
                1 + sum(s for s, _ in sizes),
                1 + max((d for _, d in sizes), default=0),
            )
        else:
            stack.append((current, True))
            stack.extend((c, False) for c in kids if id(c) not in memo)
    return memo[id(node)]


def walk(node: Formula) -> list[Formula]:
    """All sub-formulas, parents before children, without recursion."""
    out: list[Formula] = []
    stack = [node]
    while stack:
        current = stack.pop()
        out.append(current)
        stack.extend(reversed(children(current)))
    return out


def walk_expr(node: Expr) -> list[Expr]:
    out: list[Expr] = []
    stack = [node]
    while stack:
        current = stack.pop()
        out.append(current)
        stack.extend(reversed(expr_children(current)))
    return out


def names(node: Formula) -> tuple[set[str], set[str]]:
    """The names a formula uses: (bare atoms, signals inside comparisons)."""
    atoms: set[str] = set()
    variables: set[str] = set()
    for sub in walk(node):
        if isinstance(sub, Atom):
            atoms.add(sub.name)
        elif isinstance(sub, Compare):
            for term in sub.terms:
                variables.update(e.name for e in walk_expr(term) if isinstance(e, Var))
    return atoms, variables
