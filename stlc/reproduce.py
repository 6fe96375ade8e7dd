"""`stlc reproduce`: the four rows of the paper's Table I, ours (mean and spread over seeds)
beside the paper's numbers and the exact optimum, for the paper's tau state and the others."""

from __future__ import annotations

import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from stlc.bundled import table_i_configs
from stlc.experiment import build_world, load_config, load_formula, setup
from stlc.learn.optimum import optimum
from stlc.run import learning_curve, run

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


def _one(task: tuple[str, int, str, str | None, bool]) -> dict[str, Any]:
    path, seed, state, preset, keep = task
    config = load_config(path)
    prepared = setup(config, state)
    result = run(config, seed=seed, state=state, preset=preset, progress=False, prepared=prepared)
    out = result.row()
    out["preset_episodes"] = result.learning.episodes
    if keep:  # material for the plots, from the first seed only
        out["curve"] = learning_curve(prepared, result.train)
        out["paths"] = result.evaluation.paths[:200]
    return out


def reproduce(
    seeds: int = 5,
    states: tuple[str, ...] = ("tau", "product"),
    configs: list[Path] | None = None,
    jobs: int | None = None,
    preset: str | None = None,
    keep_plots: bool = False,
    progress: bool | None = None,
) -> dict[str, Any]:
    """Run every config x state option x seed; aggregate per row."""
    paths = configs or table_i_configs()
    tasks = [
        (str(p), s, st, preset, keep_plots and s == 0)
        for p in paths
        for st in states
        for s in range(seeds)
    ]
    jobs = jobs or min(len(tasks), os.cpu_count() or 1)
    bar = _progress(len(tasks), progress)
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            results = [_tick(bar, r) for r in pool.map(_one, tasks)]
    else:
        results = [_tick(bar, _one(t)) for t in tasks]
    if bar is not None:
        bar.close()
    rows = []
    for p in paths:
        config = load_config(p)
        best = optimum(build_world(config), load_formula(config), config.delta)
        target = best.pr_robust if config.problem == "1A" else best.rho_delta
        for st in states:
            runs = [r for r in results if r["task"] == config.label and r["state"] == st]
            row: dict[str, Any] = {
                "problem": config.problem,
                "task": config.label.split("-")[0],
                "config": config.label,
                "delta": config.delta,
                "state": st,
                "seeds": len(runs),
                "episodes": runs[0]["preset_episodes"],
            }
            for m in METRICS:
                values = np.array([r[m] for r in runs], dtype=np.float64)
                row[m] = float(values.mean())
                row.setdefault("spread", {})[m] = float(values.std())
            row["theta_cap"] = runs[0]["theta_cap"]
            row["optimum_pr_robust"] = best.pr_robust
            row["optimum_rho_delta"] = best.rho_delta
            row["optimum_pr_sat"] = best.pr_sat
            row["value_over_optimum"] = row["exact_value"] / target if target > 0 else None
            row["paper"] = config.paper if st == config.state else {}
            if keep_plots:
                first = next(r for r in runs if r["seed"] == 0)
                row["_curve"], row["_paths"] = first["curve"], first["paths"]
            rows.append(row)
    return {"rows": rows}


def _progress(total: int, progress: bool | None) -> Any:
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="run", desc="training and evaluating", leave=False)


def _tick(bar: Any, result: dict[str, Any]) -> dict[str, Any]:
    if bar is not None:
        bar.update(1)
    return result


def _cell(row: dict[str, Any], key: str, digits: int, paper_key: str | None = None) -> str:
    text = f"{row[key]:.{digits}f}±{row['spread'][key]:.{digits}f}"
    paper = row["paper"].get(paper_key or key)
    return f"{text} ({paper:g})" if paper is not None else text


def table(result: dict[str, Any]) -> str:
    """The rows as a text table: ours mean±std (paper) | exact value and optimum."""
    head = (
        f"{'prob':4} {'task':6} {'δ':>1} {'state':8} {'#Q entries':>16} {'Pr(sat)':>19} "
        f"{'Pr(θ≥δ)':>19} {'mean ρ':>19} {'mean θ':>19} {'exact':>7} {'optimum':>7} {'ratio':>6}"
    )
    lines = [head, "-" * len(head)]
    for r in result["rows"]:
        target = r["optimum_pr_robust"] if r["problem"] == "1A" else r["optimum_rho_delta"]
        ratio = "-" if r["value_over_optimum"] is None else f"{r['value_over_optimum']:.3f}"
        q = f"{r['q_entries']:.0f}" + (
            f" ({r['paper']['q_entries']})" if "q_entries" in r["paper"] else ""
        )
        lines.append(
            f"{r['problem']:4} {r['task']:6} {r['delta']:>1} {r['state']:8} {q:>16} "
            f"{_cell(r, 'pr_sat', 3):>19} {_cell(r, 'pr_robust', 3):>19} "
            f"{_cell(r, 'mean_rho', 3):>19} {_cell(r, 'mean_theta', 2):>19} "
            f"{r['exact_value']:7.3f} {target:7.3f} {ratio:>6}"
        )
    seeds = result["rows"][0]["seeds"] if result["rows"] else 0
    cap = ", ".join(sorted({f"{r['task']} {r['theta_cap']}" for r in result["rows"]}))
    lines += [
        "",
        f"ours: mean±std over {seeds} seeds of 1000 rollouts each; (paper's Table I). Pr(θ≥δ) and "
        f"mean θ use Definition 2 (θ capped at T+hrz(φ): {cap}).",
        "exact: the learned policy's exact value of its problem's objective (Pr[θ≥δ] for 1A, "
        "E[ρ_δ] for 2A);",
        "optimum: dynamic programming over the product state; ratio = exact / optimum.",
        "states: tau = the paper's tau-MDP; tau+time adds the step; product = (step, last hrz(φ) "
        "nodes, running max/min per delay) with the exact objective as reward.",
    ]
    return "\n".join(lines)
