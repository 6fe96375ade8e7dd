"""Structural maps over the AST: rebuild a formula with some of its leaves replaced.

The rebuild is a post-order walk with an explicit stack over the DAG (each distinct node is
rebuilt once, and shared nodes stay shared), so neither depth nor long chains of one operator
reach Python's recursion limit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from stlc.syntax import ast as A
from stlc.syntax.structure import postorder


def rebuild(node: A.Formula, leaf: Callable[[A.Formula], A.Formula | None]) -> A.Formula:
    """`node` with every sub-formula x for which `leaf(x)` is not None replaced by it (spans
    kept); nodes whose children did not change are reused."""
    done: dict[int, A.Formula] = {}
    for current in postorder(node):
        replacement = leaf(current)
        if replacement is None:
            replacement = _with_children(current, [done[id(c)] for c in A.children(current)])
        done[id(current)] = replacement
    return done[id(node)]


def _with_children(node: A.Formula, kids: list[A.Formula]) -> A.Formula:
    if all(new is old for new, old in zip(kids, A.children(node), strict=True)):
        return node
    match node:
        case A.Not() | A.Eventually() | A.Always() | A.Once() | A.Historically():
            return replace(node, arg=kids[0])
        case A.And() | A.Or() | A.Implies() | A.Iff() | A.Until() | A.Since():
            return replace(node, left=kids[0], right=kids[1])
    return node


def substitute_atoms(node: A.Formula, bodies: dict[str, A.Formula]) -> A.Formula:
    """Replace every atom named in `bodies` by its body (bodies must already be expanded)."""
    return rebuild(node, lambda x: bodies.get(x.name) if isinstance(x, A.Atom) else None)
