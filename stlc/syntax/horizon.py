"""Horizons: how many consecutive samples a formula reads to decide its value at one instant.

hrz counts samples (docs/paper-notes.md 2): hrz(atom) = 1, Boolean operators take the max of
their children, F[a,b) and G[a,b) give b - 1 + hrz(arg), U[a,b) gives
b - 1 + max(hrz(left), hrz(right)). So `G[0,2) Goal` has hrz 2 and `F[0,3) A & F[0,3) B` hrz 3.
Computed over the shared structure of the AST (memoised by node), without recursion.
"""

from __future__ import annotations

from stlc.syntax import ast as A


def hrz(formula: A.Formula) -> int:
    """The number of consecutive samples `formula` reads to decide its value at one instant."""
    memo: dict[int, int] = {}
    for node in A.postorder(formula):
        widest = max((memo[id(c)] for c in A.children(node)), default=1)
        if isinstance(node, A.Eventually | A.Always | A.Until):
            widest += node.interval.end - 1
        memo[id(node)] = widest
    return memo[id(formula)]
