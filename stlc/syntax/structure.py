"""Structure of the AST beyond its nodes (stlc.syntax.ast): the distinct sub-formulas in
post-order, and the size and nesting depth of a formula, over its shared structure, without
recursion."""

from __future__ import annotations

from collections.abc import Callable
from functools import wraps
from typing import Any, TypeVar

from stlc.syntax.ast import FORMULA_TYPES, And, Expr, Formula, Node, Or, children, node_operands

R = TypeVar("R")

#: How many formulas `by_identity` remembers per function (the oldest is forgotten first).
CACHE_SIZE = 256


def by_identity(fn: Callable[[Formula], R]) -> Callable[[Formula], R]:
    """`fn` remembered per formula object: the AST is immutable, so a value computed once holds
    for the object's life. The cache holds the object itself, so that no other object can take
    its id while the entry lives. Formulas are evaluated over and over on one object (a
    wrapper's window, step after step), where walking the tree each time was much of the cost."""
    cache: dict[int, tuple[Formula, Any]] = {}

    @wraps(fn)
    def remembered(node: Formula) -> R:
        hit = cache.get(id(node))
        if hit is not None:  # the entry holds the object: no other can have its id
            return hit[1]
        value = fn(node)
        if len(cache) >= CACHE_SIZE:
            cache.pop(next(iter(cache)), None)
        cache[id(node)] = (node, value)
        return value

    return remembered


@by_identity
def postorder(node: Formula) -> tuple[Formula, ...]:
    """The distinct sub-formulas of `node` (by identity), each after its children; iterative,
    linear in the distinct nodes however much they are shared (and remembered per object)."""
    order: list[Formula] = []
    seen: set[int] = set()
    stack: list[tuple[Formula, bool]] = [(node, False)]
    while stack:
        current, ready = stack.pop()
        if ready:
            order.append(current)
            continue
        if id(current) in seen:
            continue
        seen.add(id(current))
        stack.append((current, True))
        stack.extend((c, False) for c in children(current) if id(c) not in seen)
    return tuple(order)


def size_and_depth(node: Formula | Expr, arithmetic: bool = False) -> tuple[int, int]:
    """Number of nodes of the formula as a tree (its arithmetic too with `arithmetic`), and its
    nesting depth by the parser's rule (stlc.syntax.parser): an operator adds one level to its
    deepest operand, arithmetic included, except along a chain of one operator on the left spine
    (`a & b & c` is one level). Computed over the shared structure: linear in the distinct nodes
    even when a formula (built by inlining predicates, or by hand) shares sub-formulas
    exponentially often."""
    memo: dict[int, tuple[int, int]] = {}
    order: list[Node] = []
    seen: set[int] = set()
    stack: list[tuple[Node, bool]] = [(node, False)]
    while stack:  # the distinct nodes, formulas and expressions, each after its operands
        current, ready = stack.pop()
        if ready:
            order.append(current)
        elif id(current) not in seen:
            seen.add(id(current))
            stack.append((current, True))
            stack.extend((c, False) for c in node_operands(current) if id(c) not in seen)
    for current in order:
        size, depth = int(arithmetic or isinstance(current, FORMULA_TYPES)), 1
        for i, c in enumerate(node_operands(current)):
            s, d = memo[id(c)]
            size += s
            chained = i == 0 and isinstance(current, And | Or) and type(c) is type(current)
            depth = max(depth, d if chained else d + 1)
        memo[id(current)] = (size, depth)
    return memo[id(node)]
