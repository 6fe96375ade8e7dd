"""Counterfactual updates on the product state: `cfer` against `long`, to 0.95 of the optimum.

    .venv/bin/python benchmarks/counterfactual.py [--seeds 5] [--episodes 30000] [CELL ...]

For each cell (default: the follow-up's patrolling tau 10 delta 2 and charging tau 10 delta 4)
and seed, both protocols train on the exact product state, and the greedy policy is valued
exactly at every check (stlc.learn.qlearning.next_check: every 100 episodes up to 10^4, then
every 1000). Printed per protocol, as medians over the seeds: the episodes to the first check at
0.95 of max Pr[theta- >= delta], and the CPU seconds of training up to it (the exact checks not
counted); then the ratios long / cfer. Why the baseline is fair: `long` is the same learner
(same exploration, optimism, visit-count rates and backward updates, the same compiled kernel)
without the counterfactual replay, so the ratios are what the replay buys per episode and per
second of CPU.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace
from pathlib import Path

from stlc.experiments.config import load_config
from stlc.experiments.run import prepare
from stlc.learn.evaluate import exact_value
from stlc.learn.optimum import optimum
from stlc.learn.qlearning import QTable, train

ROOT = Path(__file__).resolve().parents[1]
CELLS = ("patrolling-grid5-tau10-delta2", "charging-grid5-tau10-delta4")


def to_share(cell: str, protocol: str, seed: int, episodes: int, level: float) -> tuple:
    """(episodes, CPU seconds of training) to the first check at `level`, or (None, None)."""
    e = prepare(load_config(ROOT / "specs" / "cfer" / f"{cell}.toml"), "product", protocol)
    config = replace(e.learning, episodes=episodes, episodes_per_state=0.0)
    found: list[tuple[int, float]] = []
    spent = [0.0]  # CPU seconds of the exact checks, not counted
    start = time.process_time()

    def check(done: int, table: QTable) -> None:
        t0 = time.process_time()
        value = exact_value(e.mdp, table, config)
        spent[0] += time.process_time() - t0
        if not found and value is not None and value >= level:
            found.append((done, time.process_time() - start - spent[0]))

    train(e.mdp, config, seed=seed, progress=False, curve=False, on_check=check)
    return found[0] if found else (None, None)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cells", nargs="*", default=list(CELLS))
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--episodes", type=int, default=30_000)
    args = parser.parse_args(argv)
    to_share(args.cells[0], "cfer", 0, 100, 2.0)  # load the compiled kernels once
    print(f"episodes and CPU s to 0.95 of the optimum, median of {args.seeds} seeds")
    for cell in args.cells:
        config = load_config(ROOT / "specs" / "cfer" / f"{cell}.toml")
        e = prepare(config, "product", "long")
        level = 0.95 * optimum(e.world, e.formula, config.delta).pr_robust
        medians = {}
        for protocol in ("long", "cfer"):
            runs = [to_share(cell, protocol, s, args.episodes, level) for s in range(args.seeds)]
            hit = [r for r in runs if r[0] is not None]
            if not hit:
                print(f"  {cell:32} {protocol:5} none of {args.seeds} within {args.episodes}")
                continue
            ep = statistics.median(r[0] for r in hit)
            cpu = statistics.median(r[1] for r in hit)
            medians[protocol] = (ep, cpu)
            print(f"  {cell:32} {protocol:5} {len(hit)}/{args.seeds}  {ep:8.0f} ep  {cpu:7.3f} s")
        if len(medians) == 2:
            (el, cl), (ec, cc) = medians["long"], medians["cfer"]
            print(f"  {cell:32} long/cfer: episodes {el / ec:.2f}x, CPU {cl / cc:.2f}x")


if __name__ == "__main__":
    main()
