"""The learner's MDP for one row: a world, a fragment formula, a problem, delta, a state option.

Nothing here enumerates the learner's states. The kernels (stlc.learn.qtable_kernel) move through
integer window codes and look phi's value up in the table of the world's reachable windows of
h = hrz(phi) nodes (stlc.mdp.windows); a learner state gets a row when it is first seen.

- `tau`: the paper's tau-MDP, the last tau = h + delta nodes and no time index. Entering a state
  pays the step reward of Problem 1A or 2A on it: a function of the smallest of phi's values on
  its delta + 1 sub-windows, either the authors' constants or the normalised paper definitions.
- `tau+time`: the step k with the same window; the last layer is terminal.
- `product`: (k, the class of the last max(h - 1, 1) nodes, M_0..M_delta), the classes those of
  the minimal machine of phi's windows (stlc.mdp.quotient), with the exact objective of Problem 1
  (for 1A rows) or 2 (for 2A rows) as a sparse terminal reward, plus potential-based shaping
  gamma Phi(s') - Phi(s) (Ng, Harada & Russell 1999) with Phi the mean over d of M_d clipped to
  the range of phi's values and Phi = 0 in the last layer: along any episode the shaping terms
  telescope to -Phi(s0), a constant, so optimal policies are unchanged.
"""

from __future__ import annotations

import hashlib
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array, IntArray
from stlc.compiler.exact import ExactObjective, compile_exact
from stlc.compiler.reward import Reward, compile_reward
from stlc.errors import ConfigError, StlcWarning
from stlc.limits import check_steps
from stlc.mdp import layout as K
from stlc.mdp.bounds import stops_at_bound
from stlc.mdp.learner import LearnerConfig
from stlc.mdp.machine import FormulaMachine, MachineTooLarge, formula_machine
from stlc.mdp.quotient import WindowQuotient, best_case
from stlc.mdp.rewards import authors_reward
from stlc.mdp.staged import optimum_machine, staged_machine
from stlc.mdp.windows import MAX_BITS, PhiWindows, code_bits, node_bits, phi_windows
from stlc.spec import Fragment, FragmentView, SpecFormula
from stlc.worlds.world import World

EXACT_OF = {"1A": "1", "2A": "2"}
_KINDS = {"tau": K.TAU, "tau+time": K.TAU_TIME, "product": K.PRODUCT}


