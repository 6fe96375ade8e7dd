"""Evaluation of a learned Q table: sampled rollouts with the paper's metrics, and exact values.

Rollouts follow the evaluation policy (greedy, ties as the protocol breaks them; an unseen state
has an all-zero row; after optimistic training, greedy among the actions tried at a state)
through the same compiled simulator the learner used, from a seeded generator; the
trajectories' first hrz(Phi) states are scored in one batched call per metric:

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

from stlc._arrays import IntArray
from stlc.errors import StlcError, require_int
from stlc.learn import evaluate_kernel as K
from stlc.learn.config import QLearningConfig
from stlc.learn.qlearning import QTable
from stlc.limits import check_rollouts, memory_limit
from stlc.mdp.tables import LearningMDP
from stlc.semantics.api import (
    delayed_robustness_batch,
    robustness_batch,
    satisfied_batch,
    temporal_robustness_batch,
)
from stlc.spec import SpecFormula
from stlc.syntax.structure import size_and_depth
from stlc.worlds.world import World


@dataclass(frozen=True)
class Metrics:
    """The paper's metrics over sampled trajectories (each over their first hrz(Phi) states)."""

    rollouts: int
    pr_sat: float
    """Pr[s |= Phi], the Boolean semantics."""
    pr_robust: float
    """Pr[theta-(Phi, s) >= delta], theta- by Definition 2."""
    mean_rho: float
    mean_theta: float
    """Mean theta- (Definition 2), capped at theta_cap."""
    mean_theta_first_change: float
    """Mean theta of Table I's variant (first change, zero padding), capped at theta_cap."""
    mean_rho_delta: float
    theta_cap: int
    """T + hrz(phi), the cap of the paper's Table I."""

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class Evaluation:
    metrics: Metrics
    exact_value: float | None
    """None when the policy's distribution is too large to propagate (see EXACT_SHARE)."""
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
    steps = mdp.steps(config)
    n = require_int(n, "the number of rollouts", 1, StlcError)
    nodes = size_and_depth(mdp.formula.expanded)[0]
    check_rollouts(n, steps, len(mdp.world.signals), nodes)  # the paths and the metrics' work
    paths = np.zeros((n, steps + 1), dtype=np.int64)
    K.rollouts(mdp.tables(config), *_policy(table), paths, np.random.default_rng(seed))
    return paths


def _policy(table: QTable) -> tuple[Any, ...]:
    """The learned table as the evaluation kernels read it: slots, keys, Q and visits."""
    return table.slots, table.keys, table.q, table.visits


#: The share of STLC_MAX_MEMORY the exact value of a policy may use; beyond it the value is
#: not computed (the sampled metrics stand): a policy that acts at random in unseen states
#: spreads over far more (window, M) states than the learner ever saw.
EXACT_SHARE = 16


def exact_value(mdp: LearningMDP, table: QTable, config: QLearningConfig) -> float | None:
    """The evaluation policy's exact value of the row's objective (no sampling), or None when
    its distribution would outgrow 1/EXACT_SHARE of the memory limit."""
    tables = mdp.tables(config)
    value, fits = K.exact_value(tables, *_policy(table), exact_states_limit(mdp))
    return float(value) if fits else None


def exact_states_limit(mdp: LearningMDP) -> int:
    """The most (window, M) states per layer `exact_value` keeps."""
    # a candidate's slots (up to 4), key (2), M and weight in the next layer, and the current
    # layer's code, M and weight, twice while it is copied
    per_state = 8 * (6 + 3 * (mdp.active.shape[1] + 2))
    return memory_limit() // EXACT_SHARE // per_state


def trajectory_metrics(world: World, f: SpecFormula, delta: int, paths: IntArray) -> Metrics:
    """The paper's metrics of trajectories given as world nodes, shape (n, hrz(Phi))."""
    trace = world.trace(paths)
    cap = f.hrz - 1 + f.exact_fragment().hrz_inner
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
    metrics = trajectory_metrics(mdp.world, mdp.formula, mdp.delta, paths[:, : mdp.last + 1])
    return Evaluation(
        metrics=metrics,
        exact_value=exact_value(mdp, table, config),
        q_entries=table.n,
        paths=paths,
    )
