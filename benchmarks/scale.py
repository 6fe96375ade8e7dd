"""Scaling beyond the paper's examples: states, time and peak memory, by grid size and tau.

    .venv/bin/python -m benchmarks.scale [--sizes 4-10] [--taus 3-8,10,15,20] [--full]
        [--states ...] [--timeout SECONDS]

The family (n = 5, tau = 7 is the bundled specs/deliver.toml): an n x n grid with the paper's
slip, the start at cell (n // 2, 0), obstacles at (1, n // 2) and (n - 2, n // 2); Problem 2A
(its reward has the most distinct values) of

    F[0, 3n + 1) (pickup & F[0, k) dropoff)

with pickup the top-left cell and dropoff k - 1 diagonal steps from it (clipped to the grid),
delta = 2 (1 at tau = 3) and k = tau - delta, so that hrz(phi) + delta = tau.

By default two sweeps: grid sizes 4..10 at tau = 7, and tau 3..8 at n = 5 (`--full`: every
pair; `--taus` and `--sizes` take ranges and lists, e.g. 3-8,10,15,20). A stage that passes
`--timeout` seconds is stopped and shown as ">T". Per row, each stage runs in a fresh
process, so its peak is its own (the resident set's high-water mark, `ru_maxrss`, which
includes the ~110 MiB of an idle process that has imported stlc and loaded its compiled
kernels; the first line prints that idle figure):

- tables: the learner's MDP for the tau state (`windows`: every reachable window of hrz(phi)
  nodes, with phi's value on it) and for the product state (`histories`: the reachable
  (state, node) pairs of phi's window machine built from phi, and `classes`: what they
  minimise to); `windows` is "refused" where the tau state's window codes do not fit an
  int64 (5 bits a node on the 5 x 5 grid: from tau = 13 on);
- optimum: the layered dynamic program of Problem 2 (the forward pass's product states) as
  `stlc optimum` runs it;
- train STATE: `stlc train` with that state option and its default protocol (authors for tau,
  long for product and tau+time), then the 1000-rollout evaluation and the exact value of the
  learned policy, printed as a share of the optimum ("-" where the policy's state distribution
  outgrows the exact evaluation's memory share, as a tau-state policy's does: it acts at random
  wherever it saw nothing, and then only the sampled Pr(sat) stands).

There is no baseline here: this benchmark measures absolute sizes against targets (on the n = 5,
tau = 7 row: optimum within 60 s and under 2 GB; training, any state option, under 1 GB);
benchmarks/machine.py times the product state's construction against the one it replaced.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

STAGES = ("tables", "optimum")
SPEC = """signal x in [0, {n}], y in [0, {n}]
pred pickup := 0 < x < 1 & {top} < y < {n}
pred dropoff := {dx} < x < {dx1} & {dy} < y < {dy1}
spec deliver := F[0,{H}) (pickup & F[0,{k}) dropoff)
"""
CONFIG = """[world]
kind = "grid"
size = {n}
start = [{start}, 0]
obstacles = [[1, {mid}], [{right}, {mid}]]
slip = "paper"

[task]
spec = "deliver.stl"
problem = "2A"
delta = {delta}
beta = 50

[learning]
state = "{state}"
seed = 0

