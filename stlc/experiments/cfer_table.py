"""Table II: the authors' follow-up, cell by cell, next to the exact optimum.

Per bundled cell (specs/cfer/*.toml) and learner (naive, naiveER, cfer on the flag state with
the authors' protocol): the exact optima (max Pr[Phi], max Pr[theta- >= delta], max Pr[flag
criterion]; stlc.learn.flag_optimum), the exact values of the authors' saved policies
(stlc.experiments.cfer_reference), and stlc's rerun over `seeds` seeds: the exact value of
the final greedy policy for Problem 1 (mean, sd, IQM with a bootstrap 95% interval, and over
the optimum), Pr[Phi] exactly and over 500 greedy rollouts, and the episodes to 0.95 of the
optimum (the first check, every `check_every` episodes, at which the exact value reaches it;
median over the seeds that do, with their count).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from stlc.bundled import specs_dir
from stlc.errors import StlcError
from stlc.experiments.cfer_reference import ALGORITHMS as SAVED_ALGORITHMS
from stlc.experiments.cfer_reference import SAVED
from stlc.experiments.config import build_world, load_config, load_formula
from stlc.learn.flag import flag_machine
from stlc.learn.flag_learn import ALGORITHMS, authors_protocol, rollouts, train_flag
from stlc.learn.flag_optimum import flag_optimum

CHECK_EVERY = 100
ROLLOUTS = 500


def cell_paths(names: Sequence[str] | None = None) -> list[Path]:
    """The bundled cells, or those named (a name is a file stem, or a glob of stems)."""
    folder = specs_dir() / "cfer"
    every = sorted(folder.glob("*.toml"))
    if not names:
        return every
    chosen: list[Path] = []
    for name in names:
        if not name or "/" in name or "\\" in name or name.startswith("."):
            raise StlcError(
                f"a bundled cell is named by its file stem or a glob of stems, got {name!r:.60}",
                hint=f"e.g. {every[0].stem}, or 'charging-*'" if every else "",
            )
        hits = sorted(folder.glob(f"{name}.toml"))
        if not hits:
            known = ", ".join(p.stem for p in every[:3])
            raise StlcError(f"no bundled cell matches {name!r} (cells are named like {known})")
        chosen += [p for p in hits if p not in chosen]
    return chosen


def _parts(stem: str) -> tuple[str, int, int, int, int]:
    """(task, grid, T, tau, delta) from a cell name."""
    task, *rest = stem.split("-")
    T = int(rest.pop(0)[1:]) if rest[0].startswith("T") else 10
    grid, tau, delta = (int(r.lstrip("gridtauel")) for r in rest)
    return task, grid, T, tau, delta


def authors_runs(stem: str, algorithm: str) -> dict[str, dict[str, float | None]]:
    """The saved policies of this cell and learner, keyed by the runs' date suffix; the
    earlier runs without a delta flag count as delta 0."""
    task, grid, T, tau, delta = _parts(stem)
    k = SAVED_ALGORITHMS.index(algorithm)
    out = {}
    for (t, n, TT, ta, d, suffix), entries in SAVED.items():
        if (t, n, TT, ta) == (task, grid, T, tau) and (d if d is not None else 0) == delta:
            e = entries[k]
            if isinstance(e, tuple):
                out[suffix] = {"pr_sat": e[0], "pr_robust": e[1], "test_p_sat": e[2]}
    return out


def _iqm(x: np.ndarray) -> float:
    s = np.sort(x)
    cut = len(s) // 4
    return float(s[cut : len(s) - cut].mean()) if len(s) > 2 * cut else float(s.mean())


def _summary(values: np.ndarray, best: float) -> dict[str, Any]:
    rng = np.random.default_rng(0)
    boot = [_iqm(rng.choice(values, len(values))) for _ in range(1000)]
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return {
        "exact_value": float(values.mean()),
        "exact_value_sd": float(values.std(ddof=1)) if len(values) > 1 else 0.0,
        "exact_value_iqm": _iqm(values),
        "iqm_interval": [float(lo), float(hi)],
        "ratio": float(values.mean() / best) if best > 0 else None,
    }


def cfer_rows(
    path: Path,
    seeds: int,
    counterfactuals: str = "faithful",
    check_every: int = CHECK_EVERY,
    episodes: int | None = None,
) -> list[dict[str, Any]]:
    """The rows of one cell: one per learner (`episodes` replaces the authors' counts)."""
    config = load_config(path)
    world, f = build_world(config), load_formula(config)
    machine = flag_machine(world, f, config.delta)
    best = flag_optimum(machine, world)
    task, grid, T, tau, delta = _parts(path.stem)
    rows = []
    for algorithm in ALGORITHMS:
        protocol = authors_protocol(algorithm, task, grid)
        protocol = replace(
            protocol,
            counterfactuals=counterfactuals,
            episodes=episodes or protocol.episodes,
        )
        start = time.perf_counter()
        robust, sat, flag, sampled, to95, entries = [], [], [], [], [], []
        for seed in range(seeds):
            run = train_flag(machine, world, protocol, seed, check_every)
            final = run.final
            robust.append(final.pr_robust)
            sat.append(final.pr_sat)
            flag.append(final.pr_flag)
            sampled.append(rollouts(machine, world, f, run, ROLLOUTS, seed)[0])
            entries.append(run.q_entries)
            goal = 0.95 * best.pr_robust
            hit = [e for e, v in run.curve if best.pr_robust > 0 and v >= goal]
            if hit:
                to95.append(hit[0])
        rows.append(
            {
                "cell": path.stem,
                "task": task,
                "grid": grid,
                "T": T,
                "tau": tau,
                "delta": delta,
                "state": "flag",
                "algorithm": algorithm,
                "protocol": "authors" if counterfactuals == "faithful" else counterfactuals,
                "episodes": protocol.episodes,
                "seeds": seeds,
                "optimum_pr_sat": best.pr_sat,
                "optimum_pr_robust": best.pr_robust,
                "optimum_pr_flag": best.pr_flag,
                **_summary(np.array(robust), best.pr_robust),
                "pr_sat": float(np.mean(sat)),
                "pr_flag": float(np.mean(flag)),
                "rollout_pr_sat": float(np.mean(sampled)),
                "q_entries": float(np.mean(entries)),
                "episodes_to_95": float(np.median(to95)) if to95 else None,
                "seeds_reaching_95": len(to95),
                "authors": authors_runs(path.stem, algorithm),
                "timing": {"seconds": time.perf_counter() - start},
            }
        )
    return rows


def cfer_table(
    cells: Sequence[Path],
    seeds: int = 20,
    counterfactuals: str = "faithful",
    progress: Callable[[str], None] | None = None,
    episodes: int | None = None,
) -> dict[str, Any]:
    """Table II over `cells`: {"rows": [...], "seconds": total}."""
    start = time.perf_counter()
    rows = []
    for path in cells:
        if progress is not None:
            progress(path.stem)
        rows += cfer_rows(path, seeds, counterfactuals, CHECK_EVERY, episodes)
    return {
        "table": "cfer",
        "seeds": seeds,
        "counterfactuals": counterfactuals,
        "rows": rows,
        "seconds": time.perf_counter() - start,
    }


def _num(x: float | None, width: int = 6) -> str:
    return f"{x:{width}.3f}" if x is not None else " " * (width - 3) + "n/a"


def render(result: dict[str, Any]) -> str:
    """Table II as text: one line per cell and learner."""
    head = (
        f"{'cell':36} {'learner':8} {'opt':>6} {'mean':>6} {'sd':>6} {'IQM':>6} "
        f"{'/opt':>6} {'ep95':>6} {'Pr[Phi]':>7}  authors' saved (Pr[theta>=d])"
    )
    title = f"Table II ({result['seeds']} seeds per row, exact values)"
    if result.get("counterfactuals", "faithful") != "faithful":
        title += f", CFER with {result['counterfactuals']} counterfactuals"
    lines = [title, head]
    for r in result["rows"]:
        saved = " ".join(f"{s}:{v['pr_robust']:.3f}" for s, v in sorted(r["authors"].items()))
        ep = f"{r['episodes_to_95']:6.0f}" if r["episodes_to_95"] is not None else "   n/a"
        lines.append(
            f"{r['cell']:36} {r['algorithm']:8} {_num(r['optimum_pr_robust'])} "
            f"{_num(r['exact_value'])} {_num(r['exact_value_sd'])} {_num(r['exact_value_iqm'])} "
            f"{_num(r['ratio'])} {ep} {_num(r['pr_sat'], 7)}  {saved or '-'}"
        )
    lines.append(f"({result['seconds']:.0f} s)")
    return "\n".join(lines)
