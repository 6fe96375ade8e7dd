"""Evaluation of a learned Q table: sampled rollouts with the paper's metrics, and exact values.

Rollouts follow the evaluation policy (greedy, ties as the protocol breaks them; an unseen state
has an all-zero row) through the same compiled simulator the learner used, from a seeded
generator; the trajectories' first hrz(Phi) states are scored in one batched call per metric:

    pr_sat       Pr[s |= Phi] (Boolean semantics)
    pr_robust    Pr[theta-(Phi, s) >= delta], theta- by Definition 2 (never via Proposition 1)
    mean_rho     mean spatial robustness
    mean_theta   mean theta-, capped at T + hrz(phi) (the cap of the paper's Table I)
    mean_theta_first_change   the Table I variant (first change, zero padding), same cap
    mean_rho_delta            mean worst rho under delays 0..delta

`exact_value` is the policy's exact value of its problem's objective under the known model
(Pr[theta- >= delta] for 1A rows, E[rho_delta] for 2A rows), random ties included.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlc.spec import SpecFormula
from stlc.learn import kernels as K
from stlc.learn.config import QLearningConfig
from stlc.learn.mdp import LearningMDP
from stlc.learn.qlearning import QTable
from stlc.semantics.api import (
    delayed_robustness_batch,
    robustness_batch,
    satisfied_batch,
    temporal_robustness_batch,
)
from stlc.worlds.world import World

IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class Metrics:
    rollouts: int
    pr_sat: float
    pr_robust: float
    mean_rho: float
    mean_theta: float
    mean_theta_first_change: float
    mean_rho_delta: float
    theta_cap: int

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class Evaluation:
    metrics: Metrics
    exact_value: float
    q_entries: int
    paths: IntArray  # (rollouts, steps + 1) world nodes

    def to_json(self) -> dict[str, Any]:
        return {
            **self.metrics.to_json(),
            "exact_value": self.exact_value,
            "q_entries": self.q_entries,
        }


def rollouts(
    mdp: LearningMDP, table: QTable, config: QLearningConfig, n: int, seed: int | list[int]
) -> IntArray:
    """n trajectories of the evaluation policy as world nodes, shape (n, steps + 1)."""
    ip, _ = mdp.parameters(config)
    paths = np.zeros((n, mdp.steps(config) + 1), dtype=np.int64)
    succ, cum, hcodes, hid, act = mdp.model()[:5]
    policy = (table.slots, table.keys, table.q)
    K.rollouts(ip, succ, cum, hcodes, hid, act, *policy, paths, np.random.default_rng(seed))
    return paths


def exact_value(mdp: LearningMDP, table: QTable, config: QLearningConfig) -> float:
    """The evaluation policy's exact value of the row's objective (no sampling)."""
    ip, _ = mdp.parameters(config)
    succ, _, hcodes, hid, act = mdp.model()[:5]
    model = (succ, mdp.world.probabilities, hcodes, hid, act, mdp.objective_by_mid, mdp.settle)
    return float(K.exact_value(ip, *model, table.slots, table.keys, table.q))


def trajectory_metrics(world: World, f: SpecFormula, delta: int, paths: IntArray) -> Metrics:
    """The paper's metrics of trajectories given as world nodes, shape (n, hrz(Phi))."""
    trace = world.trace(paths)
    assert f.hrz_inner is not None
    cap = f.hrz - 1 + f.hrz_inner
    theta = temporal_robustness_batch(f, trace)
    theta_capped = np.sign(theta) * np.minimum(np.abs(theta), cap)
    first = temporal_robustness_batch(f, trace, variant="first_change", max_shift=cap)
    return Metrics(
        rollouts=int(paths.shape[0]),
        pr_sat=float(np.mean(satisfied_batch(f, trace))),
        pr_robust=float(np.mean(theta >= delta)),
        mean_rho=float(np.mean(robustness_batch(f, trace))),
        mean_theta=float(np.mean(theta_capped)),
        mean_theta_first_change=float(np.mean(first)),
        mean_rho_delta=float(np.mean(delayed_robustness_batch(f, trace, delta))),
        theta_cap=cap,
    )


def evaluate(
    mdp: LearningMDP,
    table: QTable,
    config: QLearningConfig,
    n: int = 1000,
    seed: int | list[int] = 0,
) -> Evaluation:
    """Rollout metrics (over the first hrz(Phi) states) and the exact value of a Q table."""
    paths = rollouts(mdp, table, config, n, seed)
    metrics = trajectory_metrics(mdp.world, mdp.formula, mdp.delta, paths[:, : mdp.horizon + 1])
    return Evaluation(
        metrics=metrics,
        exact_value=exact_value(mdp, table, config),
        q_entries=table.n,
        paths=paths,
    )
