"""`stlc reproduce`: the rows of the paper's Table I, ours over many seeds, beside the paper's
numbers and the exact optimum, for the paper's tau state and the exact product state.

Runs are independent and each is seeded by its own number, so the rows are the same bit for bit
whatever the number of worker processes. Every worker builds a row's MDP once and runs a block
of its seeds; the optima are computed alongside.
"""

from __future__ import annotations

import math
import os
import sys
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from stlc.bundled import table_i_configs
from stlc.errors import ConfigError
from stlc.experiments.config import ExperimentConfig, build_world, load_config, load_formula
from stlc.experiments.run import learning_curve, prepare, run_experiment
from stlc.learn.optimum import Optimum, optimum
from stlc.learn.protocols import PROTOCOLS

METRICS = (
    "q_entries",
    "pr_sat",
    "pr_robust",
    "mean_rho",
    "mean_theta",
    "mean_theta_first_change",
    "mean_rho_delta",
    "exact_value",
)
#: The paper's Table I column each metric is compared with: Table I's theta is the
#: first-change variant (docs/paper-notes.md), so it is set beside ours of that variant.
PAPER_COLUMN = {
    "q_entries": "q_entries",
    "pr_sat": "pr_sat",
    "pr_robust": "pr_robust",
    "mean_rho": "mean_rho",
    "mean_theta_first_change": "mean_theta",
}
#: Runs kept for the figures: the first seed's learning curve and this many rollouts.
PLOT_PATHS = 200


#: The authors' protocol with one of its choices changed at a time (`stlc reproduce --ablations`).
ABLATIONS: dict[str, dict[str, Any]] = {
    "first ties": {"ties": "first"},
    "T = hrz-1": {"episode_length": "horizon"},
    "no last bootstrap": {"bootstrap_last": False},
    "normalized rewards": {"rewards": "normalized"},
    "5000 episodes": {"episodes": 5000},
}


@dataclass(frozen=True)
class _Block:
    path: str
    state: str
    protocol: str | None
    seeds: tuple[int, ...]
    keep: bool  # keep the first seed's curve and paths for the figures
    ablation: str | None = None  # one of ABLATIONS, applied to the authors' protocol


def _run_block(block: _Block) -> list[dict[str, Any]]:
    config = load_config(block.path)
    if block.ablation is None:
        experiment = prepare(config, block.state, block.protocol)
    else:
        learning = replace(PROTOCOLS["authors"], **ABLATIONS[block.ablation])
        experiment = prepare(config, "tau", "authors", learning=learning)
        experiment = replace(experiment, protocol=f"authors, {block.ablation}")
    out = []
    for seed in block.seeds:
        keep = block.keep and seed == 0
        result = run_experiment(experiment, seed, progress=False, curve=keep)
        row = result.row()
        if keep:
            row["curve"] = learning_curve(result.training)
            row["paths"] = result.evaluation.paths[:PLOT_PATHS, : experiment.mdp.last + 1]
        out.append(row)
    return out


def _optimum(path: str) -> Optimum:
    config = load_config(path)
    return optimum(build_world(config), load_formula(config), config.delta)


def labels(paths: list[Path]) -> dict[str, str]:
    """A short label per config, unique among them: its file stem, or as many of its parent
    directories before it as it takes to tell it from the others (d1/exp, d2/exp; a/d1/exp,
    b/d1/exp). Rows and figures are keyed on these labels, so two experiments never merge; the
    same file given twice (by any path) is refused."""
    resolved = [p.resolve() for p in paths]
    for i, r in enumerate(resolved):
        if r in resolved[:i]:
            raise ConfigError(f"the config {paths[i]} is given twice")
    out: dict[str, str] = {}
    for p, r in zip(paths, resolved, strict=True):
        parts = r.with_suffix("").parts
        for n in range(1, len(parts) + 1):
            label = "/".join(parts[-n:])
            others = [o.with_suffix("").parts[-n:] for o in resolved if o != r]
            if tuple(parts[-n:]) not in others:
                break
        out[str(p)] = label
    figures = [label.replace("/", "-") for label in out.values()]
    if len(set(figures)) != len(figures):  # a-b/exp and a/b-exp would share a figure name
        raise ConfigError(f"the configs' labels {sorted(out.values())} name the same figures")
    return out


