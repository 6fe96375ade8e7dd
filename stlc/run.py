"""One run of an experiment: train with a seed, evaluate the greedy policy, value it exactly."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlc.evaluate import Evaluation, evaluate
from stlc.experiment import ExperimentConfig, Setup, setup
from stlc.learn.qlearning import PRESETS, QLearningConfig, TrainResult, train
from stlc.semantics.api import satisfied_batch


@dataclass
class RunResult:
    config: ExperimentConfig
    state: str
    seed: int
    learning: QLearningConfig
    train: TrainResult
    evaluation: Evaluation

    def row(self) -> dict[str, Any]:
        return {
            "task": self.config.label,
            "problem": self.config.problem,
            "delta": self.config.delta,
            "state": self.state,
            "seed": self.seed,
            **self.evaluation.to_json(),
        }


def learning_for(config: ExperimentConfig, state: str, preset: str | None) -> QLearningConfig:
    """The config's own schedule for its state option; otherwise the named preset, or `long`
    for the time-indexed state options and `paper` for tau."""
    if preset is not None:
        return PRESETS[preset]
    if state == config.state:
        return config.learning
    return PRESETS["long" if state != "tau" else "paper"]


def run(
    config: ExperimentConfig,
    seed: int | None = None,
    state: str | None = None,
    preset: str | None = None,
    episodes: int | None = None,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    progress: bool | None = None,
    prepared: Setup | None = None,
) -> RunResult:
    s = prepared or setup(config, state)
    chosen = state or config.state
    learning = learning_for(config, chosen, preset)
    if episodes is not None:
        learning = replace(learning, episodes=episodes)
    seed = config.seed if seed is None else seed
    result = train(
        s.mdp, learning, seed=seed, checkpoint=checkpoint, resume=resume, progress=progress
    )
    ev = evaluate(
        s.mdp,
        s.world,
        s.formula,
        config.delta,
        result.policy,
        result.q_entries,
        n=config.rollouts,
        seed=config.eval_seed + seed,
    )
    return RunResult(
        config=config, state=chosen, seed=seed, learning=learning, train=result, evaluation=ev
    )


def learning_curve(
    s: Setup, result: TrainResult, window: int = 100
) -> dict[str, NDArray[np.float64]]:
    """Episodic return and satisfaction of the training episodes, with rolling means."""
    sat = satisfied_batch(s.formula, s.world.trace(result.paths)).astype(np.float64)
    kernel = np.ones(window) / window

    def rolling(x: NDArray[np.float64]) -> NDArray[np.float64]:
        counts = np.minimum(np.arange(1, len(x) + 1), window)
        out: NDArray[np.float64] = np.convolve(x, kernel, mode="full")[: len(x)] * window / counts
        return out

    return {
        "episode": np.arange(len(sat), dtype=np.float64),
        "return": result.returns,
        "satisfied": sat,
        "rolling_return": rolling(result.returns),
        "rolling_satisfied": rolling(sat),
    }


def write_curve(path: Path, curve: dict[str, NDArray[np.float64]]) -> None:
    """The learning curve as CSV (episode, return, satisfied, rolling means), atomically."""
    from stlc.fileio import write_atomic

    keys = list(curve)
    rows = [",".join(keys)]
    for i in range(len(curve["episode"])):
        rows.append(",".join(f"{curve[k][i]:.10g}" for k in keys))
    write_atomic(path, "\n".join(rows) + "\n")
