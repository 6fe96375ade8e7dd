"""What a sweep will run, known before it starts: every cell validated, its runs split into
chunks of seeds that last about a second each, and (`--dry-run`) the largest cell's plan.

Chunking changes nothing in the results (every run is seeded by its cell and index alone); it
only amortises a worker's set-up of a cell (the MDP, the optimum, numba's first compile) over
several runs, and keeps a lost task cheap to redo.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from stlc.errors import ConfigError, StlcError
from stlc.experiments.flag_run import FlagExperiment
from stlc.experiments.run import TrainPlan, prepare_any, train_plan
from stlc.gym import ppo
from stlc.limits import size_text
from stlc.report import train_plan_text
from stlc.sweep.materialize import materialized
from stlc.sweep.seeds import run_seed
from stlc.sweep.store import Run
from stlc.sweep.sweepfile import Cell, Sweep
from stlc.sweep.worker import Chunk

#: Steps (training episodes and evaluation rollouts) a worker runs in about a second, with
#: room for a loaded machine: chunks aim at this many.
STEPS_PER_CHUNK = 200_000
#: A PPO step (`stlc.gym.ppo`: a policy forward pass and its share of the updates) counts as
#: this many tabular steps: a deep-RL run is a chunk of its own.
PPO_STEP = 1000


@dataclass(frozen=True)
class CellInfo:
    cell: Cell
    episodes: int
    steps: int
    """Steps per episode and rollout."""
    rollouts: int
    plan: TrainPlan | None = None

    @property
    def chunk(self) -> int:
        """Seeds per chunk: about STEPS_PER_CHUNK steps."""
        per_run = (self.episodes + self.rollouts) * self.steps
        return max(1, STEPS_PER_CHUNK // max(1, per_run))


def check_cell(cell: Cell, plan: bool = False) -> CellInfo:
    """Validate a cell as a run prepares it (config, world, formula, the learner's MDP and
    episodes); errors name the cell. With `plan`, also its training plan."""
    if ppo.is_gym(cell.document):  # a deep-RL run: a PPO step costs about PPO_STEP steps
        run = ppo.parse(cell.document, f"cell {cell.key}")
        try:
            ppo.check(run, cell.spec_text)
        except StlcError as exc:  # the wrapper's own errors do not know the cell
            raise ConfigError(f"cell {cell.key}: {exc.message}", hint=exc.hint) from None
        return CellInfo(cell, int(run.ppo["steps"]), PPO_STEP, run.episodes * (run.delta + 1))
    with materialized(cell) as config:
        experiment = prepare_any(config)
        if isinstance(experiment, FlagExperiment):  # no TrainPlan: not in `largest`
            episodes = experiment.learning.episodes
            return CellInfo(cell, episodes, experiment.machine.steps, config.rollouts)
        steps = experiment.mdp.steps(experiment.learning)
        episodes = experiment.learning.episodes
        sizes = train_plan(experiment) if plan else None
        return CellInfo(cell, episodes, steps, config.rollouts, sizes)


def check_cells(sweep: Sweep, plan: bool = False) -> list[CellInfo]:
    return [check_cell(c, plan) for c in sweep.cells]


def chunks(
    infos: list[CellInfo], seeds: int, done: set[Run], size: int | None = None
) -> list[Chunk]:
    """The chunks of the runs not in `done`, cell by cell in seed order; `size` fixes the seeds
    per chunk (default: each cell's own, about a second of work)."""
    out = []
    for info in infos:
        key = info.cell.key
        todo = [(i, run_seed(key, i)) for i in range(seeds) if (key, i) not in done]
        step = size or info.chunk
        out += [Chunk(info.cell, tuple(todo[s : s + step])) for s in range(0, len(todo), step)]
    return out


def plan_bytes(plan: TrainPlan) -> int:
    """The memory of a run's Q table and learning curve, as `stlc train --dry-run` counts it."""
    states = plan.reachable_states if plan.reachable_states is not None else plan.max_table_states
    return states * plan.bytes_per_state + plan.curve_bytes


def largest(infos: list[CellInfo]) -> tuple[Cell, TrainPlan] | None:
    """The cell whose run needs the most memory, and its plan (infos checked with `plan`)."""
    best: tuple[Cell, TrainPlan] | None = None
    for info in infos:
        if info.plan is not None and (best is None or plan_bytes(info.plan) > plan_bytes(best[1])):
            best = (info.cell, info.plan)
    return best


def dry_run(sweep: Sweep, infos: list[CellInfo], done: set[Run]) -> dict[str, Any]:
    """The `--dry-run` report: cells, runs, chunks and the largest cell's plan."""
    todo = chunks(infos, sweep.seeds, done)
    big = largest(infos)
    cells = [
        {
            "cell": i.cell.key,
            "runs": sweep.seeds,
            "stored": sum(1 for s in range(sweep.seeds) if (i.cell.key, s) in done),
            "seeds_per_chunk": min(i.chunk, sweep.seeds),
        }
        for i in infos
    ]
    out: dict[str, Any] = {
        "sweep": str(sweep.path),
        "cells": cells,
        "runs": sweep.runs,
        "to_run": sum(len(c.runs) for c in todo),
        "chunks": len(todo),
        "largest": None,
    }
    if big is not None:
        cell, plan = big
        out["largest"] = {"cell": cell.key, "plan": asdict(plan), "bytes": plan_bytes(plan)}
    return out


def dry_run_text(report: dict[str, Any]) -> str:
    lines = [f"{c['cell']}: {c['runs']} runs, {c['stored']} stored" for c in report["cells"]]
    lines.append(
        f"{len(report['cells'])} cells, {report['runs']} runs, {report['to_run']} to run "
        f"in {report['chunks']} chunks"
    )
    big = report["largest"]
    if big is not None:
        plan = TrainPlan(**big["plan"])
        lines.append(f"largest cell: {big['cell']} ({size_text(big['bytes'])} per run)")
        lines.append(f"  {train_plan_text(plan)}")
    return "\n".join(lines)
