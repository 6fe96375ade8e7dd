"""Exact dynamic programming over the flag state with a time index, under the known model.

The flag state (node, flags, g) is an exact monitor of phi on the newest window (stlc.learn.
flag) but has no time index and does not remember whether Phi is already decided, so it is
not a sufficient statistic for the objective. Adding the time k and one small memory `aux`
makes it one; backward induction over (k, node, flags, g, aux) is then exact over all
history-dependent policies. Window j = e - tau + 1 is decided at window end e (after s_e);
windows before 0 read the start node (hold padding), decided at e = 0.

Three events, over the windows j in [lo, T - 1]:

* "sat", Phi itself (lo = 0, the predicate is phi);
* "robust", theta-(Phi) >= delta of Definition 2 with Phi true: Phi at every t' in
  [-delta, 0] (lo = -delta, predicate phi);
* "flag", the authors' criterion (Proposition 1 with rb = TRB): G: every window TRB; F: some
  window TRB (lo = 0, predicate TRB).

For G the memory is "not yet violated" (a violated state is dead, value 0). For F it is the
age of the newest window in [lo, ...] where the predicate held, capped at T; the range
[t', t' + T - 1] of t' closes at window t' + T - 1, which must then see an age below T.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from stlc.errors import StlcError
from stlc.learn.flag import FlagMachine
from stlc.worlds.world import World

EVENTS = ("sat", "robust", "flag")
DEAD = -1


@dataclass(frozen=True)
class FlagValues:
    """Probabilities of the three events (the optimum, or one policy's exact value)."""

    pr_sat: float
    """Pr[Phi]."""
    pr_robust: float
    """Pr[theta-(Phi) >= delta] (Definition 2, Phi true)."""
    pr_flag: float
    """Pr[the authors' flag criterion]."""

    def to_json(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class Tracker:
    """The memory of one event: per window end e, aux' = table[e][aux, bit] (DEAD = -1)."""

    n_aux: int
    start: int  # aux after e = 0, or DEAD
    tables: tuple[NDArray[np.int64], ...]  # one (n_aux, 2) table per end e = 1..last
    predicate: NDArray[np.bool_]  # per flag combination: phi or TRB


def check_exact(machine: FlagMachine, world: World) -> None:
    """The flags monitor phi exactly only with equal inner intervals and a start in no P_i."""
    if len(set(machine.taus)) != 1:
        raise StlcError(
            f"the flag state is exact only with equal inner intervals, got {machine.taus}"
        )
    if machine.pattern[world.start]:
        raise StlcError("the flag state is exact only when the start satisfies no predicate")


def tracker(machine: FlagMachine, event: str) -> Tracker:
    """The memory and its per-window-end transitions for one event."""
    if event not in EVENTS:
        raise StlcError(f"unknown event {event!r} (expected one of {list(EVENTS)})")
    T, tau = machine.T, machine.tau
    lo = -machine.delta if event == "robust" else 0
    predicate = machine.trb if event == "flag" else machine.phi
    last = T + tau - 2
    n_aux = 1 if machine.outer == "G" else T + 1

    def window(aux: int, j: int, bit: bool) -> int:
        if aux == DEAD or not lo <= j <= T - 1:
            return aux
        if machine.outer == "G":
            return aux if bit else DEAD
        age = 0 if bit else min(aux + 1, T)
        return DEAD if lo <= j - T + 1 <= 0 and age >= T else age

    start = 0 if machine.outer == "G" else T  # F: no window seen yet
    for j in range(lo, 2 - tau):  # the windows j <= 1 - tau read only the start node
        start = window(start, j, bool(predicate[machine.initial]))
    tables = []
    for e in range(1, last + 1):
        tab = np.array([[window(a, e - tau + 1, b) for b in (False, True)] for a in range(n_aux)])
        tables.append(tab.astype(np.int64))
    return Tracker(n_aux, start, tuple(tables), predicate)


def _backward(
    machine: FlagMachine, world: World, tr: Tracker, policy: NDArray[np.float64] | None
) -> float:
    """The event's probability from the start: max over actions, or under `policy`."""
    if tr.start == DEAD:
        return 0.0
    n, c = world.n_nodes, machine.n_combos
    value = np.ones((n, c, tr.n_aux + 1))  # layer `last`; slot n_aux is the dead one
    value[:, :, tr.n_aux] = 0.0
    nf = machine.next_flag[:, machine.pattern].T  # (n_nodes', n_combos): flags on arrival
    bit = tr.predicate[nf].astype(np.int64)
    succ = np.where(world.successors < 0, 0, world.successors)
    prob = world.probabilities
    rows = np.arange(n)[:, None, None]
    for tab in reversed(tr.tables):
        aux = np.where(tab < 0, tr.n_aux, tab)  # (n_aux, 2)
        nxt = aux[np.arange(tr.n_aux)[None, None, :], bit[:, :, None]]  # (n', c, n_aux)
        arrive = value[rows, nf[:, :, None], nxt]  # (n', c, n_aux)
        q = np.einsum("nak,nakcx->nacx", prob, arrive[succ])  # (n, a, c, n_aux)
        best = q.max(axis=1) if policy is None else np.einsum("nca,nacx->ncx", policy, q)
        value = np.concatenate([best, np.zeros((n, c, 1))], axis=2)
    return float(value[world.start, machine.initial, tr.start])


def flag_optimum(machine: FlagMachine, world: World) -> FlagValues:
    """max Pr of each event over all history-dependent policies (the known model)."""
    check_exact(machine, world)
    return FlagValues(*(_backward(machine, world, tracker(machine, e), None) for e in EVENTS))


def policy_values(machine: FlagMachine, world: World, policy: NDArray[np.float64]) -> FlagValues:
    """The exact event probabilities of a stationary flag-state policy, given as action
    probabilities of shape (n_nodes, n_combos, n_actions)."""
    check_exact(machine, world)
    shape = (world.n_nodes, machine.n_combos, world.n_actions)
    if policy.shape != shape or not np.allclose(policy.sum(axis=2), 1.0):
        raise StlcError(f"a flag-state policy is a distribution of shape {shape}")
    return FlagValues(*(_backward(machine, world, tracker(machine, e), policy) for e in EVENTS))


def policy_value(
    machine: FlagMachine, world: World, policy: NDArray[np.float64], event: str
) -> float:
    """The exact probability of one event ("sat", "robust" or "flag") under `policy`."""
    check_exact(machine, world)
    return _backward(machine, world, tracker(machine, event), policy)


def greedy_policy(q: NDArray[np.float64], seen: NDArray[np.bool_]) -> NDArray[np.float64]:
    """The follow-up's test policy: uniform over the maximal Q values of a seen state,
    uniform over all actions at an unseen one (its Q row is all zeros)."""
    best = q == q.max(axis=2, keepdims=True)
    best[~seen] = True
    return best / best.sum(axis=2, keepdims=True)
