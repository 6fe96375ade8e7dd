"""Learning benchmarks, side by side in one run.

    python benchmarks/learning.py [--seeds 5] [--skip-reproduce]

(a) Throughput of the paper's protocol (Problem 1A, patrolling, tau-MDP, 10^4 episodes of 13
    steps): stlc's table-driven learner (table construction included) against a plain per-step
    Python Q-learning loop written here: a dict Q-table keyed by tau-state tuples, the reward
    computed per step from the window, the next cell sampled per step from the model.
(b) Quality: for each Table I row, the learned policy's exact value of its objective divided by
    the DP optimum, for the `tau` state (paper preset) and the `product` state (long preset),
    mean over seeds.
(c) The wall time of `stlc reproduce --seeds 20`.
Goals (issue 5): (a) >= 10x; (b) the better state option >= 0.98 of the optimum on every row.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from collections import deque

import numpy as np

import stlc
from stlc.compiler.reward import compile_reward
from stlc.learn.mdp import build_mdp
from stlc.learn.qlearning import PRESETS, train
from stlc.reproduce import reproduce
from stlc.worlds.grid import grid_world


def plain_loop(episodes: int, seed: int) -> float:
    """A straightforward per-step Q-learner; returns its wall time."""
    f = stlc.load_spec("specs/patrol.stl").select()
    world = grid_world(4, (2, 2))
    reward = compile_reward(f, "1A", 1)
    cfg = PRESETS["paper"]
    rng = np.random.default_rng(seed)
    q: dict[tuple[int, ...], np.ndarray] = {}
    horizon, actions = f.hrz - 1, world.n_actions
    start = time.perf_counter()
    for ep in range(episodes):
        alpha = cfg.alpha(ep)
        history = deque([world.start] * reward.tau, maxlen=reward.tau)
        for _ in range(horizon):
            s = tuple(history)
            row = q.setdefault(s, np.zeros(actions))
            if rng.random() < cfg.epsilon:
                untried = np.flatnonzero(row == 0)
                a = int(rng.choice(untried if untried.size else np.arange(actions)))
            else:
                a = int(np.argmax(row))
            history.append(int(rng.choice(world.n_nodes, p=world.transition[history[-1], a])))
            r = reward.reward(world.labels[list(history)])
            s2 = tuple(history)
            nxt = q.get(s2)
            target = r + cfg.gamma * (0.0 if nxt is None else float(nxt.max()))
            row[a] += alpha * (target - row[a])
    return time.perf_counter() - start


def throughput(episodes: int) -> None:
    f = stlc.load_spec("specs/patrol.stl").select()
    world = grid_world(4, (2, 2))
    steps = episodes * (f.hrz - 1)
    start = time.perf_counter()
    mdp = build_mdp(world, f, "1A", 1, "tau")
    built = time.perf_counter() - start
    result = train(mdp, PRESETS["paper"], seed=0, progress=False)
    ours = time.perf_counter() - start
    plain = plain_loop(episodes, seed=0)
    print(f"(a) paper protocol, patrolling 1A, tau-MDP: {episodes} episodes, {steps} steps")
    print(
        f"    stlc   {steps / ours:12.0f} steps/s  ({ours:.2f} s: tables {built:.2f} s, "
        f"{mdp.n_states} tau-states, {result.q_entries} visited)"
    )
    print(f"    plain  {steps / plain:12.0f} steps/s  ({plain:.2f} s)")
    print(f"    ratio  {plain / ours:12.1f}x")


def quality(seeds: int) -> None:
    print(f"(b) exact value / DP optimum, mean ± std over {seeds} seeds")
    result = reproduce(seeds=seeds, states=("tau", "product"))
    for row in result["rows"]:
        runs = row["value_over_optimum"]
        target = row["optimum_pr_robust"] if row["problem"] == "1A" else row["optimum_rho_delta"]
        spread = row["spread"]["exact_value"]
        print(
            f"    {row['problem']} {row['task']:6} {row['state']:8} value {row['exact_value']:.4f} "
            f"± {spread:.4f}  optimum {target:.4f}  ratio {runs:.3f}"
        )


def reproduce_wall_time() -> None:
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "stlc.cli", "reproduce", "--seeds", "20"],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    print(f"(c) stlc reproduce --seeds 20: {time.perf_counter() - start:.0f} s wall time")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10_000)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--skip-reproduce", action="store_true")
    args = parser.parse_args(argv)
    throughput(args.episodes)
    quality(args.seeds)
    if not args.skip_reproduce:
        reproduce_wall_time()


if __name__ == "__main__":
    main()
