"""Table II: the authors' follow-up, cell by cell, next to the exact optimum, run as a sweep.

Per bundled cell (specs/cfer/*.toml) the table runs, as cells of one sweep (stlc.sweep: every
run seeded by its cell key and index, stored in OUT/runs.jsonl, resumable, on the local or the
Ray backend; the default table's cells are those of specs/sweeps/table-cfer.toml, so
`stlc sweep` of that file fills the same store):

* the follow-up's learners on its flag state (`state = "flag"`): naive, naiveER and cfer with
  the authors' protocol (`cfer-corrected` instead of `cfer` with corrected counterfactuals);
* stlc's learners on the exact product state (PRODUCT_LEARNERS): `long`, and `cfer`, its
  counterfactual variant (every world step replayed for every machine state seen at it).

Per cell it shows the exact optima (max Pr[Phi], max Pr[theta- >= delta] by Definition 2 and
max Pr[the authors' flag criterion]), and per learner the exact value of the final greedy
policy for Problem 1 over the seeds (mean and sd, and over the optimum: mean, and the IQM
with a 95 % percentile-bootstrap interval from scipy.stats.bootstrap), the episodes to 0.95 of
the optimum (the first exact check of the greedy policy at 0.95 of it, on the same checks for
both states), Pr[sat] over 500 greedy rollouts as the follow-up tests, the #Q entries, and the
exact values of the authors' saved policies for that cell and learner.
"""

from __future__ import annotations

import difflib
import re
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from stlc.bundled import specs_dir
from stlc.errors import StlcError
from stlc.experiments.cfer_reference import ALGORITHMS as SAVED_ALGORITHMS
from stlc.experiments.cfer_reference import SAVED
from stlc.sweep.driver import run_sweep
from stlc.sweep.seeds import cell_entropy
from stlc.sweep.sweepfile import Sweep, sweep_of

#: The follow-up's learners on the flag state, as (row name, protocol) per counterfactual set.
FLAG_LEARNERS = {
    "faithful": (("naive", "naive"), ("naiveER", "naiveER"), ("cfer", "cfer")),
    "corrected": (("naive", "naive"), ("naiveER", "naiveER"), ("cfer", "cfer-corrected")),
}
#: stlc's learners on the exact product state, as (row name, protocol).
PRODUCT_LEARNERS: tuple[tuple[str, str], ...] = (("long", "long"), ("cfer", "cfer"))
#: The names of the bundled cells (other configs in specs/cfer/ are examples).
CELL_NAME = re.compile(r"(reaching|charging|patrolling)-(T\d+-)?grid\d+-tau\d+-delta\d+")
#: What the ep95 column counts, printed under the table: the same exact checks on both states
#: (stlc.learn.qlearning.next_check; the flag runs check every 100 of their 4000 or 10000).
EP95_NOTE = (
    "ep95: median episodes to 0.95 of the optimum over the seeds that reach it (reached/seeds):",
    "  the first exact value of the greedy policy at 0.95 of max Pr[theta- >= d], checked",
    "  every 100 episodes up to 10^4, every 1000 up to 10^5, every 10^4 up to 10^6 (both states)",
)
#: The bundled sweep file of the default table (the same cells, keys and seeds as
#: `table_sweep(cell_paths())`), and the store both write by default.
TABLE_SWEEP = "table-cfer.toml"
DEFAULT_STORE = "runs/sweep-table-cfer"
#: Bootstrap replicates of an IQM interval.
REPLICATES = 2000


def cell_paths(names: Sequence[str] | None = None) -> list[Path]:
    """The bundled cells, or those named (a name is a file stem, or a glob of stems)."""
    folder = specs_dir() / "cfer"
    every = [p for p in sorted(folder.glob("*.toml")) if CELL_NAME.fullmatch(p.stem)]
    if not names:
        return every
    chosen: list[Path] = []
    for name in names:
        if not name or "/" in name or "\\" in name or name.startswith("."):
            raise StlcError(
                f"a bundled cell is named by its file stem or a glob of stems, got {name!r:.60}",
                hint=f"e.g. {every[0].stem}, or 'charging-*'" if every else "",
            )
        hits = [p for p in every if p in folder.glob(f"{name}.toml")]
        if not hits:
            close = difflib.get_close_matches(name, [p.stem for p in every], 3, 0.8)
            known = ", ".join(close or [p.stem for p in every[:3]])
            raise StlcError(
                f"no bundled cell matches {name!r}",
                hint=f"did you mean {known}?" if close else f"cells are named like {known}",
            )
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