@dataclass(frozen=True, eq=False)
class LearningMDP(FragmentView):
    """What the kernels need to simulate, learn and evaluate one row."""

    fragment: Fragment
    delta: int
    state: str
    problem: str
    rewards: str  # "authors" | "normalized" (tau states) | "exact" (product)
    world: World
    formula: SpecFormula
    objective: ExactObjective
    reward_fn: Reward | None  # the compiled normalised step reward (tau states)
    windows: PhiWindows
    window: int  # nodes in a learner state's window
    reward_by_mid: Array  # (V + 2,) step reward of a tau state by its smallest sub-window value
    terminal_by_mid: Array  # (V + 2,) the product learner's terminal reward by min_d M_d
    objective_by_mid: Array  # (V + 2,) the exact objective by min_d M_d
    settle: int  # min_d M_d at or beyond which (up for F, down for G) the objective is fixed
    potential: Array  # (V + 2,) the shaping potential of one M_d
    active: NDArray[np.bool_]  # (T + 1, delta + 1): the window ending at e counts for delay d
    lookup: tuple[IntArray, IntArray]  # phi's id by window code: (codes, ids), or dense ((), ids)
    quotient: WindowQuotient | None  # the classes of windows the product state moves through
    best: IntArray  # (T + 1, C) the best case of phi's counted windows ahead (product), or ()

    def steps(self, config: LearnerConfig) -> int:
        """Actions per training episode and evaluation rollout."""
        if config.episode_length == "horizon":
            steps = self.last
        elif self.state != "tau":
            raise ConfigError(
                f"episode_length 'T+h' runs past the horizon, which the time-indexed state "
                f"'{self.state}' ends at; use episode_length = 'horizon'"
            )
        else:
            steps = self.H + self.hrz_inner
        check_steps(f"'{self.formula.name}'", steps)
        return steps

    def tables(self, config: LearnerConfig) -> K.Tables:
        """The one record the kernels read (stlc.mdp.layout.Tables), its scalars from `config`
        (the default config where only the tables matter, as in the dynamic program)."""
        if config.counterfactual and self.state != "product":
            raise ConfigError(
                f"counterfactual updates replay a step for the product state's other machine "
                f"states; state {self.state!r} has none",
                hint="use state 'product' (the protocol 'cfer'), or counterfactual = false",
            )
        ip = np.zeros(K.N_IP, dtype=np.int64)
        ip[K.KIND] = _KINDS[self.state]
        ip[K.BITS] = node_bits(self.world.n_nodes)
        ip[K.WINDOW] = self.window
        ip[K.HRZ] = self.objective.hrz_inner
        ip[K.DELTA] = self.delta
        ip[K.LAST] = self.last
        ip[K.RADIX] = self.windows.values.shape[0] + 2
        ip[K.START] = self.world.start
        ip[K.MAXIMUM] = 1 if self.objective.outer == "F" else 0
        ip[K.STEPS] = self.steps(config)
        ip[K.EXPLORE_UNTRIED] = config.explore == "untried-first"
        ip[K.TIES_RANDOM] = config.ties == "random"
        ip[K.BOOTSTRAP_LAST] = config.bootstrap_last
        ip[K.DECAY_BEFORE] = config.decay_before
        ip[K.BACKWARD] = config.backward
        ip[K.OPTIMISTIC] = config.optimistic
        ip[K.COUNTERFACTUAL] = config.counterfactual
        ip[K.SETTLE] = self.settle
        bits = int(ip[K.BITS])
        if self.quotient is not None:
            ip[K.SHIFT_K], ip[K.START_STATE] = self.quotient.code_bits, self.quotient.start
            ip[K.START_MID] = self.quotient.start_mid
        else:
            ip[K.SHIFT_K] = bits * self.window
            ip[K.START_STATE] = _repeat(self.world.start, self.window, bits)
            start_h = _repeat(self.world.start, self.hrz_inner, bits)
            ip[K.START_MID] = 1 + int(
                self.windows.ids[np.searchsorted(self.windows.codes, start_h)]
            )
        alpha_decay, eps_decay = config.decays()
        fp = np.zeros(K.N_FP)
        fp[K.GAMMA] = config.gamma
        fp[K.ALPHA_DECAY], fp[K.ALPHA_MIN] = alpha_decay, config.alpha_min
        fp[K.EPS_DECAY], fp[K.EPS_MIN] = eps_decay, config.epsilon_min
        fp[K.ALPHA_POWER] = config.alpha_visits_power or 0.0
        fp[K.UPPER] = self.upper()
        trans, tmids, position, ahead = self._moves()
        return K.Tables(
            ip=ip,
            fp=fp,
            succ=self.world.successors,
            cum=self.world.cumulative,
            prob=self.world.probabilities,
            hcodes=self.lookup[0],
            hid=self.lookup[1],
            trans=trans,
            tmids=tmids,
            position=position,
            ahead=ahead,
            active=self.active,
            reward_by_mid=self.reward_by_mid,
            terminal_by_mid=self.terminal_by_mid,
            objective_by_mid=self.objective_by_mid,
            potential=self.potential,
        )

    def upper(self) -> float:
        """An upper bound of the reward: of the terminal reward (product), else of a step
        reward, and never below 0 (so that discounting keeps it a bound)."""
        rewards = self.terminal_by_mid if self.state == "product" else self.reward_by_mid
        return max(float(np.max(rewards[np.isfinite(rewards)], initial=0.0)), 0.0)

    def _moves(self) -> tuple[IntArray, IntArray, IntArray, IntArray]:
        """The window quotient's (trans, mids, position) and the best-case table, empty for
        the window states."""
        if self.quotient is None:
            empty = np.zeros((0, 0), dtype=np.int64)
            return empty, empty, empty, empty
        return self.quotient.trans, self.quotient.mids, self.quotient.position, self.best

    def fingerprint(self) -> str:
        """Identifies the MDP for checkpoints: the world, phi's windows, rewards and state."""
        digest = hashlib.sha256(self.state.encode())
        for arr in (
            self.world.successors,
            self.world.probabilities,
            self.windows.codes,
            self.windows.ids,
            self.windows.values,
            self.reward_by_mid,
            self.terminal_by_mid,
            self.potential,
            self.active,
            *self._moves(),
        ):
            digest.update(np.ascontiguousarray(arr).tobytes())
        return f"{self.state}:{self.window}:{digest.hexdigest()[:16]}"


