"""Bring your own world: a networkx graph of labelled locations, a spec, Q-learning, the optimum.

A warehouse robot moves between five stations on a loop; the spec asks it to visit the charger
and then the loading bay, and the Q-learner's greedy policy is scored next to the exact optimum.

    python examples/custom_world.py
"""

from __future__ import annotations

from dataclasses import replace

import networkx as nx

import stlc
from stlc.learn.evaluate import evaluate
from stlc.mdp.tables import build_mdp
from stlc.learn.optimum import optimum
from stlc.learn.protocols import PROTOCOLS
from stlc.learn.qlearning import train
from stlc.worlds.slip import uniform_slip
from stlc.worlds.world import world_from_graph

SPEC = """
signal charger, bay
spec service := F[0,6) (charger > 0.5 & F[1,4) (bay > 0.5))
"""


def loop_world() -> nx.MultiDiGraph:
    stations = ["dock", "aisle", "charger", "shelf", "bay"]
    g = nx.MultiDiGraph()
    for name in stations:
        g.add_node(name, labels={"charger": float(name == "charger"), "bay": float(name == "bay")})
    for i, name in enumerate(stations):
        g.add_edge(name, stations[(i + 1) % len(stations)], action="forward")
        g.add_edge(name, stations[i - 1], action="back")
    return g  # "wait" has no edge: the robot stays


def main(episodes: int = 20_000) -> dict[str, float]:
    actions = ("forward", "back", "wait")
    world = world_from_graph(loop_world(), "dock", actions, uniform_slip(0.1, actions))
    f = stlc.loads_spec(SPEC).select()
    config = replace(PROTOCOLS["long"], episodes=episodes)
    mdp = build_mdp(world, f, "1A", delta=1, state="product")
    result = train(mdp, config, seed=0, progress=False)
    ev = evaluate(mdp, result.table, config, n=1000, seed=0)
    best = optimum(world, f, delta=1)
    print(
        f"learned: Pr(sat) {ev.metrics.pr_sat:.3f}, Pr(theta- >= 1) {ev.metrics.pr_robust:.3f},"
        f" exact {ev.exact_value:.3f}"
    )
    print(f"optimum: Pr(sat) {best.pr_sat:.3f}, Pr(theta- >= 1) {best.pr_robust:.3f}")
    return {"exact": ev.exact_value, "optimum": best.pr_robust}


if __name__ == "__main__":
    main()