[evaluation]
rollouts = 1000
"""


def delta_of(tau: int) -> int:
    return 1 if tau <= 3 else 2


def write_case(folder: Path, n: int, tau: int, state: str) -> Path:
    """The spec and config of one member of the family; returns the config's path."""
    delta = delta_of(tau)
    k = tau - delta
    dx, dy = min(k - 1, n - 1), max(n - 1 - (k - 1), 0)
    spec = SPEC.format(n=n, top=n - 1, dx=dx, dx1=dx + 1, dy=dy, dy1=dy + 1, H=3 * n + 1, k=k)
    (folder / "deliver.stl").write_text(spec)
    config = CONFIG.format(n=n, start=n // 2, mid=n // 2, right=n - 2, delta=delta, state=state)
    path = folder / f"deliver-{state}.toml"
    path.write_text(config)
    return path


def job(stage: str, n: int, tau: int) -> dict[str, Any]:
    """One stage of one row, in this process; returns its figures."""
    from stlc.experiments.config import load_config
    from stlc.experiments.run import prepare, run_experiment
    from stlc.learn.optimum import optimum_value

    with tempfile.TemporaryDirectory() as tmp:
        state = stage.removeprefix("train ") if stage.startswith("train") else "product"
        config = load_config(write_case(Path(tmp), n, tau, state))
        start = time.perf_counter()
        out: dict[str, Any] = {}
        if stage == "idle":
            prepare(load_config(write_case(Path(tmp), 4, 3, "tau")), state="tau")
            start = time.perf_counter()
        elif stage == "tables":
            from stlc.errors import StlcError

            try:
                out["windows"] = prepare(config, state="tau").mdp.windows.count
            except StlcError:
                out["windows"] = "refused"
            product = prepare(config, state="product").mdp
            assert product.quotient is not None
            out["histories"] = int(product.quotient.n_windows)
            out["classes"] = int(product.quotient.n_classes)
        elif stage == "optimum":
            from stlc.experiments.config import build_world, load_formula

            plans: list[Any] = []
            world, f = build_world(config), load_formula(config)
            value = optimum_value(world, f, "2", config.delta, report=plans.append)
            out["optimum"] = value
            out["dp_states"] = plans[0].states
        else:
            result = run_experiment(prepare(config), seed=0, progress=False)
            out["q_entries"] = result.evaluation.q_entries
            out["exact"] = result.evaluation.exact_value
            out["pr_sat"] = result.evaluation.metrics.pr_sat
        out["seconds"] = time.perf_counter() - start
    out["peak_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def run_job(stage: str, n: int, tau: int, timeout: float | None = None) -> dict[str, Any]:
    """`job` in a fresh interpreter, so that its peak memory is its own."""
    args = [sys.executable, "-m", "benchmarks.scale", "--job", stage, str(n), str(tau)]
    root = Path(__file__).resolve().parents[1]
    try:
        done = subprocess.run(args, capture_output=True, text=True, cwd=root, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timeout after {timeout:.0f} s", "timeout": timeout}
    if done.returncode != 0:
        said = [x for x in done.stderr.splitlines() if "error: " in x] or ["failed"]
        return {"error": said[-1]}
    return dict(json.loads(done.stdout.strip().splitlines()[-1]))


def span(text: str) -> list[int]:
    """The integers of ranges and lists such as 4-10 or 3-8,10,15,20."""
    out: list[int] = []
    for part in text.split(","):
        low, _, high = part.partition("-")
        out += range(int(low), int(high or low) + 1)
    return list(dict.fromkeys(out))


def rows(sizes: list[int], taus: list[int], full: bool) -> list[tuple[int, int]]:
    if full:
        return [(n, tau) for n in sizes for tau in taus]
    pairs = [(n, 7) for n in sizes] + [(5, tau) for tau in taus]
    return list(dict.fromkeys(pairs))


def cell(figures: dict[str, Any], key: str, fmt: str) -> str:
    if "timeout" in figures:
        return f">{figures['timeout']:.0f}"
    if "error" in figures:
        refused = any(word in figures["error"] for word in ("limit", "more than", "fit"))
        return "refused" if refused else "error"
    value = figures.get(key)
    if isinstance(value, str):
        return value
    return "-" if value is None else format(value, fmt)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="4-10", help="grid sizes, e.g. 4-10")
    parser.add_argument("--taus", default="3-8", help="tau values, e.g. 3-8")
    parser.add_argument("--full", action="store_true", help="every (size, tau) pair")
    parser.add_argument(
        "--states", default="product,tau", help="state options to train (comma-separated)"
    )
    parser.add_argument("--timeout", type=float, help="stop a stage after this many seconds")
    parser.add_argument("--job", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.job:
        stage, n, tau = args.job[0], int(args.job[1]), int(args.job[2])
        print(json.dumps(job(stage, n, tau)))
        return
    trains = [f"train {s}" for s in args.states.split(",") if s]
    idle = run_job("idle", 4, 3)
    if "error" in idle:
        raise SystemExit(f"error: {idle['error']}")
    print(f"idle process with stlc and its kernels loaded: {idle['peak_mib']:.0f} MiB peak")
    head = "| n | tau | windows | histories | classes | tables s | MiB "
    head += "| DP states | optimum | DP s | MiB |"
    head += "".join(f" {t} s | MiB | Pr(sat) | exact/opt |" for t in trains)
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for n, tau in rows(span(args.sizes), span(args.taus), args.full):
        tables, dp = (
            run_job("tables", n, tau, args.timeout),
            run_job("optimum", n, tau, args.timeout),
        )
        line = (
            f"| {n} | {tau} | {cell(tables, 'windows', 'd')} | {cell(tables, 'histories', 'd')} "
            f"| {cell(tables, 'classes', 'd')} "
            f"| {cell(tables, 'seconds', '.1f')} | {cell(tables, 'peak_mib', '.0f')} "
            f"| {cell(dp, 'dp_states', 'd')} | {cell(dp, 'optimum', '.4f')} "
            f"| {cell(dp, 'seconds', '.1f')} | {cell(dp, 'peak_mib', '.0f')} |"
        )
        for stage in trains:
            trained = run_job(stage, n, tau, args.timeout)
            share = "-"
            if trained.get("exact") is not None and dp.get("optimum"):
                share = f"{trained['exact'] / dp['optimum']:.3f}"
            line += (
                f" {cell(trained, 'seconds', '.1f')} | {cell(trained, 'peak_mib', '.0f')} "
                f"| {cell(trained, 'pr_sat', '.3f')} | {share} |"
            )
        print(line, flush=True)


if __name__ == "__main__":
    main()
