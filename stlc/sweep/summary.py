"""The summary of a sweep: per cell and per group of cells (one base config), the mean, median
and IQM of the exact value over the optimum and of the exact value, with 95 % stratified-bootstrap
intervals (stlc.sweep.stats), and the episodes to 0.95 of the optimum. Bootstrap generators are
seeded from the cell's (or group's) key, so a summary is a function of its rows."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from stlc.sweep.seeds import cell_entropy
from stlc.sweep.stats import STATISTICS, estimate
from stlc.sweep.sweepfile import Sweep

MEASURES = ("value_over_optimum", "exact_value")


def summarize(sweep: Sweep, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The summary of the sweep's rows (rows of other cells are left out)."""
    by_cell: dict[str, list[dict[str, Any]]] = {c.key: [] for c in sweep.cells}
    for row in rows:
        if row["cell"] in by_cell and row["seed_index"] < sweep.seeds:
            by_cell[row["cell"]].append(row)
    groups = []
    for label in dict.fromkeys(c.label for c in sweep.cells):
        cells = [c for c in sweep.cells if c.label == label]
        entries = [_entry(c.key, dict(c.values), [by_cell[c.key]]) for c in cells]
        whole = _entry(f"group {label}", {}, [by_cell[c.key] for c in cells])
        groups.append({"config": label, "cells": entries, "all": whole})
    finished = sum(len(v) for v in by_cell.values())
    return {
        "sweep": str(sweep.path),
        "cells": len(sweep.cells),
        "seeds": sweep.seeds,
        "runs": sweep.runs,
        "finished": finished,
        "failed": sum(1 for v in by_cell.values() for r in v if "error" in r),
        "groups": groups,
    }


def _entry(key: str, values: dict[str, Any], strata: list[list[dict[str, Any]]]) -> dict[str, Any]:
    ok = [[r for r in s if "error" not in r] for s in strata]
    rng = np.random.default_rng(cell_entropy(f"summary {key}"))
    out: dict[str, Any] = {
        "cell": key,
        "values": values,
        "runs": sum(len(s) for s in strata),
        "failed": sum(len(s) - len(o) for s, o in zip(strata, ok, strict=True)),
    }
    for measure in MEASURES:
        data = [np.array([r[measure] for r in s if _number(r.get(measure))]) for s in ok]
        if not any(len(d) for d in data):
            out[measure] = None
            continue
        out[measure] = {
            name: estimate(data, stat, rng).to_json() for name, stat in STATISTICS.items()
        }
    runs = [r for s in ok for r in s]
    reached = [r["episodes_to_095"] for r in runs if r.get("episodes_to_095") is not None]
    out["episodes_to_095"] = {
        "median": float(np.median(reached)) if reached else None,
        "reached": len(reached),
        "of": len(runs),
    }
    for name in ("optimum_pr_robust", "optimum_rho_delta", "optimum_pr_sat"):
        out[name] = runs[0][name] if runs and len(strata) == 1 else None
    return out


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v)


def summary_text(summary: dict[str, Any]) -> str:
    """One table per group: a row per cell (named by the axes that vary) and one for the whole
    group."""
    head = (
        f"{summary['sweep']}: {summary['finished']} of {summary['runs']} runs "
        f"({summary['cells']} cells x {summary['seeds']} seeds), {summary['failed']} failed"
    )
    lines = [head]
    every = [e for g in summary["groups"] for e in g["cells"]]
    varying = [k for k in every[0]["values"] if len({_shown(e["values"][k]) for e in every}) > 1]
    for group in summary["groups"]:
        entries = [*group["cells"], group["all"]]
        names = [_name(e, varying) for e in group["cells"]] + ["all cells"]
        width = max(len(n) for n in names)
        wide = max([20, *(len(_interval(s)) for e in entries for s in _shown_stats(e))])
        lines += ["", f"{group['config']}: exact value / optimum, 95 % stratified-bootstrap CIs"]
        lines.append(
            f"{'cell':<{width}}  {'runs':>4}  {'mean':<{wide}}  {'median':<{wide}}  "
            f"{'IQM':<{wide}}  "
            "episodes to 0.95 (reached)"
        )
        for name, e in zip(names, entries, strict=True):
            lines.append(f"{name:<{width}}  {_runs(e):>4}  {_stats(e, wide)}  {_episodes(e)}")
    return "\n".join(lines)


def _name(entry: dict[str, Any], varying: list[str]) -> str:
    """A cell by the axes whose values differ between cells (all of them are in its key)."""
    return " ".join(f"{k}={_shown(entry['values'][k])}" for k in varying) or "the cell"


def _shown(value: Any) -> str:
    return json.dumps(value, sort_keys=True)


def _runs(e: dict[str, Any]) -> str:
    return f"{e['runs']}" + (f" ({e['failed']} failed)" if e["failed"] else "")


def _shown_stats(e: dict[str, Any]) -> list[dict[str, float]]:
    ratio = e["value_over_optimum"]
    return [] if ratio is None else [ratio[name] for name in STATISTICS]


def _stats(e: dict[str, Any], wide: int) -> str:
    ratio = e["value_over_optimum"]
    if ratio is None:
        return "  ".join(f"{'-':<{wide}}" for _ in STATISTICS)
    shown = [ratio[name] for name in STATISTICS]
    return "  ".join(f"{_interval(s):<{wide}}" for s in shown)


def _interval(s: dict[str, float]) -> str:
    return f"{s['value']:.3f} [{s['low']:.3f}, {s['high']:.3f}]"


def _episodes(e: dict[str, Any]) -> str:
    ep = e["episodes_to_095"]
    median = "-" if ep["median"] is None else f"{ep['median']:g}"
    return f"{median} ({ep['reached']}/{ep['of']})"
