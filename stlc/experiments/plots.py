"""Figures like the paper's: sample trajectories on the grid, learning curves, histograms."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from stlc.figures import pyplot, save
from stlc.semantics.api import robustness_batch, temporal_robustness_batch
from stlc.semantics.robustness import sat_signal


def write_plots(result: dict[str, Any], out: Path) -> list[Path]:
    from stlc.experiments.config import build_world, load_config, load_formula

    plt = pyplot()
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for row in result["rows"]:
        config = load_config(row["path"])
        world, f = build_world(config), load_formula(config)
        name = f"{row['config'].replace('/', '-')}-{row['state'].replace('+', '_')}"
        fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
        _trajectories(axes[0], world, f, row["_paths"])
        axes[0].set_title(f"{row['problem']} {row['task']}: sample trajectories ({row['state']})")
        curve = row["_curve"]
        axes[1].plot(curve["episode"], curve["rolling_satisfied"], label="rolling Pr(sat), 100 ep.")
        axes[1].set_xlabel("episode")
        axes[1].set_ylim(-0.02, 1.02)
        twin = axes[1].twinx()
        twin.plot(
            curve["episode"],
            curve["rolling_return"],
            color="tab:orange",
            alpha=0.7,
            label="rolling return",
        )
        twin.set_ylabel("rolling return (per step rewards summed)")
        axes[1].set_ylabel("rolling Pr(sat)")
        axes[1].set_title("learning curve")
        axes[1].legend(loc="lower right")
        trace = world.trace(row["_paths"])
        theta = temporal_robustness_batch(f, trace, max_shift=row["theta_cap"])
        axes[2].hist(robustness_batch(f, trace), bins=20, alpha=0.6, label="rho")
        axes[2].hist(theta, bins=20, alpha=0.6, label=f"theta- (cap {row['theta_cap']})")
        axes[2].set_title("rho and theta over the sample rollouts")
        axes[2].legend()
        fig.tight_layout()
        written.append(save(fig, out / f"{name}.png"))
    return written


def _trajectories(ax: Any, world: Any, f: Any, paths: np.ndarray) -> None:
    cells = [n for n in world.nodes if isinstance(n, tuple) and len(n) == 2]
    if len(cells) == world.n_nodes:  # a grid: shade where each predicate holds
        size = max(max(c) for c in cells) + 1
        cols = {s: world.labels[:, j][None, :] for j, s in enumerate(world.signals)}
        for k, body in enumerate(_predicates(f)):
            holds = sat_signal(body, cols, (1, world.n_nodes))[0]
            for i, c in enumerate(world.nodes):
                if holds[i]:
                    ax.add_patch(_rect(c, f"C{k + 2}"))
        ax.set_xlim(0, size)
        ax.set_ylim(0, size)
        ax.set_aspect("equal")
        ax.grid(True)
        ax.set_xticks(range(size + 1))
        ax.set_yticks(range(size + 1))
    xy = world.labels[paths]
    jitter = np.random.default_rng(0).normal(0, 0.06, size=(min(len(paths), 8), 1, xy.shape[2]))
    for k in range(min(len(paths), 8)):
        pts = xy[k] + jitter[k]
        ax.plot(pts[:, 0], pts[:, -1], "-o", ms=3, alpha=0.7)
    start = world.labels[world.start]
    ax.plot(start[0], start[-1], "k*", ms=16)


def _predicates(f: Any) -> list[Any]:
    from stlc.syntax import ast as A

    atoms = [
        n
        for n in A.walk(f.require_fragment().inner_expanded)
        if isinstance(n, A.Compare | A.And)
        and not any(isinstance(m, A.TEMPORAL_TYPES) for m in A.walk(n))
    ]
    # the largest temporal-free sub-formulas: the regions the task talks about
    regions: list[Any] = []
    for node in atoms:
        inside_another = any(node is not r and any(node is m for m in A.walk(r)) for r in atoms)
        if not inside_another and node not in regions:
            regions.append(node)
    return regions


def _rect(cell: tuple[int, int], color: str) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle(cell, 1, 1, color=color, alpha=0.3)
