"""phi's machine layered by sample for Problem 2: the compiled construction (stlc.mdp.staged)
against the numpy one it replaced (tests/reference_staged.py), on the follow-up's cells.

    .venv/bin/python -m benchmarks.staged [--grids 5,10] [--taus 5,10,20] [--delta 4]
        [--tasks reaching,charging,patrolling] [--old-triples 400000] [--timeout 600]

Per cell, each construction in a fresh process (so that its peak resident memory is its own,
including the ~160 MiB of a process with stlc's kernels loaded): the machine's build and
minimisation (wall and CPU seconds, once numba has loaded the kernels), its (sample, state,
node) triples and classes, then max E[rho_delta] by the optimum's dynamic program over that
machine (seconds), and the process's peak memory. The baseline is the project's previous code
path: numpy sorting of the triples' codes, one store of every sample's machine states, Moore's
refinement by numpy's unique per layer, within its budget of 400 000 triples ("refused" beyond
it; --old-triples raises it, with STLC_MAX_MEMORY to match). Where both run, the two optima
must be equal bit for bit ("same" column).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from typing import Any

from benchmarks.machine import TASKS, config_path


def job(stage: str, path: str, old_triples: int) -> dict[str, Any]:
    import stlc
    from stlc.compiler.exact import compile_exact
    from stlc.experiments.config import build_world, load_config, load_formula
    from stlc.learn.optimum import optimum_value
    from stlc.mdp import tables
    from stlc.mdp.machine import MachineTooLarge
    from stlc.mdp.staged import staged_machine
    from tests.reference_staged import reference_staged_machine

    config = load_config(path)
    world, f = build_world(config), load_formula(config)
    objective = compile_exact(f, "2", config.delta)
    build = staged_machine if stage == "new" else reference_staged_machine
    tiny = stlc.loads_spec(f"signal {', '.join(world.signals)}\nspec w := G[0,2) F[0,2) x > 0.5")
    build(world, compile_exact(tiny["w"], "2", 1), False)  # numba loads its cached kernels
    start, cpu = time.perf_counter(), time.process_time()
    try:
        if stage == "new":
            machine = staged_machine(world, objective, False)
        else:
            machine = reference_staged_machine(world, objective, False, old_triples)
    except MachineTooLarge:
        return {"refused": True}
    out: dict[str, Any] = {
        "build": time.perf_counter() - start,
        "build_cpu": time.process_time() - cpu,
        "triples": machine.pairs,
        "classes": machine.quotient.n_classes,
    }
    tables.optimum_machine = lambda w, o, b: machine  # type: ignore[assignment]
    start = time.perf_counter()
    out["value"] = optimum_value(world, f, "2", config.delta).hex()
    out["dp"] = time.perf_counter() - start
    out["mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def run_job(stage: str, path: str, old_triples: int, timeout: float) -> dict[str, Any]:
    try:
        done = subprocess.run(
            [sys.executable, "-m", "benchmarks.staged", "--job", stage, path, str(old_triples)],
            capture_output=True,
            text=True,
            check=True,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        return {"timeout": timeout}
    result: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def _cells(r: dict[str, Any], timeout: float) -> str:
    if r.get("refused"):
        return f"{'refused':>9} {'':>8} {'':>8} {'':>6}"
    if r.get("timeout"):
        return f"{'>' + format(timeout, '.0f'):>9} {'':>8} {'':>8} {'':>6}"
    return f"{r['build']:>9.2f} {r['build_cpu']:>8.2f} {r['dp']:>8.2f} {r['mib']:>6.0f}"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grids", default="5,10")
    parser.add_argument("--taus", default="5,10,20")
    parser.add_argument("--delta", type=int, default=4)
    parser.add_argument("--tasks", default=",".join(TASKS))
    parser.add_argument("--old-triples", type=int, default=400_000)
    parser.add_argument("--timeout", type=float, default=600.0)
    parser.add_argument("--job", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.job:
        print(json.dumps(job(args.job[0], args.job[1], int(args.job[2]))))
        return
    part = f"{'build s':>9} {'cpu s':>8} {'DP s':>8} {'MiB':>6}"
    head = (
        f"{'task':<11}{'n':>3}{'tau':>4} {'triples':>9} {'classes':>9}  new: {part}  "
        f"old: {part}  {'ratio':>6}  {'E[ρ_δ]':<20} same"
    )
    print(head)
    print("-" * len(head))
    for grid in (int(x) for x in args.grids.split(",")):
        for tau in (int(x) for x in args.taus.split(",")):
            for task in args.tasks.split(","):
                path = config_path(task, grid, tau, args.delta)
                new = run_job("new", path, args.old_triples, args.timeout)
                old = run_job("old", path, args.old_triples, args.timeout)
                ok = "value" in new and "value" in old
                same = ("yes" if new["value"] == old["value"] else "NO") if ok else "-"
                ratio = f"{old['build'] / new['build']:.1f}x" if ok else "-"
                value = repr(float.fromhex(new["value"])) if "value" in new else "-"
                print(
                    f"{task:<11}{grid:>3}{tau:>4} {new.get('triples', '-'):>9} "
                    f"{new.get('classes', '-'):>9}  new: {_cells(new, args.timeout)}  "
                    f"old: {_cells(old, args.timeout)}  {ratio:>6}  {value:<20} {same}",
                    flush=True,
                )
    print(
        "\nbuild s, cpu s: the layered machine built and minimised (wall, CPU); DP s: max "
        "E[ρ_δ] over it;\nMiB: the process's peak; ratio: old build s / new build s; same: "
        "the two optima bit for bit."
    )


if __name__ == "__main__":
    main()
