"""Deep RL with STL rewards: do temporally-robust rewards buy policies that survive delays?

    python benchmarks/deep_rl.py [--quick | --sweep SWEEP.toml ...] [--out DIR]
                                 [--backend local|ray] [--address A] [--jobs 1]
                                 [--table-only] [--json]

The table is a sweep (`stlc sweep`, docs/sweeps.md): each config of specs/sweeps/deep-rl/ is
a Gymnasium env with an STL task, the axis "task.reward" gives the rows, and every run is one
PPO training of one seed (`stlc.gym.ppo`), so the same file runs here or on a Ray cluster
(`--backend ray`). This script runs the sweep's missing runs into `--out` (resuming what is
stored) and renders the table from the stored runs alone; `--table-only` runs nothing. The
default is two sweeps, deep-rl.toml and deep-rl-flag.toml (the flag-state rows, on the tasks
whose phi has a flag form), each in its own store runs/sweep-NAME.

Each run trains Stable-Baselines3 PPO on the env wrapped in `stlc.gym.TemporalRobustReward`
and evaluates the deterministic policy on fresh episodes, first as trained and then with
every action held back by d = 1..delta steps (`stlc.gym.ActionDelay`). One row per cell
(env, reward), over seeds: the IQM (interquartile mean) with a 95 % percentile bootstrap
interval (seeded, from 3 seeds on) of

    Pr(sat)       the trace satisfies Phi                  (no delay)
    Pr(θ≥δ)       theta-(Phi) >= delta: robust to delays    (no delay)
    sat|d=k       Pr(sat) when every action arrives k steps late
    ρ_δ           mean delayed robustness rho_delta         (no delay)

All rewards of a task are trained with the same PPO settings, seeds and evaluation episodes,
side by side in one sweep: rho-dense (robustness of phi's newest window every step) is the
baseline that learns, the reward a user would try first. Rewards (`stlc.gym.ppo.REWARDS`):
`rho` (STLGym's sparse robustness), `rho-dense`, `1A`, `2A` (the paper's, beta="auto";
`2A@50` picks beta), `1A+shape`/`2A+shape` (shaping="rho"), `1A+tau`/`2A+tau`/`rho-dense+tau`
(observe="tau", without the time left), `1A+flag`/`2A+flag` (the
authors' flag state as the observation), `product` (the exact product state, Problem 2) and
`product1` (Problem 1). `--quick` is specs/sweeps/deep-rl-quick.toml (reach; rho-dense, 1A,
2A; 2 seeds of 10240 steps; 50 episodes per delay), under 10 minutes on a loaded 2-core
machine. Needs the rl extra: pip install '.[rl]'.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from stlc.sweep import load_sweep, read_rows, run_sweep

ROOT = Path(__file__).resolve().parents[1]
FULL = ROOT / "specs" / "sweeps" / "deep-rl.toml"
FLAG = ROOT / "specs" / "sweeps" / "deep-rl-flag.toml"
QUICK = ROOT / "specs" / "sweeps" / "deep-rl-quick.toml"
SHORT = {
    "stlc/PointReach-v0": "reach",
    "stlc/PointPatrol-v0": "patrol",
    "stlc/PointCharge-v0": "charge",
    "stlc/PointTightPatrol-v0": "tight-patrol",
    "CartPole-v1": "cartpole",
    "MountainCarContinuous-v0": "mountaincar",
}


#: Bootstrap resamples of a cell's interval.
RESAMPLES = 2000


def iqm(values: np.ndarray) -> np.ndarray:
    """The interquartile mean over the last axis: the mean of the middle half (a quarter of
    the values, rounded down, cut from each end; scipy's trim_mean(x, 0.25))."""
    x = np.sort(values, axis=-1)
    cut = int(0.25 * x.shape[-1])
    return np.asarray(np.mean(x[..., cut : x.shape[-1] - cut], axis=-1))


def summary(values: list[float]) -> dict[str, float]:
    """IQM, its 95 % percentile bootstrap interval (seeded; NaN with fewer than 3 seeds) and
    the median."""
    x = np.array(values, dtype=float)
    lo = hi = float("nan")
    if len(x) >= 3:
        resampled = x[np.random.default_rng(0).integers(0, len(x), (RESAMPLES, len(x)))]
        lo, hi = (float(q) for q in np.percentile(iqm(resampled), [2.5, 97.5]))
    return {"iqm": float(iqm(x)), "low": lo, "high": hi, "median": float(np.median(x))}


def cell(s: dict[str, float]) -> str:
    if np.isnan(s["low"]):
        return f"{s['iqm']:.2f}"
    return f"{s['iqm']:.2f} [{s['low']:.2f},{s['high']:.2f}]"


def table_rows(keys: list[str], rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One entry per cell (in the sweep's order) with its finished runs' metrics."""
    out = []
    for key in keys:
        runs = [r for r in rows if r["cell"] == key and "error" not in r]
        failed = sum(1 for r in rows if r["cell"] == key and "error" in r)
        if not runs:
            continue
        first = runs[0]
        metrics = [k for k in ("pr_sat", "pr_robust") if k in first]
        metrics += [*sorted(k for k in first if k.startswith("sat_d")), "mean_rho_delta"]
        out.append(
            {
                "cell": key,
                "env": SHORT.get(first["env"], first["env"]),
                "reward": first["reward"],
                "beta": first["beta"],
                "steps": first["steps"],
                "seeds": len(runs),
                "failed": failed,
                "seconds": float(np.mean([r["timing"]["wall_seconds"] for r in runs])),
                **{m: summary([r[m] for r in runs]) for m in metrics},
            }
        )
    return out


def table(entries: list[dict[str, Any]]) -> str:
    delays = sorted({k for e in entries for k in e if k.startswith("sat_d")})
    head = ["env", "reward", "beta", "steps", "seeds", "Pr(sat)", "Pr(θ≥δ)"]
    head += [f"sat|d={k[5:]}" for k in delays] + ["ρ_δ", "s/run"]
    lines = []
    for e in entries:
        beta = "-" if e["beta"] is None else f"{e['beta']:g}"
        seeds = f"{e['seeds']}" + (f" ({e['failed']} failed)" if e["failed"] else "")
        cells = [e["env"], e["reward"], beta, str(e["steps"]), seeds]
        cells += [cell(e[k]) for k in ("pr_sat", "pr_robust")]
        cells += [cell(e[k]) if k in e else "-" for k in delays]
        cells += [f"{e['mean_rho_delta']['iqm']:.3f}", f"{e['seconds']:.0f}"]
        lines.append(cells)
    widths = [max(len(x) for x in col) for col in zip(head, *lines, strict=True)]
    fmt = "  ".join(f"{{:{'<' if i < 2 else '>'}{w}}}" for i, w in enumerate(widths))
    out = [fmt.format(*head), "-" * (sum(widths) + 2 * len(widths) - 2)]
    return "\n".join(out + [fmt.format(*c) for c in lines])


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    which = p.add_mutually_exclusive_group()
    which.add_argument("--quick", action="store_true", help=f"the sweep {QUICK.name}")
    which.add_argument(
        "--sweep",
        type=Path,
        action="append",
        help=f"a sweep file of deep-RL runs, repeatable (default: {FULL.name} and {FLAG.name})",
    )
    p.add_argument("--out", type=Path, help="the store of one sweep (default: runs/sweep-NAME)")
    p.add_argument("--backend", choices=("local", "ray"), default="local")
    p.add_argument("--address", help="a Ray cluster's address (--backend ray)")
    p.add_argument("--jobs", type=int, default=1, help="workers (default 1: one PPO at a time)")
    p.add_argument("--table-only", action="store_true", help="render the stored runs only")
    p.add_argument("--json", action="store_true", help="also print the rows as one JSON object")
    args = p.parse_args(argv)
    args.sweeps = [QUICK] if args.quick else (args.sweep or [FULL, FLAG])
    if args.out is not None and len(args.sweeps) > 1:
        p.error("--out is the store of one sweep: give one --sweep with it")
    args.outs = [args.out or Path("runs") / f"sweep-{s.stem}" for s in args.sweeps]
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    entries, wall, where = [], 0.0, []
    for path, out in zip(args.sweeps, args.outs, strict=True):
        sweep = load_sweep(path)
        if args.table_only:
            rows = read_rows(out)
        else:
            rows = run_sweep(sweep, out, args.backend, args.jobs, args.address).rows
            wall += sum(r["timing"]["wall_seconds"] for r in rows if "timing" in r)
        entries += table_rows([c.key for c in sweep.cells], rows)
        where.append(f"{sweep.seeds} seeds per row in {path.name}, store {out}")
    print(table(entries))
    print(
        f"\nPPO ({'; '.join(where)}); cells: IQM over seeds [95 % bootstrap interval, from 3 "
        "seeds]; ρ_δ: IQM of the mean; s/run: wall seconds per run (training and evaluation)."
    )
    if not args.table_only:
        print(f"run time of the stored runs: {wall:.0f} s")
    if args.json:
        print(json.dumps({"rows": entries}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
