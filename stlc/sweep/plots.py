"""Figures of a sweep: per group of cells, the learning curves (median rolling satisfaction over
seeds with the interquartile band) and, over the first two axes of more than one value, a
heatmap of the mean exact value over the optimum (other axes averaged)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from stlc.figures import pyplot, save
from stlc.sweep.sweepfile import Sweep


def write_plots(sweep: Sweep, rows: list[dict[str, Any]], directory: Path) -> list[Path]:
    """Write the figures; return their paths (none for a group without finished runs)."""
    ok: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        if "error" not in r and "rolling_satisfied" in r.get("curve", {}):  # not flag rows
            ok.setdefault(r["cell"], []).append(r)
    written = []
    for label in dict.fromkeys(c.label for c in sweep.cells):
        cells = [c for c in sweep.cells if c.label == label and ok.get(c.key)]
        if not cells:
            continue
        name = label.replace("/", "-")
        written.append(
            _curves(label, [(c.key, ok[c.key]) for c in cells], directory / f"curves-{name}.png")
        )
        axes = [a for a, values in sweep.axes if len(values) > 1]
        if len(axes) >= 2:
            path = directory / f"heatmap-{name}.png"
            written.append(_heatmap(label, sweep, axes[0], axes[1], ok, path))
    return written


def _curves(label: str, cells: list[tuple[str, list[dict[str, Any]]]], path: Path) -> Path:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 5))
    for key, runs in cells:
        lengths = {len(r["curve"]["episode"]) for r in runs}
        if len(lengths) != 1:  # runs of one cell share their episodes; skip anything else
            continue
        x = np.asarray(runs[0]["curve"]["episode"])
        y = np.array([r["curve"]["rolling_satisfied"] for r in runs])
        low, mid, high = np.percentile(y, [25, 50, 75], axis=0)
        (line,) = ax.plot(x, mid, label=key[len(label) :].strip() or label)
        ax.fill_between(x, low, high, color=line.get_color(), alpha=0.2)
    ax.set_xlabel("episode")
    ax.set_ylabel("rolling Pr[sat] of training episodes")
    ax.set_title(f"{label}: median over seeds, interquartile band")
    ax.legend(fontsize=7)
    return save(fig, path)


def _heatmap(
    label: str, sweep: Sweep, a: str, b: str, ok: dict[str, list[dict[str, Any]]], path: Path
) -> Path:
    values = dict(sweep.axes)
    xs, ys = list(values[a]), list(values[b])
    index = {json.dumps(v, sort_keys=True): i for i, v in enumerate(xs)}
    jndex = {json.dumps(v, sort_keys=True): j for j, v in enumerate(ys)}
    sums, counts = np.zeros((len(ys), len(xs))), np.zeros((len(ys), len(xs)))
    for cell in sweep.cells:
        if cell.label != label:
            continue
        v = dict(cell.values)
        i, j = index[json.dumps(v[a], sort_keys=True)], jndex[json.dumps(v[b], sort_keys=True)]
        for r in ok.get(cell.key, []):
            if isinstance(r.get("value_over_optimum"), int | float):
                sums[j, i] += r["value_over_optimum"]
                counts[j, i] += 1
    grid = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 5))
    image = ax.imshow(grid, origin="lower", cmap="viridis", vmin=0, vmax=1)
    ax.set_xticks(range(len(xs)), [str(x) for x in xs])
    ax.set_yticks(range(len(ys)), [str(y) for y in ys])
    ax.set_xlabel(a)
    ax.set_ylabel(b)
    for j in range(len(ys)):
        for i in range(len(xs)):
            if counts[j, i]:
                ax.text(i, j, f"{grid[j, i]:.2f}", ha="center", va="center", color="w")
    fig.colorbar(image, ax=ax, label="mean exact value / optimum")
    ax.set_title(f"{label} (other axes averaged)")
    return save(fig, path)
