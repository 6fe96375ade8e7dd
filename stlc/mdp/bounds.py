"""The range no window's value can leave, from phi's leaves alone: where the dynamic program of
Problem 2 may stop.

The optimum's dynamic program stops expanding a product state once min_d M_d reaches the extreme
of phi's values in the direction M moves (the max under F, the min under G): the objective
cannot change any more. Which values a machine lists depends on which windows it builds (every
window, for the time-free machine; only the counted ones, for the machine layered by sample), so
the extreme it lists does too, and a program that stops at different states sums its
probabilities in a different order. The bound here depends on phi and the world's labels only:
interval arithmetic over the range of each time-free sub-formula over the world's nodes, through
min, max and negation. Stopping only where the listed extreme is that bound makes the program the
same, float for float, whichever machine it reads.
"""

from __future__ import annotations

from stlc._arrays import Array
from stlc.mdp.machine import _compile, leaf_values
from stlc.syntax import ast as A
from stlc.worlds.world import World


def value_range(world: World, phi: A.Formula) -> tuple[float, float]:
    """(low, high): no window of the world's nodes gives phi a rho outside it."""
    ops, leaves = _compile(phi, whole=True)
    values = leaf_values(world, leaves, False)
    ranges: list[tuple[float, float]] = []
    for op in ops:
        kids = [ranges[k] for k in op.kids]
        if op.kind == "leaf":
            column = values[:, op.leaf]
            ranges.append((float(column.min()), float(column.max())))
        elif op.kind == "not":
            ranges.append((-kids[0][1], -kids[0][0]))
        elif op.kind == "and":
            ranges.append((min(k[0] for k in kids), min(k[1] for k in kids)))
        elif op.kind == "or":
            ranges.append((max(k[0] for k in kids), max(k[1] for k in kids)))
        elif op.kind == "implies":  # max(-a, b)
            ranges.append((max(-kids[0][1], kids[1][0]), max(-kids[0][0], kids[1][1])))
        elif op.kind == "iff":  # max(min(a, b), min(-a, -b)): within the widest of +-a, +-b
            width = max(abs(x) for k in kids for x in k)
            ranges.append((-width, width))
        elif op.kind in ("U", "S"):  # max over t' of min(r(t'), l over the window)
            (l_low, _), (r_low, r_high) = kids
            ranges.append((min(l_low, r_low), r_high))
        else:  # F, G, O, H: a max or min of the operand's values
            ranges.append(kids[0])
    return ranges[-1]


def stops_at_bound(world: World, phi: A.Formula, values: Array, outer: str) -> bool:
    """Whether the extreme of `values` in the direction M moves (ascending values; the max
    under F, the min under G) is phi's bound on the world, so the program may stop there."""
    low, high = value_range(world, phi)
    return bool(values[-1] == high) if outer == "F" else bool(values[0] == low)


__all__ = ["stops_at_bound", "value_range"]
