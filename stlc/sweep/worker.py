"""The work of a sweep: a chunk of one cell's seeds, run through the library as `stlc train`
runs one config, each run turned into one row of the store.

A row holds the cell's key, label, axis values and config document, the seed, the metrics and
exact value of `stlc train`, the three exact optima and the exact value over its problem's
optimum, the learning curve's summary, the stlc version, and under "timing" everything that may
differ between two runs of the same cell and seed. A run that fails is a row with "error" and
the rest of the chunk goes on.
"""

from __future__ import annotations

import hashlib
import json
import os
import resource
import socket
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from stlc._version import __version__
from stlc.errors import StlcError
from stlc.experiments.config import ExperimentConfig, build_world, load_formula
from stlc.experiments.flag_run import FlagExperiment, run_flag, versus_optimum
from stlc.experiments.run import Experiment, learning_curve, prepare_any, run_experiment
from stlc.gym import ppo
from stlc.learn.flag_optimum import FlagValues, flag_optimum
from stlc.learn.optimum import Optimum, optimum
from stlc.sweep.materialize import materialized
from stlc.sweep.sweepfile import Cell

#: The rolling mean of training satisfaction over this many episodes makes the learning curve.
WINDOW = 100
#: Points of the learning curve kept in a row (for the plots).
CURVE_POINTS = 50
#: "episodes_to_095": the first episode whose rolling satisfaction reaches this share of the
#: optimum's Pr[sat].
SHARE = 0.95


@dataclass(frozen=True)
class Chunk:
    """Runs of one cell, as (index, seed) pairs: one task for a backend."""

    cell: Cell
    runs: tuple[tuple[int, int], ...]


_OPTIMA: dict[str, Optimum] = {}  # per worker process: a cell's optimum is computed once
_FLAG_OPTIMA: dict[str, FlagValues] = {}


def run_chunk(chunk: Chunk) -> list[dict[str, Any]]:
    """The rows of a chunk, in its order; a run that fails gives a row with its error."""
    rows: list[dict[str, Any]] = []
    if ppo.is_gym(chunk.cell.document):  # a deep-RL run (stlc.gym.ppo)
        return [_ppo_row(chunk.cell, index, seed) for index, seed in chunk.runs]
    try:
        with materialized(chunk.cell) as config:
            experiment = prepare_any(config)
            if isinstance(experiment, FlagExperiment):
                flag_best = _flag_optimum(chunk.cell, experiment)
                for index, seed in chunk.runs:
                    rows.append(_flag_run(chunk.cell, experiment, flag_best, index, seed))
                return rows
            best = _optimum(chunk.cell, config)
            for index, seed in chunk.runs:
                rows.append(_run(chunk.cell, experiment, best, index, seed))
    except (StlcError, MemoryError, ValueError, OSError) as exc:  # the cell cannot be built
        done = len(rows)
        rows += [failed_row(chunk.cell, i, s, exc, 0.0) for i, s in chunk.runs[done:]]
    return rows


def _optimum(cell: Cell, config: ExperimentConfig) -> Optimum:
    doc = cell.document
    key = json.dumps([doc.get("world"), doc.get("task"), cell.spec_text], sort_keys=True)
    if key not in _OPTIMA:
        _OPTIMA[key] = optimum(build_world(config), load_formula(config), config.delta)
    return _OPTIMA[key]


def _flag_optimum(cell: Cell, experiment: FlagExperiment) -> FlagValues:
    """The flag state's exact optima (the flag DP; equal to `optimum`'s to 1e-9)."""
    doc = cell.document
    key = json.dumps([doc.get("world"), doc.get("task"), cell.spec_text], sort_keys=True)
    if key not in _FLAG_OPTIMA:
        _FLAG_OPTIMA[key] = flag_optimum(experiment.machine, experiment.world)
    return _FLAG_OPTIMA[key]


def _flag_run(
    cell: Cell, experiment: FlagExperiment, best: FlagValues, index: int, seed: int
) -> dict[str, Any]:
    """A row of a flag-state run: `stlc train`'s fields, the optima, and the exact curve (the
    episodes to 0.95 count the exact value of Problem 1, checked every `check_every`)."""
    start = time.perf_counter()
    try:
        result = run_flag(experiment, seed)
    except Exception as exc:  # any failure of one run is recorded; the rest go on
        return failed_row(cell, index, seed, exc, time.perf_counter() - start)
    metrics = result.row()
    metrics.pop("seed")
    return {
        **_head(cell, index, seed),
        **metrics,
        **versus_optimum(result, best, SHARE),
        "timing": _timing(time.perf_counter() - start),
    }


