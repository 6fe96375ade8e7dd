"""The follow-up's flag state: an exact monitor of phi on the newest window (docs/cfer.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import stlc
from stlc.errors import FragmentError
from stlc.learn.flag import AUTHORS_REWARDS, flag_machine, flag_path
from stlc.semantics.api import satisfied_signal
from stlc.worlds.cfer import cfer_world

REGIONS = """signal x in [0, 1], y in [0, 1]
pred A := 0.6 < x < 1 & 0 < y < 0.4
pred B := 0 < x < 0.4 & 0.6 < y < 1
pred C := 0.6 < x < 1 & 0.6 < y < 1
"""
INNER = {
    "reaching": "F[0,{t}) A",
    "charging": "G[0,{t}) C",
    "patrolling": "F[0,{t}) A & F[0,{t}) B",
}
OUTER = {"reaching": "F", "charging": "F", "patrolling": "G"}


def formula(task: str, tau: int, T: int = 10) -> stlc.SpecFormula:
    inner = INNER[task].format(t=tau)
    text = REGIONS + f"spec phi := {OUTER[task]}[0,{T}) ({inner})\n"
    return stlc.loads_spec(text).select("phi")


def random_paths(n: int, count: int, length: int, seed: int) -> np.ndarray:
    """Node paths from the start under uniform random actions, sampled from the world."""
    w = cfer_world(n)
    rng = np.random.default_rng(seed)
    paths = np.empty((count, length), dtype=np.int64)
    for k in range(count):
        node = w.start
        for e in range(length):
            paths[k, e] = node
            node = w.step(node, int(rng.integers(9)), float(rng.random()))
    return paths


@pytest.mark.parametrize("task", ["reaching", "charging", "patrolling"])
@pytest.mark.parametrize("tau", [1, 2, 5, 10])
def test_flags_decide_the_newest_windows(task: str, tau: int) -> None:
    """After s_e, phi on the flags == phi on s_{e-tau+1..e} (padded with s0), and g == delta
    == phi on the windows ending at e - delta .. e, against stlc's semantics."""
    n = 5 if tau < 10 else 10
    w = cfer_world(n)
    f = formula(task, tau)
    inner = f.require_fragment().inner_expanded
    for delta in (0, 1, 3):
        machine = flag_machine(w, f, delta)
        for path in random_paths(n, 12, 40, seed=tau + 7 * delta):
            combos = flag_path(machine, path)
            padded = np.concatenate([np.full(tau - 1, path[0]), path])
            truth = satisfied_signal(inner, w.trace(padded))[: len(path)]
            assert np.array_equal(machine.phi[combos], truth)
            robust = [e >= delta and bool(truth[e - delta : e + 1].all()) for e in range(len(path))]
            assert np.array_equal(machine.trb[combos], robust)


def test_flag_ranges_updates_and_rewards() -> None:
    w = cfer_world(5)
    m = flag_machine(w, formula("charging", 3), 2)
    assert m.ops == ("G",) and m.taus == (3,) and m.n_combos == 4 * 4
    assert m.decode(m.initial) == ((0,), -1)
    inside = 1  # pattern bit of C
    c = m.initial
    seen = []
    for _ in range(6):
        c = int(m.next_flag[c, inside])
        seen.append(m.decode(c))
    assert seen == [((1,), -1), ((2,), -1), ((3,), 0), ((3,), 1), ((3,), 2), ((3,), 2)]
    assert m.decode(int(m.next_flag[c, 0])) == ((0,), -1)
    assert m.steps == 13
    assert AUTHORS_REWARDS["F"] == (1.0, -1.0)
    assert AUTHORS_REWARDS["G"] == (0.5 - math.exp(-50), -0.5)
    assert set(m.reward[m.trb]) == {1.0} and set(m.reward[~m.trb]) == {-1.0}
    p = flag_machine(w, formula("patrolling", 4), 0)
    assert p.ops == ("F", "F") and p.n_combos == 5 * 5 * 2
    both = p.encode((4, 4), -1)
    assert p.decode(int(p.next_flag[both, 0])) == ((3, 3), 0)  # neither region: count down
    assert p.decode(int(p.next_flag[p.encode((1, 2), 0), 0])) == ((0, 1), -1)
    assert p.reward[p.trb][0] == 0.5 - math.exp(-50) and set(p.reward[~p.trb]) == {-0.5}


def test_outside_the_flag_fragment_is_an_error() -> None:
    w = cfer_world(5)
    bad = stlc.loads_spec(REGIONS + "spec phi := F[0,10) F[1,4) A\n").select("phi")
    with pytest.raises(FragmentError, match="F\\[0,tau\\) P"):
        flag_machine(w, bad, 0)
