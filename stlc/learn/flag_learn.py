"""The follow-up's learners on the flag state: training and evaluation.

The protocols and their hyper-parameters are in stlc.learn.flag_protocol.

`train_flag` trains in blocks and, with `check_every`, records the exact value of the greedy
policy after each block (stlc.learn.flag_optimum): the learning curve without sampling noise.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import IntArray
from stlc.learn import flag_learn_kernel as K
from stlc.learn.flag import FlagMachine
from stlc.learn.flag_optimum import FlagValues, greedy_policy, policy_value, policy_values
from stlc.learn.flag_protocol import COUNTERFACTUALS, FlagProtocol, authors_protocol
from stlc.semantics.api import satisfied_batch, temporal_robustness_batch
from stlc.spec import SpecFormula
from stlc.worlds.world import World

ALGORITHMS = {"naive": K.NAIVE, "naiveER": K.NAIVE_ER, "cfer": K.CFER}


def counterfactual_combos(machine: FlagMachine, counterfactuals: str) -> NDArray[np.int64]:
    """The flag combinations CFER generates an experience for, at every step."""
    top = 0 if counterfactuals == "faithful" else 1
    out = []
    for flags in itertools.product(*[range(t + top) for t in machine.taus]):
        for g in range(-1, machine.delta + 1):
            c = machine.encode(tuple(flags), g)
            if counterfactuals == "faithful" or (g >= 0) == bool(machine.phi[c]):
                out.append(c)
    return np.array(out, dtype=np.int64)


def flag_tables(machine: FlagMachine, world: World) -> K.FlagTables:
    """The one record the flag kernels read (stlc.learn.flag_learn_kernel.FlagTables)."""
    return K.FlagTables(
        succ=world.successors,
        cum=world.cumulative,
        start=world.start,
        initial=machine.initial,
        pattern=machine.pattern,
        next_flag=machine.next_flag,
        reward=machine.reward,
        steps=machine.steps,
    )


@dataclass(frozen=True, eq=False)
class FlagRun:
    """A trained learner: its Q table, seen states and exact learning curve."""

    q: NDArray[np.float64]  # (n_nodes, n_combos, n_actions)
    seen: NDArray[np.bool_]  # (n_nodes, n_combos)
    curve: tuple[tuple[int, float], ...]  # (episodes done, exact Pr[theta- >= delta] of greedy)
    final: FlagValues  # the exact values of the final greedy policy

    @property
    def q_entries(self) -> int:
        return int(self.seen.sum())


def train_flag(
    machine: FlagMachine,
    world: World,
    protocol: FlagProtocol,
    seed: int,
    check_every: int | None = None,
) -> FlagRun:
    """Train one learner from a seeded np.random.Generator; with `check_every`, the curve
    holds the exact Pr[theta- >= delta] of the greedy policy after every block."""
    rng = np.random.default_rng(seed)
    n_states = world.n_nodes * machine.n_combos
    q = np.zeros((n_states, world.n_actions))
    seen = np.zeros(n_states, dtype=bool)
    buf = np.zeros((protocol.buffer_size, 3), dtype=np.int64)
    buf_r = np.zeros(protocol.buffer_size)
    fill = np.zeros(2, dtype=np.int64)
    p = protocol
    hp = np.array([p.lr, p.gamma, p.eps_start, p.eps_end, p.eps_decay, p.batch, p.period])
    cf = counterfactual_combos(machine, p.counterfactuals)
    tables, kind = flag_tables(machine, world), ALGORITHMS[p.algorithm]
    block = check_every or p.episodes
    curve = []
    done = 0
    while done < p.episodes:
        count = min(block, p.episodes - done)
        K.train_block(tables, kind, cf, hp, done, count, q, seen, buf, buf_r, fill, rng)
        done += count
        if check_every and done < p.episodes:
            policy = _greedy(machine, world, q, seen)
            curve.append((done, policy_value(machine, world, policy, "robust")))
    final = policy_values(machine, world, _greedy(machine, world, q, seen))
    if check_every:
        curve.append((done, final.pr_robust))
    shape = (world.n_nodes, machine.n_combos)
    return FlagRun(q.reshape(*shape, -1), seen.reshape(shape), tuple(curve), final)


def _greedy(
    machine: FlagMachine, world: World, q: NDArray[np.float64], seen: NDArray[np.bool_]
) -> NDArray[np.float64]:
    """The greedy policy of a flat Q table (ties uniform, unseen states uniform)."""
    shape = (world.n_nodes, machine.n_combos)
    return greedy_policy(q.reshape(*shape, -1), seen.reshape(shape))


def greedy_paths(
    machine: FlagMachine, world: World, run: FlagRun, n: int, seed: int | list[int]
) -> IntArray:
    """n greedy rollouts of H = T + tau steps as world nodes, shape (n, H + 1), as the
    follow-up tests (eps = 0, ties uniform, an unseen state uniform)."""
    rng = np.random.default_rng(seed)
    paths = np.empty((n, machine.steps + 1), dtype=np.int64)
    q = run.q.reshape(world.n_nodes * machine.n_combos, -1)
    K.greedy_paths(flag_tables(machine, world), q, n, rng, paths)
    return paths


def rollouts(
    machine: FlagMachine,
    world: World,
    f: SpecFormula,
    run: FlagRun,
    n: int = 500,
    seed: int = 0,
) -> tuple[float, float]:
    """(Pr[Phi], Pr[theta- >= delta]) over n greedy rollouts; the formula reads the first
    T + tau - 1 states."""
    paths = greedy_paths(machine, world, run, n, seed)
    trace = world.trace(paths[:, : machine.T + machine.tau - 1])
    sat = satisfied_batch(f.expanded, trace)
    theta = temporal_robustness_batch(f.expanded, trace)
    return float(sat.mean()), float((sat & (theta >= machine.delta)).mean())


__all__ = [
    "ALGORITHMS",
    "COUNTERFACTUALS",
    "FlagProtocol",
    "FlagRun",
    "authors_protocol",
    "counterfactual_combos",
    "greedy_paths",
    "rollouts",
    "train_flag",
]