def _learning_machine(world: World, objective: ExactObjective, boolean: bool) -> FormulaMachine:
    """phi's time-free machine within its budget (stlc.mdp.machine.MAX_PAIRS); past it, under
    Problem 2, the machine layered by sample within its own (stlc.mdp.staged.triple_limit): its
    product state (k, class, M) carries the sample, so the learner, its exact evaluation and the
    optimum read the same objective through it."""
    try:
        return formula_machine(world, objective.inner, boolean)
    except MachineTooLarge as free:
        if boolean:
            raise
        refused = free.message  # only the message: the error's frames hold the machine's build
    try:
        return staged_machine(world, objective, boolean)  # within triple_limit
    except MachineTooLarge as layered:
        raise MachineTooLarge(
            f"{refused}; {layered.message}",
            hint=f"Problem 1 (Boolean values) keeps the machine small; for Problem 2 "
            f"{layered.hint}",  # the layered one's: it names the memory where that binds
        ) from None


def build_mdp(
    world: World,
    f: SpecFormula,
    problem: str,
    delta: int,
    state: str,
    beta: float = 50.0,
    rewards: str = "normalized",
    staged: bool = False,
    prebuilt: FormulaMachine | None = None,
    prior: bool = True,
) -> LearningMDP:
    """The learner's MDP for one row (world, formula, problem, delta) and state option;
    `staged`: the optimum's choice of phi's machine (stlc.mdp.staged.optimum_machine), else
    the time-free one, layered by sample past its budget under Problem 2; `prebuilt`: phi's
    machine for this world and problem, already built (it does not depend on delta); `prior`:
    whether to build the learners' best-case prior (the dynamic program does not read it)."""
    if state not in _KINDS:  # "flag" is prepared by stlc.experiments.flag_run
        raise ConfigError(f"state must be one of {', '.join(_KINDS)}, got {state!r}")
    if problem not in EXACT_OF:
        raise ConfigError(f"problem must be 1A or 2A, got {problem!r}")
    missing = [s for s in f.signals if s not in world.signals]
    if missing:
        raise ConfigError(
            f"the world labels {list(world.signals)} but the formula reads {missing}",
            hint="label every node with the signals the spec uses",
        )
    if state != "product":
        f.require_fragment()  # the tau states' step rewards need F[0,H) phi / G[0,H) phi
    objective = compile_exact(f, EXACT_OF[problem], delta)
    h = objective.hrz_inner
    window = h + delta if state != "product" else max(h - 1, 1)
    quotient = None
    if state == "product":  # phi's minimal window machine, built from phi: no window enumerated
        boolean = problem == "1A"
        if prebuilt is not None:
            machine = prebuilt
        elif staged:
            machine = optimum_machine(world, objective, boolean)
        else:
            machine = _learning_machine(world, objective, boolean)
        quotient = machine.quotient
        empty = np.zeros(0, dtype=np.int64)
        windows = PhiWindows(length=h, codes=empty, ids=empty, values=machine.values)
    else:
        windows = phi_windows(world, objective.inner, objective.signals, h, problem == "1A")
    _check_codes(world.n_nodes, window, objective.last, state, quotient)
    values = windows.values
    if values.shape[0] == 1:
        what = "holds" if values[0] > 0 else "fails"
        kind = "verdict" if problem == "1A" else "value"
        warnings.warn(
            f"'{f.name}': phi {what} on every window this world can produce (one {kind}, "
            f"{values[0]:g}): every policy has the same value, so there is nothing to learn",
            StlcWarning,
            stacklevel=2,
        )
    if not _product_fits(values.shape[0] + 2, delta + 1):
        raise ConfigError(
            f"phi takes {values.shape[0]} distinct values on this world: the product state's "
            f"M_0..M_{delta} do not fit an int64 code",
            hint="use a smaller delta",
        )
    finite = values[np.isfinite(values)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 0.0)
    padded = np.concatenate([[-np.inf], values, [np.inf]])
    reward_fn, step = None, np.zeros(values.shape[0])
    if state == "product":
        rewards = "exact"
    elif rewards == "authors":
        step = authors_reward(values, problem, objective.outer, beta)
        if not np.all(np.isfinite(step)):
            raise ConfigError(
                f"the authors' reward constants overflow for this spec with beta = {beta:g} "
                f"(phi's values reach {hi:g})",
                hint="use protocol 'normalized' or a smaller beta",
            )
    elif rewards == "normalized":
        reward_fn, step = _normalized(f, problem, delta, beta, values, (lo, hi))
    else:
        raise ConfigError(f"rewards must be 'authors' or 'normalized', got {rewards!r}")
    exact = padded if problem == "2A" else (padded > 0).astype(np.float64)
    return LearningMDP(
        fragment=f.exact_fragment(),
        delta=delta,
        state=state,
        problem=problem,
        rewards=rewards,
        world=world,
        formula=f,
        objective=objective,
        reward_fn=reward_fn,
        windows=windows,
        window=window,
        reward_by_mid=np.concatenate([[0.0], step, [0.0]]),
        terminal_by_mid=np.clip(exact, lo, hi) if problem == "2A" else exact,
        objective_by_mid=exact,
        settle=_settle(exact, objective.outer)
        if problem == "1A" or stops_at_bound(world, objective.inner, values, objective.outer)
        else (values.shape[0] + 1 if objective.outer == "F" else 0),  # never: see stlc.mdp.bounds
        potential=np.clip(padded, lo, hi),
        active=objective.counts(),
        lookup=_lookup(windows),
        quotient=quotient,
        best=_best(quotient, objective) if prior else np.zeros((0, 0), dtype=np.int64),
    )


