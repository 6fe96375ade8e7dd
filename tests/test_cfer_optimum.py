"""The exact DP over the flag state: brute-force expectimax, stlc's product DP, the notes'
optima (docs/cfer.md, Table II)."""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

import stlc
from stlc.experiments.cfer_reference import OPTIMA, printed_value
from stlc.experiments.config import build_world, load_config, load_formula
from stlc.learn.flag import FlagMachine, flag_machine, flag_path
from stlc.learn.flag_optimum import FlagValues, flag_optimum, greedy_policy, policy_values
from stlc.learn.optimum import optimum_value
from stlc.semantics.api import satisfied_batch, temporal_robustness_batch
from stlc.worlds.cfer import cfer_world
from stlc.worlds.slip import SlipModel
from stlc.worlds.world import World, world_from_graph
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


def _cell(name: str):  # type: ignore[no-untyped-def]
    config = load_config(SPECS / f"{name}.toml")
    world, f = build_world(config), load_formula(config)
    return world, f, flag_machine(world, f, config.delta), config.delta


#: The cells checked in the suite (all 69 agree; docs/cfer.md gives the full run's time).
FAST = sorted(
    name
    for name in OPTIMA
    if ("grid5" in name and "tau20" not in name and "tau25" not in name)
    or name in ("charging-grid10-tau5-delta4", "patrolling-grid10-tau10-delta2")
)


def test_flag_dp_reproduces_the_independent_optima() -> None:
    lines = []
    for name in FAST:
        world, _, machine, _ = _cell(name)
        got = flag_optimum(machine, world)
        for value, printed in zip((got.pr_sat, got.pr_robust), OPTIMA[name], strict=True):
            want, tol = printed_value(printed)
            assert value == pytest.approx(want, abs=tol), name
        assert got.pr_flag == pytest.approx(got.pr_robust, abs=1e-12)  # same optimum here
        lines.append(f"{name:36} {got.pr_sat:.6f} {got.pr_robust:.6f} {got.pr_flag:.6f}")
    print("\n".join(lines))


@pytest.mark.parametrize(
    "name",
    [
        "charging-grid5-tau5-delta4",
        "patrolling-grid5-tau5-delta0",
        "patrolling-T5-grid5-tau5-delta0",
        "reaching-grid5-tau5-delta2",
        # the product state over phi's window machine builds the follow-up's largest cells
        "charging-grid10-tau20-delta4",
        "patrolling-grid10-tau10-delta2",
        "reaching-grid10-tau20-delta4",
    ],
)
def test_flag_dp_equals_the_product_dp(name: str) -> None:
    world, f, machine, delta = _cell(name)
    got = flag_optimum(machine, world)
    assert got.pr_robust == pytest.approx(optimum_value(world, f, "1", delta), abs=1e-9)
    assert got.pr_sat == pytest.approx(optimum_value(world, f, "1", 0), abs=1e-9)


def test_the_flags_are_not_a_sufficient_statistic() -> None:
    """The same flag state at s, reached at k = 1 or k = 2, needs the safe 3-step route with 3
    actions left and the risky one with 2: no stationary flag-state policy is optimal."""
    g = nx.MultiDiGraph()
    for node in ("u", "w", "s", "m1", "m2", "a"):
        g.add_node(node, labels={"x": 1.0 if node == "a" else 0.0})
    moves = {"u": ("w", "s", "w"), "w": ("s",) * 3, "s": ("m1", "a", "s")}
    moves |= {"m1": ("m2",) * 3, "m2": ("a",) * 3, "a": ("a",) * 3}
    actions = ("safe", "risky", "stay")
    for node, targets in moves.items():
        for action, target in zip(actions, targets, strict=True):
            g.add_edge(node, target, action=action)
    slip = SlipModel("half", actions, np.array([[1, 0, 0], [0, 0.5, 0.5], [0, 0, 1.0]]))
    world = world_from_graph(g, "u", actions, slip)
    spec = stlc.loads_spec("signal x\npred A := x > 0.5\nspec phi := F[0,5) F[0,1) A\n")
    machine = flag_machine(world, spec.select("phi"), 0)
    best = flag_optimum(machine, world).pr_sat
    assert best == pytest.approx(0.875)
    stationary = []
    for p in np.linspace(0, 1, 21):  # Pr[safe] in every state; only s matters
        policy = np.zeros((world.n_nodes, machine.n_combos, 3))
        policy[:, :, 0], policy[:, :, 1] = p, 1 - p
        stationary.append(policy_values(machine, world, policy).pr_sat)
    assert max(stationary) == pytest.approx(0.8125)  # p = 0: always risky
