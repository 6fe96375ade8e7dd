"""Structural maps over the AST: rebuild a formula with its children replaced."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from stlc.syntax import ast as A


def map_children(node: A.Formula, f: Callable[[A.Formula], A.Formula]) -> A.Formula:
    """The node with `f` applied to each direct sub-formula (span kept)."""
    match node:
        case A.Not(arg=a) | A.Eventually(arg=a) | A.Always(arg=a):
            return replace(node, arg=f(a))
        case A.And() | A.Or() | A.Implies() | A.Iff() | A.Until():
            return replace(node, left=f(node.left), right=f(node.right))
        case _:
            return node


def substitute_atoms(node: A.Formula, bodies: dict[str, A.Formula]) -> A.Formula:
    """Replace every atom named in `bodies` by its body (bodies must already be expanded)."""
    if isinstance(node, A.Atom) and node.name in bodies:
        return bodies[node.name]
    return map_children(node, lambda child: substitute_atoms(child, bodies))
