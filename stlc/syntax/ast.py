"""The immutable AST of stlc formulas and arithmetic expressions.

Every node is a frozen, slotted dataclass with structural equality; the source `span` is
carried along for diagnostics but excluded from `==` and `hash`. Surface operators stay
nodes of their own (`Or`, `Implies`, `Iff`, `Eventually`, ...) so that printing and error
messages show what the user wrote. Invariants the parser guarantees and the constructors check:
`Num.value` is finite and >= 0 (a minus sign is a `Neg` node), intervals are half-open
`[start, end)` with integers 0 <= start < end, a `Call` names a function of FUNCTIONS with its
number of arguments, and only the past-time operators (`Once`, `Historically`, `Since`) may
have no interval (None: the whole past).

Formulas are often DAGs (a predicate used twice is one shared node), and a chain `a & b & c`
is a left-deep tree. Nothing here recurses or grows with sharing: a node's hash is computed
once, from its children's, when it is built; equality walks pairs with an explicit stack and
skips pairs it has seen; `operands` flattens a chain of one operator without recursion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, TypeAlias


@dataclass(frozen=True, slots=True)
class Span:
    """Where a node starts in its source text (1-based line and column)."""

    line: int
    column: int


@dataclass(frozen=True, slots=True, eq=False)
class Node:
    """Base of all AST nodes; holds the optional source span and the cached hash."""

    span: Span | None = field(default=None, compare=False, repr=False, kw_only=True)
    _hash: int = field(default=0, init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        self._check()
        _seal(self)

    def _check(self) -> None:
        """Raise ValueError if the fields break the node's invariant (none by default)."""

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Node):
            return NotImplemented
        return equal(self, other)


_COMPARED: dict[type, tuple[str, ...]] = {}


def _compared(kind: type) -> tuple[str, ...]:
    names = _COMPARED.get(kind)
    if names is None:
        names = _COMPARED[kind] = tuple(f.name for f in fields(kind) if f.compare)
    return names


def _seal(node: Node) -> None:
    """Compute the node's hash from its fields (children's hashes are already cached)."""
    values = tuple(getattr(node, name) for name in _compared(type(node)))
    object.__setattr__(node, "_hash", hash((type(node).__name__, values)))


def equal(a: Node, b: Node) -> bool:
    """Structural equality (spans excluded), iterative, each pair of nodes compared once."""
    stack: list[tuple[Any, Any]] = [(a, b)]
    seen: set[tuple[int, int]] = set()
    while stack:
        x, y = stack.pop()
        if x is y:
            continue
        if type(x) is not type(y) or x._hash != y._hash:
            return False
        if (id(x), id(y)) in seen:
            continue
        seen.add((id(x), id(y)))
        for name in _compared(type(x)):
            u, v = getattr(x, name), getattr(y, name)
            if isinstance(u, tuple) and isinstance(v, tuple):
                if len(u) != len(v):
                    return False
                pairs = list(zip(u, v, strict=True))
            else:
                pairs = [(u, v)]
            for p, q in pairs:
                if isinstance(p, Node) and isinstance(q, Node):
                    stack.append((p, q))
                elif isinstance(p, Node) or isinstance(q, Node) or p != q:
                    return False
    return True


# ---------------------------------------------------------------- arithmetic expressions


@dataclass(frozen=True, slots=True, eq=False)
class Num(Node):
    value: float

    def _check(self) -> None:
        if not (math.isfinite(self.value) and self.value >= 0):
            raise ValueError(f"Num needs a finite value >= 0, got {self.value!r}")


@dataclass(frozen=True, slots=True, eq=False)
class Var(Node):
    """A signal used as a number inside a comparison."""

    name: str


@dataclass(frozen=True, slots=True, eq=False)
class Neg(Node):
    arg: Expr


