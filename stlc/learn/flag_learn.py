"""The follow-up's learners on the flag state: protocols, training, evaluation.

A `FlagProtocol` holds every hyper-parameter of the authors' configs (docs/cfer.md): learning
rate 0.01 (constant: its decay goes from 0.01 to 0.01), gamma 0.999, epsilon 0.99 -> 0.01 with
decay 400 episodes (1000 in the `02` configs), 4000 episodes (10000 in `02`), buffer 1000,
batch 64, replay every 4 steps, episodes of H = T + tau steps. `counterfactuals` chooses the
flag combinations CFER replays: "faithful" as coded (every inner flag in 0..tau-1, so the
value tau is skipped, times every g in -1..delta, reachable or not) or "corrected" (flags in
0..tau and only the g values the flags allow: g >= 0 where phi holds, g = -1 where it fails).

`train_flag` trains in blocks and, with `check_every`, records the exact value of the greedy
policy after each block (stlc.learn.flag_optimum): the learning curve without sampling noise.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from stlc.errors import StlcError
from stlc.learn import flag_learn_kernel as K
from stlc.learn.flag import FlagMachine
from stlc.learn.flag_optimum import FlagValues, greedy_policy, policy_value, policy_values
from stlc.semantics.api import satisfied_batch, temporal_robustness_batch
from stlc.spec import SpecFormula
from stlc.worlds.world import World

ALGORITHMS = {"naive": K.NAIVE, "naiveER": K.NAIVE_ER, "cfer": K.CFER}
COUNTERFACTUALS = ("faithful", "corrected")


@dataclass(frozen=True)
class FlagProtocol:
    """One learner of the follow-up with its hyper-parameters."""

    algorithm: str = "cfer"
    """naive, naiveER or cfer."""
    episodes: int = 4000
    lr: float = 0.01
    gamma: float = 0.999
    eps_start: float = 0.99
    eps_end: float = 0.01
    eps_decay: float = 400.0
    """Episodes of the exponential decay eps_end + (eps_start - eps_end) exp(-i / eps_decay)."""
    buffer_size: int = 1000
    batch: int = 64
    period: int = 4
    """Replay at steps 0, period, 2 period, ... of every episode."""
    counterfactuals: str = "faithful"
    """Which flag combinations CFER replays: 'faithful' or 'corrected' (module docstring)."""

    def __post_init__(self) -> None:
        if self.algorithm not in ALGORITHMS:
            raise StlcError(f"unknown learner {self.algorithm!r} (expected {list(ALGORITHMS)})")
        if self.counterfactuals not in COUNTERFACTUALS:
            raise StlcError(f"counterfactuals must be one of {list(COUNTERFACTUALS)}")
        if min(self.episodes, self.buffer_size, self.batch, self.period) < 1:
            raise StlcError("episodes, buffer_size, batch and period must be >= 1")


def authors_protocol(algorithm: str, task: str, grid: int) -> FlagProtocol:
    """The config the authors' scripts ran: charging on grid 10 used `charging02` (10000
    episodes, epsilon decay 1000); every other T = 10 cell the `01` values."""
    base = FlagProtocol(algorithm=algorithm)
    if task == "charging" and grid == 10:
        return replace(base, episodes=10000, eps_decay=1000.0)
    return base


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
    block = check_every or p.episodes
    curve = []
    done = 0
    while done < p.episodes:
        count = min(block, p.episodes - done)
        K.train_block(
            ALGORITHMS[p.algorithm], world.successors, world.cumulative, world.start,
            machine.initial, machine.pattern, machine.next_flag, machine.reward, cf,
            machine.steps, done, count, hp, q, seen, buf, buf_r, fill, rng,
        )  # fmt: skip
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


def rollouts(
    machine: FlagMachine,
    world: World,
    f: SpecFormula,
    run: FlagRun,
    n: int = 500,
    seed: int = 0,
) -> tuple[float, float]:
    """(Pr[Phi], Pr[theta- >= delta]) over n greedy rollouts of H = T + tau steps, as the
    follow-up tests (eps = 0, ties uniform); the formula reads the first T + tau - 1 states."""
    rng = np.random.default_rng(seed)
    paths = np.empty((n, machine.steps + 1), dtype=np.int64)
    q = run.q.reshape(world.n_nodes * machine.n_combos, -1)
    K.greedy_paths(
        world.successors, world.cumulative, world.start, machine.initial, machine.pattern,
        machine.next_flag, q, machine.steps, n, rng, paths,
    )  # fmt: skip
    trace = world.trace(paths[:, : machine.T + machine.tau - 1])
    sat = satisfied_batch(f.expanded, trace)
    theta = temporal_robustness_batch(f.expanded, trace)
    return float(sat.mean()), float((sat & (theta >= machine.delta)).mean())