def table_sweep(
    cells: Sequence[Path],
    seeds: int = 20,
    counterfactuals: str = "faithful",
    episodes: int | None = None,
    product: bool = True,
) -> tuple[Sweep, list[tuple[Path, str, str]]]:
    """The sweep of Table II and, per sweep cell, (bundled cell, learner, state)."""
    if counterfactuals not in FLAG_LEARNERS:
        raise StlcError(f"counterfactuals must be one of {list(FLAG_LEARNERS)}")
    runs, meaning = [], []
    for path in cells:
        for learner, protocol in FLAG_LEARNERS[counterfactuals]:
            values: tuple[tuple[str, Any], ...] = (
                ("learning.state", "flag"),
                ("learning.protocol", protocol),
            )
            if episodes is not None:
                values += (("learning.episodes", episodes),)
            runs.append((path, values))
            meaning.append((path, learner, "flag"))
        for learner, protocol in PRODUCT_LEARNERS if product else ():
            runs.append((path, (("learning.state", "product"), ("learning.protocol", protocol))))
            meaning.append((path, learner, "product"))
    return sweep_of(specs_dir() / "sweeps" / TABLE_SWEEP, runs, seeds), meaning


def cfer_table(
    cells: Sequence[Path],
    out: Path,
    seeds: int = 20,
    counterfactuals: str = "faithful",
    episodes: int | None = None,
    product: bool = True,
    backend: str = "local",
    jobs: int | None = None,
    address: str | None = None,
) -> dict[str, Any]:
    """Table II over `cells`, its runs stored in `out` (those already there are reused):
    {"rows": [...], "cells": [...], "seconds": wall time of this call}."""
    start = time.perf_counter()
    sweep, meaning = table_sweep(cells, seeds, counterfactuals, episodes, product)
    outcome = run_sweep(sweep, out, backend, jobs, address)
    by_key: dict[str, list[dict[str, Any]]] = {c.key: [] for c in sweep.cells}
    for row in outcome.rows:
        if row["cell"] in by_key and row["seed_index"] < seeds:
            by_key[row["cell"]].append(row)
    rows = [
        _aggregate(cell.key, path, learner, state, by_key[cell.key])
        for cell, (path, learner, state) in zip(sweep.cells, meaning, strict=True)
    ]
    return {
        "table": "cfer",
        "seeds": seeds,
        "counterfactuals": counterfactuals,
        "store": str(out / "runs.jsonl"),
        "ran": outcome.ran,
        "cells": [_cell_summary(p.stem, rows) for p in cells],
        "rows": rows,
        "seconds": time.perf_counter() - start,
    }


def _aggregate(
    key: str, path: Path, learner: str, state: str, runs: list[dict[str, Any]]
) -> dict[str, Any]:
    """One table row from the runs of one sweep cell."""
    ok = sorted((r for r in runs if "error" not in r), key=lambda r: r["seed_index"])
    task, grid, T, tau, delta = _parts(path.stem)
    row: dict[str, Any] = {
        "cell": path.stem,
        "sweep_cell": key,
        "task": task,
        "grid": grid,
        "T": T,
        "tau": tau,
        "delta": delta,
        "state": state,
        "algorithm": learner,
        "protocol": ok[0]["protocol"] if ok else None,
        "episodes": ok[0]["episodes"] if ok else None,
        "seeds": len(ok),
        "failed": len(runs) - len(ok),
        "errors": sorted({r["error"] for r in runs if "error" in r}),
        "authors": authors_runs(path.stem, learner) if state == "flag" else {},
        "train_seconds": float(sum(r["timing"]["wall_seconds"] for r in runs)),
    }
    first = ok[0] if ok else {}
    for name in ("optimum_pr_sat", "optimum_pr_robust", "optimum_pr_flag"):
        row[name] = first.get(name)
    values = np.array([r["exact_value"] for r in ok if r.get("exact_value") is not None])
    best = row["optimum_pr_robust"]
    ratios = values / best if best else np.array([])
    row.update(_spread("exact_value", values, key))
    row.update(_spread("ratio", ratios, key))
    for name, field in (("pr_sat", "exact_pr_sat"), ("rollout_pr_sat", "pr_sat")):
        got = [r[field] for r in ok if r.get(field) is not None]
        row[name] = float(np.mean(got)) if got else None
    row["q_entries"] = float(np.mean([r["q_entries"] for r in ok])) if ok else None
    reached = [e for e in (_ep95(r, state) for r in ok) if e is not None]
    row["episodes_to_95"] = float(np.median(reached)) if reached else None
    row["seeds_reaching_95"] = len(reached)
    return row


def _ep95(run: dict[str, Any], state: str) -> int | None:
    """A run's first exact check at 0.95 of the optimum (a flag row stored before the field
    had its name has it as episodes_to_095, the same checks)."""
    if "exact_episodes_to_095" in run:
        found: int | None = run["exact_episodes_to_095"]
        return found
    return run.get("episodes_to_095") if state == "flag" else None


