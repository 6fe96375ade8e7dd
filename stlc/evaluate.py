"""Evaluation of a policy: sampled rollouts with the paper's four metrics, and exact values.

Rollouts follow the greedy policy through the learner's tables with a seeded generator; every
trajectory s_0..s_T (T + 1 = hrz(Phi) states) is scored in one batched call per metric:

    pr_sat       Pr[s |= Phi] (Boolean semantics)
    pr_robust    Pr[theta-(Phi, s) >= delta], theta- by Definition 2 (never via Proposition 1)
    mean_rho     mean spatial robustness
    mean_theta   mean theta-, capped at T + hrz(phi) (the cap of the paper's Table I)
    mean_theta_first_change   the Table I variant (first change, zero padding), same cap
    mean_rho_delta            mean worst rho under delays 0..delta

`exact_value` is the policy's exact value of its problem's objective under the known model.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlc.check import SpecFormula
from stlc.learn.mdp import LearningMDP, exact_value
from stlc.semantics.api import (
    delayed_robustness_batch,
    robustness_batch,
    satisfied_batch,
    temporal_robustness_batch,
)
from stlc.worlds.world import World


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
    paths: NDArray[np.int64]  # (rollouts, T + 1) world nodes

    def to_json(self) -> dict[str, Any]:
        return {
            **self.metrics.to_json(),
            "exact_value": self.exact_value,
            "q_entries": self.q_entries,
        }


def rollouts(mdp: LearningMDP, policy: NDArray[np.int64], n: int, seed: int) -> NDArray[np.int64]:
    """n trajectories of the policy, as world nodes (n, T + 1), all stepped at once."""
    rng = np.random.default_rng(seed)
    cum = np.cumsum(mdp.prob, axis=2)
    s = np.full(n, mdp.initial, dtype=np.int64)
    path = [mdp.node[s]]
    for _ in range(mdp.horizon):
        a = policy[s]
        c = cum[s, a]  # (n, K)
        j = np.sum(rng.random(n)[:, None] * c[:, -1:] >= c, axis=1)
        j = np.minimum(j, np.sum(mdp.next_state[s, a] >= 0, axis=1) - 1)
        s = mdp.next_state[s, a, j]
        path.append(mdp.node[s])
    return np.stack(path, axis=1)


def trajectory_metrics(
    world: World, f: SpecFormula, delta: int, paths: NDArray[np.int64]
) -> Metrics:
    """The paper's metrics of trajectories given as world nodes, shape (n, T + 1)."""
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
    world: World,
    f: SpecFormula,
    delta: int,
    policy: NDArray[np.int64],
    q_entries: int,
    n: int = 1000,
    seed: int = 0,
) -> Evaluation:
    paths = rollouts(mdp, policy, n, seed)
    metrics = trajectory_metrics(world, f, delta, paths)
    value = exact_value(mdp, world, policy)
    return Evaluation(
        metrics=metrics,
        exact_value=value if math.isfinite(value) else float("nan"),
        q_entries=q_entries,
        paths=paths,
    )
