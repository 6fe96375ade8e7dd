"""The exact DP over the flag state: brute-force expectimax, stlc's product DP, the notes'
optima (docs/cfer.md, Table II)."""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np
import pytest

import stlc
from stlc.learn.flag import FlagMachine, flag_machine, flag_path
from stlc.learn.flag_optimum import FlagValues, flag_optimum, greedy_policy, policy_values
from stlc.semantics.api import satisfied_batch, temporal_robustness_batch
from stlc.worlds.cfer import cfer_world
from stlc.worlds.world import World
from tests.test_cfer_flag import formula

SPECS = Path(__file__).resolve().parent.parent / "specs" / "cfer"


def _events(w: World, f: stlc.SpecFormula, m: FlagMachine, paths: list[tuple[int, ...]]):  # type: ignore[no-untyped-def]
    """sat, theta- >= delta and the flag criterion of each full path, by direct semantics."""
    arr = np.array(paths, dtype=np.int64)
    trace = w.trace(arr)
    sat = satisfied_batch(f.expanded, trace)
    theta = temporal_robustness_batch(f.expanded, trace)
    robust = sat & (theta >= m.delta)
    T, tau = m.T, m.tau
    flag = []
    for path in arr:
        trb = m.trb[flag_path(m, path)][tau - 1 : T + tau - 1]  # windows j = 0..T-1
        flag.append(bool(trb.any() if m.outer == "F" else trb.all()))
    return {p: (bool(s), bool(r), g) for p, s, r, g in zip(paths, sat, robust, flag, strict=True)}


def brute_force(w: World, f: stlc.SpecFormula, m: FlagMachine, policy=None) -> FlagValues:  # type: ignore[no-untyped-def]
    """Expectimax over every history (or the expectation under a flag-state policy)."""
    last = m.T + m.tau - 2
    leaves: set[tuple[int, ...]] = set()

    def grow(path: tuple[int, ...]) -> None:
        if len(path) == last + 1:
            leaves.add(path)
            return
        for s in set(w.successors[path[-1]].ravel()) - {-1}:
            grow((*path, int(s)))

    grow((w.start,))
    ev = _events(w, f, m, sorted(leaves))

    @functools.cache
    def value(path: tuple[int, ...], k: int) -> float:
        if len(path) == last + 1:
            return float(ev[path][k])
        node = path[-1]
        q = [
            sum(
                p * value((*path, int(s)), k)
                for s, p in zip(w.successors[node, a], w.probabilities[node, a], strict=True)
                if s >= 0
            )
            for a in range(w.n_actions)
        ]
        if policy is None:
            return max(q)
        combo = flag_path(m, np.array(path))[-1]
        return float(np.dot(policy[node, combo], q))

    start = (w.start,)
    return FlagValues(value(start, 0), value(start, 1), value(start, 2))


TINY = [
    ("reaching", 2, 2, 0),
    ("reaching", 3, 2, 2),
    ("charging", 3, 2, 1),
    ("charging", 2, 3, 0),
    ("patrolling", 2, 4, 0),
    ("patrolling", 2, 4, 2),
]


@pytest.mark.parametrize("task, T, tau, delta", TINY)
def test_flag_dp_equals_expectimax(task: str, T: int, tau: int, delta: int) -> None:
    # from the centre cell every region is one move away, so no event is trivially 0
    w = dataclasses.replace(cfer_world(5), start=cfer_world(5).nodes.index((2, 2)))
    f = formula(task, tau, T)
    m = flag_machine(w, f, delta)
    got, want = flag_optimum(m, w), brute_force(w, f, m)
    assert 0.01 < got.pr_sat < 1
    for a, b in zip(got.to_json().values(), want.to_json().values(), strict=True):
        assert a == pytest.approx(b, abs=1e-12)
    rng = np.random.default_rng(delta)
    policy = rng.dirichlet(np.ones(9), size=(w.n_nodes, m.n_combos))
    got, want = policy_values(m, w, policy), brute_force(w, f, m, policy)
    for a, b in zip(got.to_json().values(), want.to_json().values(), strict=True):
        assert a == pytest.approx(b, abs=1e-12)


def test_greedy_policy_ties_and_unseen_states() -> None:
    q = np.zeros((1, 2, 3))
    q[0, 0] = [1.0, 2.0, 2.0]
    seen = np.array([[True, False]])
    assert greedy_policy(q, seen).tolist() == [[[0, 0.5, 0.5], [1 / 3, 1 / 3, 1 / 3]]]