@dataclass(frozen=True, slots=True, eq=False)
class BinOp(Node):
    op: str  # one of + - * /
    left: Expr
    right: Expr

    def _check(self) -> None:
        if self.op not in ("+", "-", "*", "/"):
            raise ValueError(f"unknown arithmetic operator {self.op!r}")


#: The functions an expression may call, with their number of arguments.
FUNCTIONS: dict[str, int] = {"abs": 1, "min": 2, "max": 2}


@dataclass(frozen=True, slots=True, eq=False)
class Call(Node):
    """`abs(e)`, `min(e1, e2)` or `max(e1, e2)`: a function of FUNCTIONS applied to its
    arguments, sample by sample."""

    func: str
    args: tuple[Expr, ...]

    def _check(self) -> None:
        arity = FUNCTIONS.get(self.func)
        if arity is None:
            raise ValueError(f"unknown function {self.func!r}")
        if len(self.args) != arity:
            raise ValueError(f"{self.func} takes {arity} arguments, got {len(self.args)}")


Expr: TypeAlias = Num | Var | Neg | BinOp | Call


# ---------------------------------------------------------------- formulas


@dataclass(frozen=True, slots=True, eq=False)
class Interval(Node):
    """The discrete half-open interval [start, end)."""

    start: int
    end: int

    def _check(self) -> None:
        if not (0 <= self.start < self.end):
            raise ValueError(f"interval needs 0 <= a < b, got [{self.start},{self.end})")


@dataclass(frozen=True, slots=True, eq=False)
class Const(Node):
    """`true` (robustness +inf) or `false` (robustness -inf)."""

    value: bool


@dataclass(frozen=True, slots=True, eq=False)
class Atom(Node):
    """A bare name: a named predicate, or a signal whose value is its robustness."""

    name: str


@dataclass(frozen=True, slots=True, eq=False)
class Compare(Node):
    """A chain `e0 op0 e1 op1 e2 ...`, the conjunction of its adjacent comparisons."""

    terms: tuple[Expr, ...]
    ops: tuple[str, ...]

    def _check(self) -> None:
        if len(self.terms) != len(self.ops) + 1 or not self.ops:
            raise ValueError("Compare needs n+1 terms for n >= 1 operators")
        for op in self.ops:
            if op not in ("<", "<=", ">", ">="):
                raise ValueError(f"unknown comparison {op!r}")


@dataclass(frozen=True, slots=True, eq=False)
class Not(Node):
    arg: Formula


@dataclass(frozen=True, slots=True, eq=False)
class Binary(Node):
    """Base of the binary connectives."""

    left: Formula
    right: Formula


class And(Binary):
    """min, the Boolean and; `a & b & c` is a chain along the left spine."""

    __slots__ = ()


class Or(Binary):
    """max, the Boolean or; chains like And."""

    __slots__ = ()


class Implies(Binary):
    """`a -> b` is `!a | b` (right associative)."""

    __slots__ = ()


class Iff(Binary):
    """`a <-> b`: both or neither, max(min(a, b), min(-a, -b))."""

    __slots__ = ()


@dataclass(frozen=True, slots=True, eq=False)
class Temporal(Node):
    """Base of F and G: an interval and an argument."""

    interval: Interval
    arg: Formula


class Eventually(Temporal):
    """`F[a,b) arg`: the max of arg over [t + a, t + b)."""

    __slots__ = ()


class Always(Temporal):
    """`G[a,b) arg`: the min of arg over [t + a, t + b)."""

    __slots__ = ()


@dataclass(frozen=True, slots=True, eq=False)
class Until(Node):
    """`left U[a,b) right`: right holds at some t' in [t+a, t+b), left on [t, t')."""

    interval: Interval
    left: Formula
    right: Formula


# ---------------------------------------------------------------- past-time operators


@dataclass(frozen=True, slots=True, eq=False)
class PastTemporal(Node):
    """Base of O and H: an interval (None: unbounded, the whole past) and an argument."""

    interval: Interval | None
    arg: Formula