#: Window codes below this many are looked up in a dense table instead of by binary search.
DENSE_LOOKUP = 1 << 22


def _lookup(windows: PhiWindows) -> tuple[IntArray, IntArray]:
    if windows.count == 0:  # the product state reads the window machine instead
        return windows.codes, windows.ids
    space = int(windows.codes[-1]) + 1
    if space > DENSE_LOOKUP:
        return windows.codes, windows.ids
    dense = np.full(space, -1, dtype=np.int64)
    dense[windows.codes] = windows.ids
    return np.zeros(0, dtype=np.int64), dense


def _normalized(
    f: SpecFormula,
    problem: str,
    delta: int,
    beta: float,
    values: Array,
    bounds: tuple[float, float],
) -> tuple[Reward, Array]:
    """The compiled reward, normalised by the range of phi over the world's windows."""
    if problem == "1A":
        reward = compile_reward(f, problem, delta, beta=beta)
        return reward, reward.reward_of((values > 0).astype(np.float64))
    reward = compile_reward(f, problem, delta, beta=beta, rho_bounds=bounds)
    return reward, reward.reward_of(values)


def _settle(objective_by_mid: Array, outer: str) -> int:
    """The mid from which the objective stays constant in the direction M moves: M_d only grow
    under F (max) and only shrink under G (min), and the objective depends on min_d M_d."""
    real = objective_by_mid[1:-1]
    size = real.shape[0]
    if outer == "F":
        m = size
        while m > 1 and real[m - 2] == real[size - 1]:
            m -= 1
        return m
    m = 1
    while m < size and real[m] == real[0]:
        m += 1
    return m


def _product_fits(base: int, digits: int) -> bool:
    """Whether `digits` digits in base `base` >= 2 (the product state's M_0..M_delta) fit below
    2**MAX_BITS: exact integers, and no power is computed when the answer is plainly no."""
    return digits < MAX_BITS and base**digits < 2**MAX_BITS


def _check_codes(
    n_nodes: int, window: int, last: int, state: str, quotient: WindowQuotient | None
) -> None:
    if quotient is not None:
        bits = quotient.code_bits
    else:
        bits = code_bits(n_nodes, window, "learner windows")
    if state != "tau" and bits + last.bit_length() > MAX_BITS:
        raise ConfigError(
            f"the time-indexed states of {window} nodes over {n_nodes} world nodes and "
            f"{last + 1} steps do not fit an int64 code",
            hint="use a smaller world or a shorter horizon",
        )


def _best(quotient: WindowQuotient | None, objective: ExactObjective) -> IntArray:
    if quotient is None:
        return np.zeros((0, 0), dtype=np.int64)
    counted: NDArray[np.bool_] = np.asarray(objective.counts().any(axis=1))
    return best_case(quotient, counted, objective.outer == "F")


def _repeat(node: int, length: int, bits: int) -> int:
    """The code of a window of `length` copies of `node`."""
    code = 0
    for _ in range(length):
        code = (code << bits) | node
    return code


__all__ = ["EXACT_OF", "LearningMDP", "build_mdp"]
