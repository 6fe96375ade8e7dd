"""`stlc train` of a config with `state = "flag"`: train, evaluate, write the run's files.

A flag run keeps no checkpoint (`--resume` is refused): a run is a function of its seed. OUT
gets `curve.csv` (episode, exact value of the greedy policy after that many episodes) and
`eval.json` (the row of stlc.experiments.flag_run).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from stlc.errors import StlcError
from stlc.experiments.flag_run import (
    FlagExperiment,
    FlagResult,
    flag_plan,
    flag_plan_text,
    run_flag,
)
from stlc.fileio import run_directory, write_atomic
from stlc.jsontext import json_text


def train_flag_command(
    experiment: FlagExperiment, seed: int, out: Path, resume: bool, force: bool
) -> tuple[dict[str, Any], str]:
    """`stlc train` of a flag config: train, evaluate, write OUT/curve.csv and eval.json."""
    if resume:
        raise StlcError(
            "--resume: a flag-state run keeps no checkpoint to continue",
            hint="train again without --resume: a run is a function of its seed",
        )
    plan = flag_plan(experiment)
    with run_directory(out, force=force, resumable=False):  # a flag run keeps no checkpoint
        print(flag_plan_text(plan), file=sys.stderr)
        result = run_flag(experiment, seed)
        lines = ["episode,exact_value", *(f"{ep},{v:.10g}" for ep, v in result.curve)]
        write_atomic(out / "curve.csv", "\n".join(lines) + "\n")
        payload = {"config": str(experiment.config.path), "output": str(out), **result.row()}
        write_atomic(out / "eval.json", json_text(payload) + "\n")
    return payload, report_text(result, out)


def report_text(result: FlagResult, out: Path) -> str:
    row, config = result.row(), result.experiment.config
    d = config.delta
    return "\n".join(
        [
            f"trained {config.label} (Problem 1A, delta = {d}) with state 'flag', protocol "
            f"'{row['protocol']}', seed {row['seed']}, {row['episodes']} episodes",
            f"  wrote {out / 'curve.csv'} and {out / 'eval.json'}",
            f"greedy policy, exact values: Pr[theta- >= {d}] {row['exact_value']:.6f}, "
            f"Pr[Phi] {row['exact_pr_sat']:.6f}, Pr[flag criterion] {row['exact_pr_flag']:.6f}",
            f"over {row['rollouts']} rollouts: Pr[sat] {row['pr_sat']:.4f}, Pr[theta- >= {d}] "
            f"{row['pr_robust']:.4f}, mean rho {row['mean_rho']:.4f}, mean theta "
            f"{row['mean_theta']:.3f}",
            f"#Q entries {row['q_entries']}",
        ]
    )