class Once(PastTemporal):
    """`O[a,b) arg`: the max of arg over [t - b + 1, t - a]; `O arg`: over [0, t]."""

    __slots__ = ()


class Historically(PastTemporal):
    """`H[a,b) arg`: the min of arg over [t - b + 1, t - a]; `H arg`: over [0, t]."""

    __slots__ = ()


@dataclass(frozen=True, slots=True, eq=False)
class Since(Node):
    """`left S[a,b) right`: right held at some t' with t - t' in [a, b) (any t' <= t when the
    interval is None), and left on (t', t]: the mirror image of Until."""

    interval: Interval | None
    left: Formula
    right: Formula


_Connective: TypeAlias = Not | And | Or | Implies | Iff
_Temporal: TypeAlias = Eventually | Always | Until | Once | Historically | Since
Formula: TypeAlias = Const | Atom | Compare | _Connective | _Temporal
EXPR_TYPES = (Num, Var, Neg, BinOp, Call)
TEMPORAL_TYPES = (Eventually, Always, Until)
PAST_TYPES = (Once, Historically, Since)
FORMULA_TYPES = (Const, Atom, Compare, Not, And, Or, Implies, Iff, *TEMPORAL_TYPES, *PAST_TYPES)


def children(node: Formula) -> tuple[Formula, ...]:
    """The direct sub-formulas of a formula node."""
    match node:
        case Not(arg=a) | Eventually(arg=a) | Always(arg=a) | Once(arg=a) | Historically(arg=a):
            return (a,)
        case And(left=l, right=r) | Or(left=l, right=r) | Implies(left=l, right=r):
            return (l, r)
        case Iff(left=l, right=r) | Until(left=l, right=r) | Since(left=l, right=r):
            return (l, r)
        case _:
            return ()


def expr_children(node: Expr) -> tuple[Expr, ...]:
    match node:
        case Neg(arg=a):
            return (a,)
        case BinOp(left=l, right=r):
            return (l, r)
        case Call(args=args):
            return args
        case _:
            return ()


def operands(node: And | Or) -> list[Formula]:
    """The operands of a chain of one operator along its left spine, left to right:
    `a & b & c` (parsed as And(And(a, b), c)) gives [a, b, c]; a right operand of the same
    operator, as in `a & (b & c)`, is one operand. Iterative."""
    kind = type(node)
    rights: list[Formula] = []
    current: Formula = node
    while type(current) is kind:
        assert isinstance(current, And | Or)
        rights.append(current.right)
        current = current.left
    return [current, *reversed(rights)]


def node_operands(node: Node) -> tuple[Node, ...]:
    """The direct operands of any node: sub-formulas, the terms of a comparison, the operands of
    arithmetic."""
    if isinstance(node, Compare):
        return node.terms
    if isinstance(node, EXPR_TYPES):
        return expr_children(node)
    if isinstance(node, FORMULA_TYPES):
        return children(node)
    return ()


def walk(node: Formula) -> list[Formula]:
    """The distinct sub-formulas (by identity), parents before children, without recursion:
    linear in the distinct nodes however much they are shared."""
    return _preorder(node, children)


def walk_expr(node: Expr) -> list[Expr]:
    """The distinct sub-expressions (by identity), parents before children, without recursion."""
    return _preorder(node, expr_children)


def _preorder(node: Any, operands: Any) -> list[Any]:
    out: list[Any] = []
    seen: set[int] = set()
    stack = [node]
    while stack:
        current = stack.pop()
        if id(current) not in seen:
            seen.add(id(current))
            out.append(current)
            stack.extend(reversed(operands(current)))
    return out


def names(node: Formula) -> tuple[set[str], set[str]]:
    """The names a formula uses: (bare atoms, signals inside comparisons); linear in the
    distinct nodes."""
    everything = _preorder(node, node_operands)
    atoms = {n.name for n in everything if isinstance(n, Atom)}
    return atoms, {n.name for n in everything if isinstance(n, Var)}
