"""The flag state of the authors' follow-up: (world node, one flag per sub-formula, g), no time.

For Phi = F[0,T) phi or G[0,T) phi with phi a conjunction of F[0,tau) P_i / G[0,tau) P_i
(P_i a state formula), each flag is updated from the truth of P_i at the *new* node:

* G[0,tau) P: f' = min(f + 1, tau) if P else 0; the sub-formula holds iff f' == tau;
* F[0,tau) P: f' = tau if P else max(f - 1, 0); it holds iff f' > 0;
* g' = min(g + 1, delta) if every sub-formula holds on the new flags, else -1;
* a step is TRB ("temporally robust") iff g' == delta.

Initial flags are 0 and g = -1, not computed from the start node (exact when the start
satisfies no P_i, as in every task of the follow-up). The per-step reward is the authors'
getReward on TRB: +1 / -1 when the outer operator is F, 0.5 - e^-50 / -0.5 when it is G.

`FlagMachine` holds the tables: flag combinations are numbered in mixed radix (flags in
0..tau_i, g in -1..delta, g fastest), `next_flag[c, m]` is the combination after a move to a
node whose predicate pattern is the bitmask m. docs/cfer.md restates the rules.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stlc.errors import FragmentError
from stlc.semantics.api import satisfied_signal
from stlc.spec import SpecFormula
from stlc.syntax import ast as A
from stlc.worlds.world import World

#: getReward: (reward of a TRB step, reward of any other step) per outer operator.
AUTHORS_REWARDS = {"F": (1.0, -1.0), "G": (0.5 - math.exp(-50.0), -0.5)}


@dataclass(frozen=True, eq=False)
class FlagMachine:
    """The flag automaton of one formula and delta over one world."""

    outer: str  # "F" | "G"
    T: int  # the outer interval [0, T)
    ops: tuple[str, ...]  # "F" | "G" per inner sub-formula
    taus: tuple[int, ...]  # inner interval lengths
    delta: int
    pattern: NDArray[np.int64]  # (n_nodes,): bit i set iff P_i holds at the node
    next_flag: NDArray[np.int64]  # (n_combos, 2 ** n_sub)
    phi: NDArray[np.bool_]  # (n_combos,): the conjunction holds on the sub-formula flags
    trb: NDArray[np.bool_]  # (n_combos,): g == delta
    reward: NDArray[np.float64]  # (n_combos,): getReward of arriving in the combination
    initial: int  # flags 0, g = -1

    @property
    def n_combos(self) -> int:
        return len(self.phi)

    @property
    def tau(self) -> int:
        """The longest inner interval: hrz(phi)."""
        return max(self.taus)

    @property
    def steps(self) -> int:
        """Actions per episode in the follow-up: H = T + max(tau)."""
        return self.T + self.tau

    def decode(self, combo: int) -> tuple[tuple[int, ...], int]:
        """(flags, g) of a combination number."""
        g = combo % (self.delta + 2) - 1
        rest, flags = combo // (self.delta + 2), []
        for tau in reversed(self.taus):
            flags.append(rest % (tau + 1))
            rest //= tau + 1
        return tuple(int(f) for f in reversed(flags)), int(g)

    def encode(self, flags: tuple[int, ...], g: int) -> int:
        code = 0
        for f, tau in zip(flags, self.taus, strict=True):
            code = code * (tau + 1) + f
        return code * (self.delta + 2) + g + 1


def split_inner(formula: SpecFormula) -> tuple[str, int, list[tuple[str, int, A.Formula]]]:
    """(outer, T, [(op, tau, P), ...]) of F/G[0,T) (op[0,tau) P & ...), or a FragmentError."""
    frag = formula.require_fragment()
    parts: list[A.Formula] = []
    stack: list[A.Formula] = [frag.inner_expanded]
    while stack:
        node = stack.pop()
        if isinstance(node, A.And):
            stack += [node.right, node.left]
        else:
            parts.append(node)
    subs = []
    for part in parts:
        if not isinstance(part, A.Eventually | A.Always) or part.interval.start != 0:
            raise FragmentError(
                f"'{formula.name}': the flag state needs phi = a conjunction of "
                "F[0,tau) P and G[0,tau) P"
            )
        if _temporal(part.arg):
            raise FragmentError(f"'{formula.name}': a flag's P must be a state formula")
        subs.append(("F" if isinstance(part, A.Eventually) else "G", part.interval.end, part.arg))
    return frag.outer, frag.H, subs


def _temporal(node: A.Formula) -> bool:
    if isinstance(node, A.Temporal | A.Until):
        return True
    if isinstance(node, A.Not):
        return _temporal(node.arg)
    if isinstance(node, A.Binary):
        return _temporal(node.left) or _temporal(node.right)
    return False


def flag_machine(world: World, formula: SpecFormula, delta: int) -> FlagMachine:
    """The follow-up's flag automaton for `formula` and `delta` on `world`."""
    outer, T, subs = split_inner(formula)
    trace = {s: world.labels[:, j] for j, s in enumerate(world.signals)}
    pattern = np.zeros(world.n_nodes, dtype=np.int64)
    for i, (_, _, pred) in enumerate(subs):
        pattern |= satisfied_signal(pred, trace).astype(np.int64) << i
    ops = tuple(op for op, _, _ in subs)
    taus = tuple(tau for _, tau, _ in subs)
    subs_ot = list(zip(ops, taus, strict=True))
    flags = np.array(np.meshgrid(*[np.arange(t + 1) for t in taus], indexing="ij"))
    flags = flags.reshape(len(taus), -1).T  # (n_flag_combos, n_sub), mixed radix order
    sub_holds = _holds_all(ops, taus, flags)
    n_g = delta + 2
    g = np.arange(-1, delta + 1)
    nxt = np.empty((len(flags) * n_g, 1 << len(subs)), dtype=np.int64)
    for m in range(1 << len(subs)):
        new = np.stack(
            [_update(op, flags[:, i], t, bool(m >> i & 1)) for i, (op, t) in enumerate(subs_ot)],
            axis=1,
        )
        code = np.zeros(len(flags), dtype=np.int64)
        for i, t in enumerate(taus):
            code = code * (t + 1) + new[:, i]
        holds = _holds_all(ops, taus, new)
        g_new = np.where(holds[:, None], np.minimum(g[None, :] + 1, delta), -1)
        nxt[:, m] = (code[:, None] * n_g + g_new + 1).reshape(-1)
    phi = np.repeat(sub_holds, n_g)
    trb = np.tile(np.arange(-1, delta + 1) == delta, len(flags))
    good, bad = AUTHORS_REWARDS[outer]
    return FlagMachine(
        outer=outer,
        T=T,
        ops=ops,
        taus=taus,
        delta=delta,
        pattern=pattern,
        next_flag=nxt,
        phi=phi,
        trb=trb,
        reward=np.where(trb, good, bad),
        initial=0,  # flags 0 and g = -1
    )


def _update(op: str, f: NDArray[np.int64], tau: int, p: bool) -> NDArray[np.int64]:
    if op == "G":
        return np.minimum(f + 1, tau) if p else np.zeros_like(f)
    return np.full_like(f, tau) if p else np.maximum(f - 1, 0)


def _holds_all(
    ops: tuple[str, ...], taus: tuple[int, ...], flags: NDArray[np.int64]
) -> NDArray[np.bool_]:
    """Whether every sub-formula holds, per row of flags."""
    out = np.ones(len(flags), dtype=bool)
    for i, (op, tau) in enumerate(zip(ops, taus, strict=True)):
        out &= _holds(op, flags[:, i], tau)
    return out


def _holds(op: str, f: NDArray[np.int64], tau: int) -> NDArray[np.bool_]:
    return f == tau if op == "G" else f > 0


def flag_path(machine: FlagMachine, nodes: NDArray[np.int64]) -> NDArray[np.int64]:
    """The flag combinations after each node of a path (the first is the initial one)."""
    out = np.empty(len(nodes), dtype=np.int64)
    combo = machine.initial
    for e, node in enumerate(nodes):
        if e:
            combo = int(machine.next_flag[combo, machine.pattern[node]])
        out[e] = combo
    return out
