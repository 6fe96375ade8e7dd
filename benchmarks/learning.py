"""Learning benchmarks, side by side in one run.

    .venv/bin/python benchmarks/learning.py [--runs 5] [--seeds 20] [--skip-reproduce]

(a) One run of the authors' protocol, per Table I row (tau-MDP, 10^4 episodes of T + h steps,
    then 1000 evaluation rollouts of T + h steps and the paper's metrics), end to end: stlc
    (its reward tables, the compiled training, the compiled rollouts, the metrics and the exact
    value of the policy) against the loop a competent engineer writes in plain Python for the
    same protocol. Why the baseline is fair: it is the authors' algorithm written the obvious
    fast way, not a strawman — a dict Q-table keyed by tau-tuples with list rows, the reward
    cached per tau-state (computed once per new state by stlc's own compiled reward), the slip
    drawn as the scripts draw it (one uniform draw, a table lookup) from `random.Random`, the
    grid move by arithmetic, and the same metrics computed by stlc's vectorised semantics over
    all rollouts at once. It does strictly less than stlc (no exact value). Both sides are
    timed per run after one warm-up run (stlc's compiled kernels load from numba's cache once
    per process), as the median of `--runs` runs.
(b) The wall time of `stlc reproduce --seeds N` (all rows: tau with the authors' protocol and
    the exact product state with `long`), in a fresh process, and each row's exact value over
    the DP optimum from its JSON.
Goals: (a) >= 10x, aiming at 100x; (b) <= 90 s, aiming at 30 s; product rows
>= 0.98 of the optimum for 1A, within 0.03 for 2A reachability, >= 0.95 for 2A patrolling.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import stlc
from stlc.compiler.reward import compile_reward
from stlc.learn.evaluate import exact_value, trajectory_metrics
from stlc.learn.evaluate import rollouts as rollouts_of
from stlc.learn.protocols import PROTOCOLS
from stlc.learn.qlearning import train
from stlc.mdp.tables import build_mdp
from stlc.worlds.grid import STEPS, grid_world
from stlc.worlds.slip import COMPASS, PAPER_REPLACEMENTS, PAPER_SLIP_PROBABILITY

ROOT = Path(__file__).resolve().parents[1]
ROWS = {
    "1A reach": ("reach.stl", 6, (1, 1), 2, "1A"),
    "2A reach": ("reach.stl", 6, (1, 1), 2, "2A"),
    "1A patrol": ("patrol.stl", 4, (2, 2), 1, "1A"),
    "2A patrol": ("patrol.stl", 4, (2, 2), 1, "2A"),
}


def plain_run(row: str, seed: int, episodes: int, rollouts: int) -> float:
    """The authors' protocol as a plain Python loop; returns its wall time in seconds."""
    spec, n, start, delta, problem = ROWS[row]
    f = stlc.load_spec(ROOT / "specs" / spec).select()
    reward_fn = compile_reward(f, problem, delta, normalize="none")
    world = grid_world(n, start)
    begin = time.perf_counter()
    rng = random.Random(seed)
    h, beta, gamma = f.require_fragment().hrz_inner, 50.0, 0.9999
    tau, steps = h + delta, f.require_fragment().H + h
    actions = range(len(COMPASS))
    slips = [[COMPASS.index(b) for b in PAPER_REPLACEMENTS[a]] for a in COMPASS]
    moves = [STEPS[a] for a in COMPASS]
    labels: dict[tuple[int, int], tuple[float, float]] = {
        (i, j): (i + 0.5, j + 0.5) for i in range(n) for j in range(n)
    }
    cache: dict[tuple[tuple[int, int], ...], float] = {}

    def reward(window: tuple[tuple[int, int], ...]) -> float:
        r = cache.get(window)
        if r is None:
            w = np.array([labels[c] for c in window])
            if problem == "1A":
                rb = 1.0 if reward_fn.rb(w) else -1.0
                if f.require_fragment().outer == "F":
                    r = 100 / np.exp(beta) * np.exp(beta * rb) - 1
                else:
                    r = -100 / np.exp(beta) * np.exp(-beta * rb) + 10
            else:
                rho = reward_fn.rho_delayed(w)
                scripts_2a = 100 / np.exp(beta / 2) * np.exp(beta * rho) - 1
                r = scripts_2a if f.require_fragment().outer == "F" else rho - 0.40
            cache[window] = r = float(r)
        return r

    def step(cell: tuple[int, int], a: int) -> tuple[int, int]:
        if rng.random() < PAPER_SLIP_PROBABILITY:
            a = slips[a][rng.randrange(3)]
        x, y = cell[0] + moves[a][0], cell[1] + moves[a][1]
        return (x, y) if 0 <= x < n and 0 <= y < n else cell

    def choose(row_q: list[float], eps: float) -> int:
        if rng.random() > eps:
            best = max(row_q)
            ties = [a for a in actions if row_q[a] == best]
            return ties[rng.randrange(len(ties))]
        untried = [a for a in actions if row_q[a] == 0.0]
        return rng.choice(untried) if untried else rng.randrange(9)

    q: dict[tuple[tuple[int, int], ...], list[float]] = {}
    alpha, eps = 0.95, 2.220446049250313e-16
    for _ in range(episodes):
        eps, alpha = max((1 - 1e-4) * eps, 0.1), max(0.999 * alpha, 1e-4)
        s = (start,) * tau
        row_s = q.setdefault(s, [0.0] * 9)
        for _ in range(steps):
            a = choose(row_s, eps)
            s2 = (*s[1:], step(s[-1], a))
            row_s2 = q.setdefault(s2, [0.0] * 9)
            row_s[a] += alpha * (reward(s2) + gamma * max(row_s2) - row_s[a])
            s, row_s = s2, row_s2
    zeros = [0.0] * 9
    paths = np.zeros((rollouts, steps + 1), dtype=np.int64)
    for i in range(rollouts):
        s = (start,) * tau
        path = [start]
        for _ in range(steps):
            s = (*s[1:], step(s[-1], choose(q.get(s, zeros), 0.0)))
            path.append(s[-1])
        paths[i] = [world.nodes.index(c) for c in path]
    trajectory_metrics(world, f, delta, paths[:, : f.hrz])
    return time.perf_counter() - begin


