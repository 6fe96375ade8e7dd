"""The follow-up's learners on the flag state (docs/cfer.md): the compiled kernel against a
literal reference, counterfactual combinations, and learning on an easy cell."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stlc.errors import StlcError
from stlc.learn.flag import FlagMachine, flag_machine
from stlc.learn.flag_learn import (
    FlagProtocol,
    authors_protocol,
    counterfactual_combos,
    rollouts,
    train_flag,
)
from stlc.learn.flag_optimum import flag_optimum
from stlc.worlds.cfer import cfer_world
from stlc.worlds.world import World
from tests.test_cfer_flag import formula


def reference_train(m: FlagMachine, w: World, p: FlagProtocol, seed: int) -> np.ndarray:
    """The authors' loops written out literally, drawing from the rng in the kernel's order."""
    rng = np.random.default_rng(seed)
    c = m.n_combos
    q = np.zeros((w.n_nodes * c, w.n_actions))
    buffer: list[tuple[int, int, float, int]] = []
    cf = counterfactual_combos(m, p.counterfactuals)

    def update(s: int, a: int, r: float, s2: int) -> None:
        q[s, a] += p.lr * (r + p.gamma * q[s2].max() - q[s, a])

    for episode in range(p.episodes):
        eps = p.eps_end + (p.eps_start - p.eps_end) * math.exp(-episode / p.eps_decay)
        node, combo = w.start, m.initial
        for step in range(m.steps):
            s = node * c + combo
            ties = np.flatnonzero(q[s] == q[s].max())
            a = int(ties[int(rng.random() * len(ties))])
            if rng.random() <= eps:
                a = int(rng.random() * w.n_actions)
            new = w.step(node, a, rng.random())
            combo2 = int(m.next_flag[combo, m.pattern[new]])
            experience = (s, a, float(m.reward[combo2]), new * c + combo2)
            if p.algorithm != "naiveER":
                update(*experience)
            if p.algorithm == "naiveER":
                buffer.append(experience)
            if p.algorithm == "cfer":
                for k in cf:
                    k2 = int(m.next_flag[k, m.pattern[new]])
                    buffer.append((node * c + int(k), a, float(m.reward[k2]), new * c + k2))
            buffer = buffer[-p.buffer_size :]
            if p.algorithm != "naive" and step % p.period == 0 and buffer:
                for _ in range(p.batch):
                    update(*buffer[int(rng.random() * len(buffer))])
            node, combo = new, combo2
    return q


@pytest.mark.parametrize("algorithm", ["naive", "naiveER", "cfer"])
@pytest.mark.parametrize("counterfactuals", ["faithful", "corrected"])
def test_kernel_equals_the_literal_loops(algorithm: str, counterfactuals: str) -> None:
    w = cfer_world(5)
    m = flag_machine(w, formula("charging", 3, 4), 1)
    p = FlagProtocol(
        algorithm, episodes=25, buffer_size=50, batch=8, counterfactuals=counterfactuals
    )
    run = train_flag(m, w, p, seed=3)
    want = reference_train(m, w, p, seed=3)
    np.testing.assert_array_equal(run.q.reshape(want.shape), want)
    assert run.q_entries >= int((want != 0).any(axis=1).sum())


def test_counterfactual_combinations() -> None:
    w = cfer_world(5)
    charging = flag_machine(w, formula("charging", 20), 4)
    assert len(counterfactual_combos(charging, "faithful")) == 20 * 6  # tau skipped
    patrolling = flag_machine(w, formula("patrolling", 10), 2)
    faithful = counterfactual_combos(patrolling, "faithful")
    assert len(faithful) == 10 * 10 * 4
    decoded = {patrolling.decode(int(c)) for c in faithful}
    assert all(max(flags) < 10 for flags, _ in decoded)
    assert ((0, 0), 2) in decoded  # g = delta although phi fails: unreachable
    corrected = {patrolling.decode(int(c)) for c in counterfactual_combos(patrolling, "corrected")}
    assert ((10, 10), 2) in corrected and ((0, 0), 2) not in corrected
    assert ((10, 10), -1) not in corrected and ((0, 10), -1) in corrected
    assert len(corrected) == (11 * 11 - 10 * 10) + 10 * 10 * 3  # g >= 0 iff both hold


def test_protocols() -> None:
    assert authors_protocol("cfer", "charging", 10).episodes == 10000
    assert authors_protocol("cfer", "charging", 10).eps_decay == 1000
    assert authors_protocol("naive", "patrolling", 5) == FlagProtocol("naive")
    with pytest.raises(StlcError, match="unknown learner"):
        FlagProtocol("cfper")


def test_naive_er_learns_charging() -> None:
    w = cfer_world(5)
    f = formula("charging", 5)
    m = flag_machine(w, f, 2)
    run = train_flag(m, w, FlagProtocol("naiveER", episodes=600), seed=0, check_every=300)
    best = flag_optimum(m, w)
    assert run.curve[-1] == (600, run.final.pr_robust) and len(run.curve) == 2
    assert run.final.pr_robust > 0.9 * best.pr_robust
    sat, robust = rollouts(m, w, f, run, n=200, seed=1)
    assert robust > 0.8 and sat >= robust


def test_a_seed_fixes_the_run() -> None:
    w = cfer_world(5)
    m = flag_machine(w, formula("patrolling", 3, 4), 1)
    p = FlagProtocol("cfer", episodes=20)
    a, b = train_flag(m, w, p, seed=5), train_flag(m, w, p, seed=5)
    np.testing.assert_array_equal(a.q, b.q)
    assert not np.array_equal(a.q, train_flag(m, w, p, seed=6).q)
