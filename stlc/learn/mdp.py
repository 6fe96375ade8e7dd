"""Learner MDPs for the three state options, as integer tables.

- `tau`: the paper's tau-MDP, states = the last tau nodes (no time index), the step reward of
  Problem 1A/2A on entering a state, computed for every reachable window in one call.
- `tau+time`: the same windows with the step index k; states of the last layer are terminal.
- `product`: (k, last hrz(phi) nodes, M_0..M_delta) with the exact objective of Problem 1 (for
  1A) or 2 (for 2A) as a sparse terminal reward, plus potential-based shaping
  gamma * Phi(s') - Phi(s) (Ng, Harada & Russell 1999) with Phi(s) the mean over d of M_d
  clipped to the range of phi's values, and Phi = 0 in the last layer. Along any episode the
  shaping terms telescope to -Phi(s0), a constant, so optimal policies are unchanged while
  violations and progress are rewarded when they happen, not only at the horizon.

For 2A the reward normalisation uses the exact range of min_d rho over the reachable windows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stlc.check import SpecFormula
from stlc.compiler.product import ExactObjective, compile_exact
from stlc.compiler.reward import Reward, compile_reward
from stlc.errors import ConfigError
from stlc.learn.product import ProductTables, product_tables, window_values
from stlc.learn.tables import WindowTables, build_window_tables
from stlc.worlds.world import World

STATE_OPTIONS = ("tau", "tau+time", "product")
EXACT_OF = {"1A": "1", "2A": "2"}


@dataclass(frozen=True, eq=False)
class LearningMDP:
    """What a learner's simulator needs, plus what the evaluation needs to map states back."""

    state: str
    next_state: NDArray[np.int64]  # (S, A, K), -1 where none
    prob: NDArray[np.float64]  # (S, A, K)
    reward: NDArray[np.float64]  # (S,) reward on entering a state
    potential: NDArray[np.float64]  # (S,) shaping potential (0 for the tau options)
    terminal: NDArray[np.bool_]  # (S,) no bootstrapping from these
    node: NDArray[np.int64]  # (S,) the current world node of each state
    initial: int
    horizon: int  # T actions per episode
    base: WindowTables | ProductTables
    reward_fn: Reward | None  # the step reward (tau options)
    objective: ExactObjective  # the exact objective of the row's problem

    @property
    def n_states(self) -> int:
        return int(self.next_state.shape[0])

    @property
    def n_actions(self) -> int:
        return int(self.next_state.shape[1])

    def fingerprint(self) -> str:
        """Identifies the tables (for checkpoints): shapes and a digest of the content."""
        import hashlib

        h = hashlib.sha256()
        for arr in (self.next_state, self.prob, self.reward, self.potential, self.terminal):
            h.update(np.ascontiguousarray(arr).tobytes())
        return f"{self.state}:{self.n_states}x{self.n_actions}:{h.hexdigest()[:16]}"


def step_reward_for_world(
    world: World, f: SpecFormula, problem: str, delta: int, beta: float, windows: NDArray[np.int64]
) -> tuple[Reward, NDArray[np.float64]]:
    """Compile the step reward with bounds taken from the reachable windows; reward them all."""
    labels = world.labels[:, [world.signals.index(s) for s in f.signals]]
    batch = labels[windows]
    if problem == "1A":
        reward = compile_reward(f, problem, delta, beta=beta)
        return reward, reward.reward_batch(batch)
    # 2A: rho over every reachable window once; its exact range fixes the normalisation
    rho = compile_reward(f, problem, delta, beta=beta, normalize="none").rho_delayed_batch(batch)
    finite = rho[np.isfinite(rho)]
    bounds = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 0.0)
    reward = compile_reward(f, problem, delta, beta=beta, rho_bounds=bounds)
    return reward, reward.reward_of(rho)


def build_mdp(
    world: World, f: SpecFormula, problem: str, delta: int, state: str, beta: float = 50.0
) -> LearningMDP:
    """The learner's MDP for one row (world, formula, problem, delta) and state option."""
    if state not in STATE_OPTIONS:
        raise ConfigError(f"state must be one of {', '.join(STATE_OPTIONS)}, got {state!r}")
    if problem not in EXACT_OF:
        raise ConfigError(f"problem must be 1A or 2A, got {problem!r}")
    missing = [s for s in f.signals if s not in world.signals]
    if missing:
        raise ConfigError(
            f"the world labels {list(world.signals)} but the formula reads {missing}",
            hint="label every node with the signals the spec uses",
        )
    objective = compile_exact(f, EXACT_OF[problem], delta)
    horizon = objective.last
    if state == "product":
        base = build_window_tables(world, objective.hrz_inner, horizon, timed=True)
        tables = product_tables(base, world, objective)
        return LearningMDP(
            state=state,
            next_state=tables.next_state,
            prob=tables.prob,
            reward=tables.reward,
            potential=_potential(tables, window_values(base, world, objective)),
            terminal=tables.layer == horizon,
            node=base.newest[tables.base_state],
            initial=tables.initial,
            horizon=horizon,
            base=tables,
            reward_fn=None,
            objective=objective,
        )
    timed = state == "tau+time"
    tables_w = build_window_tables(world, f.tau(delta), horizon, timed=timed)
    reward_fn, rewards = step_reward_for_world(world, f, problem, delta, beta, tables_w.windows)
    terminal = tables_w.layer == horizon if timed else np.zeros(tables_w.n_states, dtype=bool)
    return LearningMDP(
        state=state,
        next_state=tables_w.next_state,
        prob=tables_w.prob,
        reward=rewards,
        potential=np.zeros(tables_w.n_states),
        terminal=terminal,
        node=tables_w.newest,
        initial=tables_w.initial,
        horizon=horizon,
        base=tables_w,
        reward_fn=reward_fn,
        objective=objective,
    )


def _potential(tables: ProductTables, values: NDArray[np.float64]) -> NDArray[np.float64]:
    finite = values[np.isfinite(values)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 0.0)
    phi: NDArray[np.float64] = np.mean(np.clip(tables.m, lo, hi), axis=1)
    phi[tables.layer == tables.horizon] = 0.0
    return phi


def exact_value(mdp: LearningMDP, world: World, policy: NDArray[np.int64]) -> float:
    """The exact value of the row's objective under a deterministic policy of this MDP."""
    from stlc.learn.product import chain_value, exact_policy_value

    if isinstance(mdp.base, ProductTables):
        return chain_value(mdp.base, policy)
    return exact_policy_value(mdp.base, world, mdp.objective, policy)


__all__ = ["STATE_OPTIONS", "LearningMDP", "build_mdp", "exact_value"]
