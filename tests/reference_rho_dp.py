"""max E[rho_delta(Phi)] by a literal dynamic program, for the tests: no window machine, no
classes, no mids, no clamping or forgetting.

Phi = F[0,H) phi or G[0,H) phi with phi a Boolean combination (and, or) of F[0,w) / G[0,w) over
formulas free of time (the follow-up's three tasks). Each such leaf's rho at every world node
comes from stlc's offline semantics; the state after sample e is (e, the node, the leaves'
values on the last h - 1 samples, M_0..M_delta as floats), with M_d the running min (G) or max
(F) of phi's value over the windows delay d counts, exactly as rho_delta is defined: under delay
d phi at formula time t reads samples t - d .. t - d + h - 1 (s_0 before the start), and
rho_delta = min_d rho(Phi, the trace delayed by d). Expectimax over that state, memoised.
"""

from __future__ import annotations

import functools
import math

import numpy as np

import stlc
from stlc.compiler.exact import compile_exact
from stlc.syntax import ast as A
from stlc.worlds.world import World


def _parts(phi: A.Formula) -> tuple[str, list[tuple[str, int, A.Formula]]]:
    """phi as (combiner, [(F or G, w, the formula free of time under it)])."""
    if isinstance(phi, A.And | A.Or):
        parts = [_parts(x)[1][0] for x in A.operands(phi)]
        return ("and" if isinstance(phi, A.And) else "or"), parts
    if isinstance(phi, A.Eventually | A.Always):
        kind = "F" if isinstance(phi, A.Eventually) else "G"
        assert phi.interval.start == 0
        return "and", [(kind, phi.interval.end, phi.arg)]
    raise TypeError(f"not a follow-up task: {phi}")


def literal_rho_delta(world: World, f: stlc.SpecFormula, delta: int) -> float:
    """max over all policies of E[rho_delta(Phi)] from the world's start."""
    objective = compile_exact(f, "2", delta)
    combiner, parts = _parts(objective.inner)
    H, h, last, outer = objective.H, objective.hrz_inner, objective.last, objective.outer
    traces = {s: world.labels[:, j].reshape(-1, 1) for j, s in enumerate(world.signals)}
    leaf = np.column_stack(
        [
            [
                float(stlc.robustness(x, {s: c[u] for s, c in traces.items()}))
                for u in range(world.n_nodes)
            ]
            for _, _, x in parts
        ]
    )

    def phi(window: tuple[tuple[float, ...], ...]) -> float:
        """phi on h samples, oldest first: each F/G[0,w) reads the first w."""
        out = []
        for i, (kind, w, _) in enumerate(parts):
            column = [sample[i] for sample in window[:w]]
            out.append(max(column) if kind == "F" else min(column))
        return min(out) if combiner == "and" else max(out)

    def fold(m: tuple[float, ...], e: int, value: float) -> tuple[float, ...]:
        out = list(m)
        for d in range(delta + 1):
            # the window ending at e serves delay d at formula time t = e + d - h + 1; every
            # window ending at e <= 0 reads only s_0 (they are the one at e = 0): some does
            # when t = 0 gives e = d - h + 1 <= 0
            counts = 0 <= e + d - h + 1 <= H - 1 if e > 0 else d - h + 1 >= 0
            if counts:
                out[d] = min(out[d], value) if outer == "G" else max(out[d], value)
        return tuple(out)

    @functools.cache
    def value(e: int, node: int, history: tuple, m: tuple[float, ...]) -> float:
        if e == last:
            return min(m)
        best = -math.inf
        for a in range(world.n_actions):
            total = 0.0
            for s, p in zip(world.successors[node, a], world.probabilities[node, a], strict=True):
                if s < 0:
                    continue
                window = (*history, tuple(leaf[s]))
                nxt = fold(m, e + 1, phi(window))
                total += p * value(e + 1, int(s), window[1:], nxt)
            best = max(best, total)
        return best

    start = tuple(leaf[world.start])
    unset = (math.inf if outer == "G" else -math.inf,) * (delta + 1)
    m0 = fold(unset, 0, phi((start,) * h))
    return value(0, world.start, (start,) * (h - 1), m0)