def _run(
    cell: Cell, experiment: Experiment, best: Optimum, index: int, seed: int
) -> dict[str, Any]:
    start = time.perf_counter()
    try:
        product = experiment.state == "product"
        result = run_experiment(experiment, seed, progress=False, exact_curve=product)
        curve = learning_curve(result.training, window=WINDOW)
        small = learning_curve(result.training, window=WINDOW, points=CURVE_POINTS)
    except Exception as exc:  # any failure of one run is recorded; the rest go on
        return failed_row(cell, index, seed, exc, time.perf_counter() - start)
    metrics = result.row()
    metrics.pop("seed")
    problem = experiment.config.problem
    target = best.pr_robust if problem == "1A" else best.rho_delta
    exact = metrics.get("exact_value")
    return {
        **_head(cell, index, seed),
        **metrics,
        "optimum_pr_robust": best.pr_robust,
        "optimum_rho_delta": best.rho_delta,
        "optimum_pr_sat": best.pr_sat,
        "value_over_optimum": (
            exact / target if exact is not None and target is not None and target > 0 else None
        ),
        "episodes_to_095": episodes_to(curve, SHARE * best.pr_sat),
        **exact_checks(result.exact_curve, target if problem == "1A" else None),
        "curve": {
            "episode": [int(e) + 1 for e in small["episode"]],
            "rolling_satisfied": small["rolling_satisfied"].tolist(),
        },
        "timing": _timing(time.perf_counter() - start),
    }


def exact_checks(
    checks: tuple[tuple[int, float | None], ...], target: float | None
) -> dict[str, Any]:
    """A product-state run's exact curve (the greedy policy's exact value at each check) and
    "exact_episodes_to_095", its first check at SHARE of `target` (max Pr[theta- >= delta];
    None for Problem 2, an optimum of 0, or none reached); nothing for the other states."""
    if not checks:
        return {}
    hits = [e for e, v in checks if target and v is not None and v >= SHARE * target]
    return {
        "exact_episodes_to_095": hits[0] if hits else None,
        "exact_curve": {"episode": [e for e, _ in checks], "exact_value": [v for _, v in checks]},
    }


def _ppo_row(cell: Cell, index: int, seed: int) -> dict[str, Any]:
    start = time.perf_counter()
    try:
        metrics = ppo.run_metrics(cell.document, cell.spec_text, seed)
    except Exception as exc:  # any failure of one run is recorded; the rest go on
        return failed_row(cell, index, seed, exc, time.perf_counter() - start)
    none = dict.fromkeys(("optimum_pr_robust", "optimum_rho_delta", "optimum_pr_sat"))
    timing = _timing(time.perf_counter() - start)
    return {**_head(cell, index, seed), **metrics, **none, "timing": timing}


def episodes_to(curve: dict[str, Any], level: float) -> int | None:
    """The first episode (counted from 1) after at least WINDOW episodes whose rolling
    satisfaction reaches `level`; None if none does."""
    episodes = np.asarray(curve["episode"]) + 1
    reached = (np.asarray(curve["rolling_satisfied"]) >= level) & (episodes >= WINDOW)
    hits = np.flatnonzero(reached)
    return int(episodes[hits[0]]) if len(hits) else None


def _head(cell: Cell, index: int, seed: int) -> dict[str, Any]:
    return {
        "cell": cell.key,
        "config": cell.label,
        "values": dict(cell.values),
        "seed_index": index,
        "seed": seed,
        "document": cell.document,
        "spec_sha256": spec_digest(cell),
        "stlc_version": __version__,
    }


def spec_digest(cell: Cell) -> str:
    """SHA-256 of the cell's spec text (after its spec axes are filled in)."""
    return hashlib.sha256(cell.spec_text.encode("utf-8")).hexdigest()


def failed_row(
    cell: Cell, index: int, seed: int, exc: BaseException, wall: float
) -> dict[str, Any]:
    message = exc.message if isinstance(exc, StlcError) else f"{type(exc).__name__}: {exc}"
    return {**_head(cell, index, seed), "error": message, "timing": _timing(wall)}


def _timing(wall: float) -> dict[str, Any]:
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # KiB on Linux
    return {
        "wall_seconds": round(wall, 6),
        "worker_peak_rss_bytes": peak,
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "finished_at": time.time(),
    }