def _spread(name: str, x: np.ndarray, key: str) -> dict[str, Any]:
    """Mean, sd, IQM and the IQM's 95 % percentile-bootstrap interval of `x` (None if empty);
    the bootstrap generator is seeded from the sweep cell's key."""
    if not len(x):
        return {name: None, f"{name}_sd": None, f"{name}_iqm": None, f"{name}_iqm_interval": None}
    iqm = float(stats.trim_mean(x, 0.25))
    if len(x) > 1 and np.ptp(x) > 0:
        rng = np.random.default_rng(cell_entropy(f"table-cfer {name} {key}"))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            boot = stats.bootstrap(
                (x,),
                lambda s, axis: stats.trim_mean(s, 0.25, axis=axis),
                n_resamples=REPLICATES,
                method="percentile",
                rng=rng,
            )
        interval = [float(boot.confidence_interval.low), float(boot.confidence_interval.high)]
    else:
        interval = [iqm, iqm]
    return {
        name: float(x.mean()),
        f"{name}_sd": float(x.std(ddof=1)) if len(x) > 1 else 0.0,
        f"{name}_iqm": iqm,
        f"{name}_iqm_interval": interval,
    }


def _cell_summary(stem: str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    mine = [r for r in rows if r["cell"] == stem]
    flag = [r for r in mine if r["state"] == "flag" and r["optimum_pr_robust"] is not None]
    src = flag[0] if flag else (mine[0] if mine else {})
    return {
        "cell": stem,
        "optimum_pr_sat": src.get("optimum_pr_sat"),
        "optimum_pr_robust": src.get("optimum_pr_robust"),
        "optimum_pr_flag": src.get("optimum_pr_flag"),
        "train_seconds": float(sum(r["train_seconds"] for r in mine)),
    }


def _count(n: int, noun: str) -> str:
    """'1 seed', '2 seeds'."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _num(x: float | None, width: int = 6, digits: int = 3) -> str:
    return f"{x:{width}.{digits}f}" if x is not None else f"{'n/a':>{width}}"


def render(result: dict[str, Any]) -> str:
    """Table II as text: per cell a line of optima, then one line per learner."""
    seeds = _count(result["seeds"], "seed")
    title = f"Table II ({seeds} per row, exact values of the greedy policies)"
    if result.get("counterfactuals", "faithful") != "faithful":
        title += f", CFER with {result['counterfactuals']} counterfactuals"
    head = (
        f"  {'learner':8} {'state':7} {'value':>6} {'sd':>6} {'/opt':>6} "
        f"{'IQM/opt [95% CI]':>22} {'ep95':>11} {'Pr[sat]':>7} {'#Q':>7} {'time':>6}  "
        "authors' saved (Pr[theta>=d])"
    )
    lines = [title]
    for cell in result["cells"]:
        d = _parts(cell["cell"])[4]
        lines += [
            "",
            f"{cell['cell']}: max Pr[Phi] {_num(cell['optimum_pr_sat'], 0, 6)}, max "
            f"Pr[theta- >= {d}] {_num(cell['optimum_pr_robust'], 0, 6)}, max Pr[flag "
            f"criterion] {_num(cell['optimum_pr_flag'], 0, 6)} ({cell['train_seconds']:.0f} s "
            "of runs in all)",
            head,
        ]
        for r in (r for r in result["rows"] if r["cell"] == cell["cell"]):
            lines.append(_line(r))
    lines += ["", *EP95_NOTE]
    ran = _count(result["ran"], "new run")
    lines.append(f"({result['seconds']:.0f} s, {ran}, store {result['store']})")
    return "\n".join(lines)


def _line(r: dict[str, Any]) -> str:
    if not r["seeds"]:
        why = f"every run failed: {'; '.join(r['errors'])}" if r["failed"] else "no runs"
        return f"  {r['algorithm']:8} {r['state']:7} {why}"
    interval = r["ratio_iqm_interval"]
    iqm = (
        f"{r['ratio_iqm']:.3f} [{interval[0]:.3f}, {interval[1]:.3f}]"
        if interval is not None
        else "n/a"
    )
    reached = f"{r['seeds_reaching_95']}/{r['seeds']}"
    ep = f"{r['episodes_to_95']:.0f}" if r["episodes_to_95"] is not None else "-"
    if r["ratio"] is None:  # an optimum of 0: every policy is at 0.95 of it, nothing to reach
        ep, reached = "n/a", ""
    saved = " ".join(f"{s}:{v['pr_robust']:.3f}" for s, v in sorted(r["authors"].items()))
    failed = f"  ({r['failed']} failed)" if r["failed"] else ""
    return (
        f"  {r['algorithm']:8} {r['state']:7} {_num(r['exact_value'])} "
        f"{_num(r['exact_value_sd'])} {_num(r['ratio'])} {iqm:>22} {ep + ' ' + reached:>11} "
        f"{_num(r['rollout_pr_sat'], 7)} {_num(r['q_entries'], 7, 0)} "
        f"{r['train_seconds']:5.0f}s  {saved or '-'}{failed}"
    )