def stlc_run(row: str, seed: int, episodes: int, rollouts: int) -> tuple[float, float]:
    """The same protocol with stlc: reward tables, compiled training, rollouts and metrics;
    returns that time and the time of the exact value on top of it."""
    spec, n, start, delta, problem = ROWS[row]
    f = stlc.load_spec(ROOT / "specs" / spec).select()
    config = replace(PROTOCOLS["authors"], episodes=episodes)
    begin = time.perf_counter()
    world = grid_world(n, start)
    mdp = build_mdp(world, f, problem, delta, "tau", rewards="authors")
    result = train(mdp, config, seed=seed, progress=False, curve=False)
    paths = rollouts_of(mdp, result.table, config, rollouts, seed)
    trajectory_metrics(world, f, delta, paths[:, : f.hrz])
    middle = time.perf_counter()
    exact_value(mdp, result.table, config)
    return middle - begin, time.perf_counter() - middle


def throughput(runs: int, episodes: int, rollouts: int) -> None:
    print(
        f"(a) one run of the authors' protocol: {episodes} training episodes + {rollouts} "
        f"rollouts, median of {runs} runs"
    )
    head = ("row", "steps", "stlc s", "plain s", "stlc/s", "plain/s", "ratio", "+exact s", "ratio")
    print("    {:10} {:>8} {:>8} {:>8} {:>13} {:>13} {:>7} {:>9} {:>7}".format(*head))
    stlc_run("1A patrol", 0, 10, 10)  # load the compiled kernels once
    for row in ROWS:
        f = stlc.load_spec(ROOT / "specs" / ROWS[row][0]).select()
        steps = (episodes + rollouts) * (f.require_fragment().H + f.require_fragment().hrz_inner)
        timed = [stlc_run(row, s, episodes, rollouts) for s in range(runs)]
        ours = statistics.median(t for t, _ in timed)
        exact = statistics.median(t for _, t in timed)
        plain = statistics.median(plain_run(row, s, episodes, rollouts) for s in range(runs))
        rates = f"{steps / ours:13.0f} {steps / plain:13.0f}"
        same = f"{plain / ours:6.1f}x"
        full = f"{exact:9.3f} {plain / (ours + exact):6.1f}x"
        print(f"    {row:10} {steps:8d} {ours:8.3f} {plain:8.3f} {rates} {same} {full}")
    print(
        "    steps/s of training and rollouts; ratio: the same work (training, rollouts, "
        "metrics); +exact: stlc's exact value of the policy on top, which the plain loop lacks"
    )


def reproduce_job(seeds: int) -> None:
    start = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "stlc.cli", "reproduce", "--seeds", str(seeds), "--json"],
        check=True,
        capture_output=True,
        text=True,
        cwd=ROOT,
    ).stdout
    wall = time.perf_counter() - start
    print(f"(b) stlc reproduce --seeds {seeds}: {wall:.1f} s wall time")
    for r in json.loads(out)["rows"]:
        target = r["optimum_pr_robust"] if r["problem"] == "1A" else r["optimum_rho_delta"]
        print(
            f"    {r['problem']} {r['task']:6} {r['state']:7} {r['protocol']:8} exact "
            f"{r['exact_value']:.4f} ± {r['spread']['exact_value']:.4f}  optimum {target:.4f}"
            f"  ratio {r['exact_value'] / target:.3f}  gap {target - r['exact_value']:.4f}"
        )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--episodes", type=int, default=10_000)
    parser.add_argument("--rollouts", type=int, default=1000)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--skip-reproduce", action="store_true")
    args = parser.parse_args(argv)
    throughput(args.runs, args.episodes, args.rollouts)
    if not args.skip_reproduce:
        reproduce_job(args.seeds)


if __name__ == "__main__":
    main()
