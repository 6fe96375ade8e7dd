"""The product state at the follow-up's sizes: phi's window machine against the window
construction, and the exact optimum, on the bundled cells of specs/cfer/.

    .venv/bin/python -m benchmarks.machine [--grids 5,10] [--taus 5,10,20] [--delta 4]
        [--tasks reaching,charging,patrolling]

Per cell (reaching F[0,10) F[0,tau) A, charging F[0,10) G[0,tau) C, patrolling
G[0,10) (F[0,tau) A & F[0,tau) B), on the follow-up's world), each in a fresh process so that
its peak resident memory is its own (it includes the ~110 MiB of an idle process with stlc's
kernels loaded):

- machine: phi's minimal window machine built from phi (stlc.mdp.machine) for Problem 1: the
  (state, node) pairs it reaches, the classes they minimise to, seconds;
- windows: the same classes by the construction it replaces, which enumerates every reachable
  window of hrz(phi) - 1 nodes and minimises them (stlc.mdp.quotient.minimise, kept as the
  test oracle), timed in the same run: the baseline is the project's own previous code path,
  exact and vectorised, so the ratio is what building from phi buys; "refused" where its
  window codes do not fit an int64, ">60" where it was stopped after --baseline-seconds;
- optimum: `stlc optimum` (max Pr[theta- >= delta], max E[rho_delta] where Problem 2's machine
  fits, max Pr[sat]), wall and CPU seconds of the process and its peak memory, and which
  machine Problem 2 took: the time-free one, or where that is too large the one layered by
  sample (stlc.mdp.staged), with its size and its dynamic program's product states;
- dry: `stlc optimum --dry-run`'s plans, wall and CPU seconds, and whether it sized Problem 2
  (it builds no layered machine past stlc.mdp.staged.FIRST_TRIPLES triples).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from typing import Any

TASKS = ("reaching", "charging", "patrolling")


def config_path(task: str, grid: int, tau: int, delta: int) -> str:
    return f"specs/cfer/{task}-grid{grid}-tau{tau}-delta{delta}.toml"


def job(stage: str, path: str) -> dict[str, Any]:
    from stlc.compiler.exact import compile_exact
    from stlc.errors import StlcError
    from stlc.experiments.config import build_world, load_config, load_formula

    config = load_config(path)
    world, f = build_world(config), load_formula(config)
    phi = compile_exact(f, "1", config.delta).inner
    start = time.perf_counter()
    out: dict[str, Any] = {}
    if stage == "machine":
        from stlc.mdp.machine import formula_machine

        m = formula_machine(world, phi, True)
        out = {"pairs": m.pairs, "classes": m.quotient.n_classes}
    elif stage == "windows":
        from stlc.mdp.quotient import minimise
        from stlc.mdp.windows import phi_windows

        try:
            windows = phi_windows(world, phi, f.signals, f.exact_fragment().hrz_inner, True)
            out = {"classes": minimise(world, windows).n_classes}
        except StlcError:
            out = {"refused": True}
    elif stage == "dry":
        from stlc.learn.optimum import plan, programs
        from stlc.mdp.machine import MachineTooLarge
        from stlc.mdp.staged import NotBuilt

        for p, d in programs(config.delta):
            try:
                plan(world, f, p, d)
            except NotBuilt:  # the layered machine past FIRST_TRIPLES: the run builds it
                out["p2_unsized"] = True
            except MachineTooLarge:
                continue
    else:
        from stlc.learn.optimum import Plan, optimum
        from stlc.mdp import staged as layers

        layered = layers.staged_machine
        used: list[bool] = []

        def staged(*a: Any, **k: Any) -> Any:
            used.append(True)
            return layered(*a, **k)

        layers.staged_machine = staged  # to say which machine Problem 2 took
        plans: list[Plan] = []
        best = optimum(world, f, config.delta, report=plans.append)
        out = best.to_json()
        for sizes in plans:
            if " problem 2," in sizes.name:
                out = {**out, "p2_size": sizes.phi_windows, "p2_states": sizes.states}
                out["p2_machine"] = "layered" if used else "free"
    out["seconds"] = time.perf_counter() - start
    out["mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def run_job(stage: str, path: str, timeout: float | None = None) -> dict[str, Any]:
    """One stage in a fresh process; "wall": the process's seconds, start-up and imports
    included (what `stlc optimum` takes as a command), "cpu" its user + system seconds."""
    start = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    try:
        done = subprocess.run(
            [sys.executable, "-m", "benchmarks.machine", "--job", stage, path],
            capture_output=True,
            text=True,
            check=True,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        return {"timeout": timeout}
    result: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    result["wall"] = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    result["cpu"] = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return result


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grids", default="5,10")
    parser.add_argument("--taus", default="5,10,20")
    parser.add_argument("--delta", type=int, default=4)
    parser.add_argument("--tasks", default=",".join(TASKS))
    parser.add_argument(
        "--baseline-seconds", type=float, default=60.0, help="stop the window construction after"
    )
    parser.add_argument("--job", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.job:
        print(json.dumps(job(*args.job)))
        return
    head = (
        f"{'task':<11}{'n':>3}{'tau':>4}  {'pairs':>7} {'classes':>8} {'machine s':>9} "
        f"{'windows s':>9} {'ratio':>7}  {'optimum s':>9} {'cpu':>5} {'MiB':>5} {'dry s':>5} "
        f"{'cpu':>4}  "
        f"{'Pr[θ≥δ]':>10} {'Pr[sat]':>10} {'E[ρ_δ]':>8}  {'E[ρ_δ] machine':>16} {'DP states':>9}"
    )
    print(head)
    print("-" * len(head))
    for grid in (int(x) for x in args.grids.split(",")):
        for tau in (int(x) for x in args.taus.split(",")):
            for task in args.tasks.split(","):
                path = config_path(task, grid, tau, args.delta)
                m, o = run_job("machine", path), run_job("optimum", path)
                dry = run_job("dry", path)
                w = run_job("windows", path, timeout=args.baseline_seconds)
                if w.get("refused"):
                    windows, ratio = "refused", "-"
                elif w.get("timeout"):
                    windows = f">{args.baseline_seconds:.0f}"
                    ratio = f">{args.baseline_seconds / m['seconds']:.0f}x"
                else:
                    assert w["classes"] == m["classes"], (path, w, m)
                    windows, ratio = f"{w['seconds']:.2f}", f"{w['seconds'] / m['seconds']:.1f}x"
                rho = "-" if o["rho_delta"] is None else f"{o['rho_delta']:.4f}"
                machine = f"{o['p2_machine']} {o['p2_size']}" if "p2_size" in o else "-"
                unsized = "*" if dry.get("p2_unsized") else " "
                print(
                    f"{task:<11}{grid:>3}{tau:>4}  {m['pairs']:>7} {m['classes']:>8} "
                    f"{m['seconds']:>9.2f} {windows:>9} {ratio:>7}  {o['wall']:>9.1f} "
                    f"{o['cpu']:>5.1f} {o['mib']:>5.0f} {dry['wall']:>5.1f}{unsized}"
                    f"{dry['cpu']:>4.1f}  {o['pr_robust']:>10.6f} "
                    f"{o['pr_sat']:>10.6f} {rho:>8}  {machine:>16} {o.get('p2_states', '-'):>9}",
                    flush=True,
                )
    print(
        "\nmachine/windows: Problem 1's minimal window machine built from phi, and by enumerating "
        "every window (the\n  oracle); optimum, dry: `stlc optimum` and `--dry-run`, wall "
        "seconds of the process (start-up\n  included) and its CPU seconds (user + system); "
        "'*': the dry run did not size Problem 2 (its\n  layered machine passes "
        "stlc.mdp.staged.FIRST_TRIPLES); E[ρ_δ] '-' where Problem 2's machine is larger than\n"
        "  stlc builds; E[ρ_δ] machine: Problem 2's, time-free ((state, node) pairs) or layered "
        "by sample\n  ((sample, state, node) triples), and its dynamic program's product states."
    )


if __name__ == "__main__":
    main()