def reproduce(
    seeds: int = 20,
    states: tuple[str, ...] = ("tau", "product"),
    configs: list[Path] | None = None,
    jobs: int | None = None,
    protocol: str | None = None,
    keep_plots: bool = False,
    progress: bool | None = None,
    ablations: bool = False,
    backend: str = "local",
    address: str | None = None,
) -> dict[str, Any]:
    """Run every config x state option x seed and aggregate per row; with `ablations`, also
    the authors' protocol on the tau state with each of ABLATIONS (rows in "ablations");
    `backend` "ray" runs the blocks as Ray tasks at `address` (stlc.raycluster)."""
    paths = configs or table_i_configs()
    names = labels(paths)
    loaded = {str(p): load_config(p) for p in paths}  # every config is validated up front
    jobs = jobs or os.cpu_count() or 1
    per_block = max(1, math.ceil(seeds / max(1, jobs)))
    blocks = [
        _Block(str(p), st, protocol, tuple(range(s, min(s + per_block, seeds))), keep_plots)
        for p in paths
        for st in states
        for s in range(0, seeds, per_block)
    ]
    variants = list(ABLATIONS) if ablations else []
    blocks += [
        _Block(str(p), "tau", None, tuple(range(s, min(s + per_block, seeds))), False, name)
        for p in paths
        for name in variants
        for s in range(0, seeds, per_block)
    ]
    bar = _progress(len(paths) * (len(states) + len(variants)) * seeds, progress)
    with _executor(jobs, backend, address) as pool:
        optima = {str(p): pool.submit(_optimum, str(p)) for p in paths}
        runs: dict[tuple[str, str, str | None], list[dict[str, Any]]] = {}
        for block, rows in zip(blocks, pool.map(_run_block, blocks), strict=True):
            runs.setdefault((block.path, block.state, block.ablation), []).extend(rows)
            if bar is not None:
                bar.update(len(rows))
        best = {p: f.result() for p, f in optima.items()}
    if bar is not None:
        bar.close()
    rows, ablated = [], []
    for p in paths:
        key, config = str(p), loaded[str(p)]
        for st in states:
            runs_of = runs[(key, st, None)]
            rows.append(_row(config, names[key], st, runs_of, best[key], keep_plots))
        for name in variants:
            runs_of = runs[(key, "tau", name)]
            ablated.append(_row(config, names[key], "tau", runs_of, best[key], False))
    out: dict[str, Any] = {"rows": rows, "seeds": seeds}
    if ablations:
        out["ablations"] = ablated
    return out


def _row(
    config: ExperimentConfig,
    label: str,
    state: str,
    runs: list[dict[str, Any]],
    best: Optimum,
    keep_plots: bool,
) -> dict[str, Any]:
    target = best.pr_robust if config.problem == "1A" else best.rho_delta
    row: dict[str, Any] = {
        "problem": config.problem,
        "task": config.label.split("-")[0],
        "config": label,
        "path": str(config.path),
        "delta": config.delta,
        "state": state,
        "protocol": runs[0]["protocol"],
        "seeds": len(runs),
        "episodes": runs[0]["episodes"],
        "theta_cap": runs[0]["theta_cap"],
        "spread": {},
        "paper_beside": {},
    }
    paper = config.paper if state == config.state else {}
    for m in METRICS:
        values = np.array([r[m] for r in runs], dtype=np.float64)
        mean = float(values.mean())
        sd = float(values.std(ddof=1)) if len(values) > 1 else 0.0
        row[m], row["spread"][m] = mean, sd
        if PAPER_COLUMN.get(m) in paper:
            theirs = paper[PAPER_COLUMN[m]]
            row["paper_beside"][m] = {"paper": theirs, "z": _z(theirs, mean, sd, len(values))}
    row["optimum_pr_robust"] = best.pr_robust
    row["optimum_rho_delta"] = best.rho_delta
    row["optimum_pr_sat"] = best.pr_sat
    ratio = target is not None and target > 0
    row["value_over_optimum"] = row["exact_value"] / target if ratio else None
    row["paper"] = paper
    if keep_plots:
        first = next(r for r in runs if r["seed"] == 0)
        row["_curve"], row["_paths"] = first["curve"], first["paths"]
    return row


def _z(paper: float, mean: float, sd: float, n: int) -> float | None:
    """How many standard errors one run's value (the paper's) lies from our mean: the standard
    error of a single new run given n runs is sd * sqrt(1 + 1/n)."""
    se = sd * math.sqrt(1 + 1 / n)
    if se == 0:
        return None if paper == mean else math.copysign(math.inf, paper - mean)
    return (paper - mean) / se


class _Serial(Executor):
    """The executor interface, in this process (for jobs = 1)."""

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
        future: Future[Any] = Future()
        future.set_result(fn(*args, **kwargs))
        return future


def _executor(jobs: int, backend: str = "local", address: str | None = None) -> Executor:
    if backend == "ray":
        from stlc.raycluster import RayExecutor

        return RayExecutor(jobs, address)
    return ProcessPoolExecutor(max_workers=jobs) if jobs > 1 else _Serial()


def _progress(total: int, progress: bool | None) -> Any:
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    return tqdm(total=total, unit="run", desc="training and evaluating", leave=False)
