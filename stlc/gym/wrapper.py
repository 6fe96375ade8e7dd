"""`TemporalRobustReward`: the paper's temporally-robust rewards around any Gymnasium env.

For Phi = F[0,H) phi or G[0,H) phi, h = hrz(phi), tau = h + delta and T = hrz(Phi) - 1, the
wrapper reads one sample of the spec's signals per step (see `stlc.gym.labels`), keeps the
tau-window of the last samples (padded with s0 at reset, as the paper does) and pays

    problem="1A" / "2A"   the compiled step reward of the window, exactly
                          `compile_reward(spec, problem, delta, beta=wrapper.beta,
                          rho_bounds=..., signal_ranges=wrapper.signal_ranges).reward(window)`
                          (beta="auto", the default: its rule is in docs/deep-rl.md);
                          with shaping="rho" plus gamma * P(w') - P(w), P = min_d rho clipped
    problem="rho"         0 on every step, rho(Phi) of the whole trajectory on the last one
                          (STLGym's sparse reward)
    problem="rho-dense"   rho(phi) of the newest h samples, every step
    objective="exact"     (observe="product") Problem 1's [theta-(Phi) >= delta] (for 1A) or
                          Problem 2's rho_delta(Phi) (for 2A) on the last step, plus the
                          potential-based shaping gamma * P(s') - P(s) of `stlc.mdp.tables`

and then multiplies the reward by `reward_scale` and adds `episode_offset` on the first step
(neither changes which policies are optimal). Potentials are 0 after the last step, so the
shaping of an episode sums (discounted by gamma) to -P(s_0), the same for every policy.

Episodes end after T steps (`horizon=` overrides), reported as `terminated` (`end=
"truncated"`: a time limit): the return is complete, and a learner must not bootstrap past
it. An env that ends earlier (a pole falls) has its trace completed by holding its last
sample, and the last step also pays that completion's windows: ending early is never a way
out of negative rewards. On the last step `info["stl"]` holds the offline verdicts of the
episode's label trace ("satisfied", "robustness", "theta", "delayed_robustness");
`info["beta"]` is the step reward's beta. Copies (deepcopy, pickle) behave like the original.
"""

from __future__ import annotations

import copy
import math
import warnings
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array
from stlc.compiler import degeneracy
from stlc.compiler.bounds import Bounds
from stlc.compiler.exact import ExactObjective, compile_exact
from stlc.compiler.reward import Reward, compile_reward, spec_formula
from stlc.errors import ArgumentError, StlcError, StlcWarning, warn
from stlc.gym import options as O
from stlc.gym.flags import FlagTracker
from stlc.gym.labels import LabelsArg, label_source, signal_bounds
from stlc.gym.observe import OBSERVE, Layout
from stlc.monitor.product import ProductTracker
from stlc.semantics.api import delayed_robustness, robustness, satisfied, temporal_robustness
from stlc.spec import Spec, SpecFormula, check_delta

PROBLEMS, OBJECTIVES, SHAPINGS = O.PROBLEMS, O.OBJECTIVES, O.SHAPINGS
Obs = NDArray[np.float32]


def _formula(spec: Spec | SpecFormula | str | Path, name: str | None) -> SpecFormula:
    if isinstance(spec, str) and "\n" not in spec and spec.strip().endswith(".stl"):
        spec = Path(spec.strip())  # a file name, not formula text
    f = spec_formula(spec, name)
    f.require_fragment()
    return f


class TemporalRobustReward(gym.Wrapper[Obs, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """Temporally-robust STL rewards and an STL-aware observation around any env.

    `spec` is spec text, a path or a (Spec)Formula (`name` picks one formula of a file);
    `labels` maps (obs, info) to the signals: None reads info["labels"], a mapping
    {signal: index} reads a Box observation, a callable returns the values. `observe` is
    "tau+time" (the default: the tau-window and the time left, the state of the tau-window
    MDP), "tau", "product" or "flag" (`stlc.gym.observe`); `objective` "auto" means
    "exact" for the product state with problem 1A/2A and "step" otherwise. `beta` is a number or
    "auto" (the largest beta whose rewards are normal float32 numbers that count in a
    return, and whose 2A boundary window pays >= 1/100 of the largest reward, see
    `stlc.compiler.normalize.auto_beta`). `rho_bounds` bounds rho(phi) where the signal
    ranges (declared and the Box's, intersected) do not, or too loosely: 2A and the product
    state need finite bounds. `shaping="rho"` adds gamma * P(w') - P(w) to 1A/2A step rewards,
    P = min_d rho of the window clipped to rho's bounds; `shaping_gamma` is that gamma and the
    exact objective's (the learner's discount gives exact policy invariance). Every reward is
    multiplied by `reward_scale` > 0, and `episode_offset` is added once, on the first step.
    `end` is how the end of the task is reported ("terminated" or "truncated").
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        spec: Spec | SpecFormula | str | Path,
        labels: LabelsArg = None,
        problem: str = "1A",
        delta: int = 1,
        beta: float | str = "auto",
        observe: str = "tau+time",
        *,
        objective: str = "auto",
        horizon: int | None = None,
        rho_bounds: Bounds | None = None,
        name: str | None = None,
        shaping: str = "none",
        shaping_gamma: float = 1.0,
        reward_scale: float = 1.0,
        episode_offset: float = 0.0,
        end: str = "terminated",
    ) -> None:
        if not isinstance(env, gym.Env):
            raise ArgumentError(
                f"env must be a gymnasium.Env, got {type(env).__name__} {O.short(env)}",
                hint="e.g. TemporalRobustReward(gymnasium.make('stlc/GridReach-v0'), spec)",
            )
        gym.utils.RecordConstructorArgs.__init__(  # a Spec is immutable, and no deepcopy of
            self,  # it is possible (its tables are read-only mapping proxies)
            _disable_deepcopy=True,
            spec=spec,
            labels=copy.deepcopy(labels),
            problem=problem,
            delta=delta,
            beta=beta,
            observe=observe,
            objective=objective,
            horizon=horizon,
            rho_bounds=rho_bounds,
            name=name,
            shaping=shaping,
            shaping_gamma=shaping_gamma,
            reward_scale=reward_scale,
            episode_offset=episode_offset,
            end=end,
        )
        gym.Wrapper.__init__(self, env)
        self.problem = O.choice("problem", problem, PROBLEMS)
        self.observe = O.choice("observe", observe, OBSERVE)
        self.objective = O.objective_of(objective, self.problem, self.observe)
        self.end = O.choice("end", end, O.ENDS)
        self.delta = O.delta_of(delta)
        check_delta(delta)  # and at most stlc.limits.MAX_DELTA
        O.beta_of(beta)
        self.shaping = O.shaping_of(shaping, self.problem, self.objective)
        self.shaping_gamma = O.number("shaping_gamma", shaping_gamma, 0.0, 1.0)
        self.reward_scale = O.number("reward_scale", reward_scale, 0.0, math.inf, open_low=True)
        self.episode_offset = O.number("episode_offset", episode_offset, -math.inf, math.inf)
        self.formula = _formula(spec, name)
        O.check_wrapper_memory(self.formula, self.delta, self.observe)
        self.tau = self.formula.tau(delta)
        self.signals = self.formula.signals
        self.last = self.formula.hrz - 1  # T: the formula reads samples 0..T
        self.horizon = O.horizon_of(horizon, self.last, self.observe)
        self._source = label_source(labels, env, self.signals)
        bounds = signal_bounds(self._source, self.formula.signal_ranges())
        #: The finite signal ranges the rewards are compiled with: the declared ranges and the
        #: Box's, intersected (`stlc.gym.labels.signal_bounds`).
        self.signal_ranges = {
            s: (float(lo), float(hi))
            for s, (lo, hi) in zip(self.signals, bounds, strict=True)
            if math.isfinite(lo) and math.isfinite(hi)
        }
        self._compile(beta, rho_bounds)
        newest = self.formula.require_fragment().hrz_inner - 1  # samples the product state keeps
        space, vb = env.observation_space, self._value_bounds
        self._flags = FlagTracker(self.formula, self.delta) if observe == "flag" else None
        flags = 0 if self._flags is None else self._flags.size
        self._layout = Layout(self.observe, space, bounds, self.tau, newest, vb, delta + 1, flags)
        self.observation_space = self._layout.space
        self._window: Array | None = None
        self._memo: tuple[bytes, Array] | None = None
        self._trace: list[Array] = []
        self._monitor: ProductTracker | None = None
        self._potential = 0.0
        self._k = 0
        self._done = False

    # ---- construction

    def _compile(self, beta: float | str, rho_bounds: Bounds | None) -> None:
        """The step reward, rho's bounds and the exact objective, over `self.signal_ranges`."""
        with warnings.catch_warnings():  # read for rho alone: its 2A reward is never paid
            warnings.simplefilter("ignore", StlcWarning)
            self._rho = compile_reward(
                self.formula,
                "2A",
                self.delta,
                1.0,
                normalize="none",
                rho_bounds=rho_bounds,
                signal_ranges=self.signal_ranges,
            )
        self.rho_bounds = (self._rho.rho_low, self._rho.rho_high)
        self.reward_fn: Reward | None = None
        #: The beta of the step reward paid (chosen when beta="auto"); None if none is paid.
        self.beta: float | None = None
        if self.problem in ("1A", "2A") and self.objective == "step":
            self.reward_fn = self._step_reward(beta, rho_bounds)
            self.beta = self.reward_fn.beta
        self.exact: ExactObjective | None = None
        self._value_bounds = (-1.0, 1.0)
        if self.observe == "product":
            self.exact = compile_exact(
                self.formula, "1" if self.problem == "1A" else "2", self.delta
            )
            if self.exact.problem == "2":
                self._value_bounds = self._finite_rho_bounds("observe='product'")

    def _finite_rho_bounds(self, what: str) -> tuple[float, float]:
        lo, hi = self.rho_bounds
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise StlcError(
                f"{what} needs finite bounds of rho(phi) for '{self.formula.name}', "
                f"got [{lo}, {hi}]",
                hint="declare signal ranges in the spec (signal NAME in [LOW, HIGH]) or pass "
                "rho_bounds=(low, high)",
            )
        return (lo, hi)

    def _step_reward(self, beta: float | str, rho_bounds: Bounds | None) -> Reward:
        if self.problem == "2A":
            text = beta if isinstance(beta, str) else f"{beta:g}"
            self._finite_rho_bounds(f"problem='2A' with beta={text} (exp(beta * rho))")
        reward = compile_reward(
            self.formula,
            self.problem,
            self.delta,
            beta,
            rho_bounds=rho_bounds,
            signal_ranges=self.signal_ranges,
        )
        low, high = reward.reward_range()
        if not (math.isfinite(low) and math.isfinite(high)):
            raise StlcError(
                f"problem={self.problem!r} with beta={reward.beta:g} gives step rewards in "
                f"[{low}, {high}], which are not finite",
                hint="lower beta, or tighten the signal ranges / rho_bounds",
            )
        warn(degeneracy.findings32(reward.shape(), self.horizon), stacklevel=4)
        return reward

    # ---- copies: the product state is rebuilt from the episode's samples

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_monitor"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        if self.exact is not None and self._trace:
            self._monitor = self._replay(self._trace, self._done)

    def _replay(self, trace: list[Array], done: bool) -> ProductTracker:
        assert self.exact is not None
        tracker = ProductTracker(self.exact)
        for x in trace:
            tracker.push(x)
        while done and tracker.k < self.last:
            tracker.push(trace[-1])
        return tracker

    # ---- episode

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Obs, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        s0 = self._source.read(obs, info, 0)
        self._window = np.repeat(s0[None, :], self.tau, axis=0)  # pad with s0 (the paper)
        self._trace = [s0]
        self._k, self._done = 0, False
        self._monitor = None if self.exact is None else self._replay(self._trace, False)
        if self._flags is not None:
            self._flags.reset()
        self._potential = self._potential_of(done=False)
        return self._observation(obs), self._info(info)

    def step(self, action: Any) -> tuple[Obs, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._window is None:
            raise StlcError("call reset() before step()")
        if self._done:
            raise StlcError("the episode has ended; call reset() before step()")
        obs, _, terminated, truncated, info = self.env.step(action)
        self._k += 1
        x = self._source.read(obs, info, self._k)
        self._trace.append(x)
        self._window = _shifted(self._window, x)
        terminated, truncated = bool(terminated), bool(truncated)
        if self._k >= self.horizon and not terminated:  # the task is over
            terminated, truncated = self.end == "terminated", self.end == "truncated"
        done = terminated or truncated
        if self._flags is not None:
            self._flags.push(x)
        if self._monitor is not None:
            self._monitor.push(x)
            while done and self._monitor.k < self.last:  # complete the trace by holding
                self._monitor.push(x)
        verdicts = self.verdicts() if done else None
        reward = self._reward(done, verdicts)
        info = self._info(info)
        if verdicts is not None:
            info = {**info, "stl": verdicts}
            self._done = True
        return self._observation(obs), reward, terminated, truncated, info

    def _info(self, info: dict[str, Any]) -> dict[str, Any]:
        return info if self.beta is None else {**info, "beta": self.beta}

    def _reward(self, done: bool, verdicts: dict[str, Any] | None) -> float:
        """This step's reward: objective plus shaping, scaled, plus the first step's offset."""
        potential = self._potential_of(done)
        shaped = self.shaping_gamma * potential - self._potential
        self._potential = potential
        assert self._window is not None
        if self.objective == "exact":
            r = shaped
            if done:
                assert self._monitor is not None
                r += self._monitor.value()
        elif self.problem == "rho":
            r = float(verdicts["robustness"]) if verdicts is not None else 0.0
        else:
            r = self._window_reward(self._window) + (self.shaping == "rho") * shaped
            if done and self._k < self.horizon:  # an early end: pay the held completion
                r += self._completion(self._window, self.horizon - self._k)
        return float(self.reward_scale * r + (self.episode_offset if self._k == 1 else 0.0))

    def _window_reward(self, window: Array) -> float:
        if self.reward_fn is not None and self.problem == "2A":  # its argument is min_d rho
            return float(self.reward_fn.reward_of(np.array([self._rho_by_delay(window).min()]))[0])
        if self.reward_fn is not None:
            return self.reward_fn.reward(window)
        return float(self._rho_by_delay(window)[0])  # rho-dense

    def _rho_by_delay(self, window: Array) -> Array:
        """rho(phi) of each delay d = 0..delta; the last window's is kept (reward, potential)."""
        key = window.tobytes()
        if self._memo is None or self._memo[0] != key:
            self._memo = (key, self._rho.rho_by_delay(window[None])[0])
        return self._memo[1]

    def _completion(self, window: Array, steps: int) -> float:
        """The rewards of the `steps` windows after `window` with its newest sample held."""
        total, x = 0.0, window[-1]
        for _ in range(min(steps, self.tau)):
            window = _shifted(window, x)
            total += self._window_reward(window)
        if steps > self.tau:
            total += (steps - self.tau) * self._window_reward(window)
        return total

    def _potential_of(self, done: bool) -> float:
        """P(s), 0 once the episode is over: the mean of the clipped M_d (exact objective),
        `potential` of the window (shaping='rho'), else 0."""
        if done:
            return 0.0
        if self.objective == "exact":
            if self._monitor is None or self._monitor.m is None:
                return 0.0
            return float(np.mean(np.clip(self._monitor.m, *self._value_bounds)))
        if self.shaping == "rho":
            return self.potential(self._window)
        return 0.0

    def potential(self, window: Any) -> float:
        """shaping='rho''s potential: min_d rho(phi) of a tau-window, clipped to `rho_bounds`."""
        w = self._rho.windows(np.asarray(window)[None])[0]
        return float(np.clip(self._rho_by_delay(w).min(), *self.rho_bounds))

    def _observation(self, obs: Any) -> Obs:
        assert self._window is not None
        m = None if self._flags is None else self._flags.vector()
        if self._monitor is not None and self._monitor.m is not None:
            m = self._monitor.m
        return self._layout.vector(obs, self._window, m, (self.horizon - self._k) / self.horizon)

    def label_trace(self) -> dict[str, Array]:
        """The episode's samples so far, held to the formula's hrz(Phi) samples if shorter."""
        trace = np.array(self._trace)
        if trace.shape[0] < self.last + 1:
            hold = np.repeat(trace[-1:], self.last + 1 - trace.shape[0], axis=0)
            trace = np.concatenate([trace, hold], axis=0)
        return {s: trace[:, j] for j, s in enumerate(self.signals)}

    def verdicts(self) -> dict[str, Any]:
        """The offline verdicts of the episode's label trace (what info["stl"] holds)."""
        trace = self.label_trace()
        f = self.formula
        return {
            "satisfied": satisfied(f, trace),
            "robustness": robustness(f, trace),
            "theta": temporal_robustness(f, trace),
            "delayed_robustness": delayed_robustness(f, trace, self.delta),
        }


def _shifted(window: Array, x: Array) -> Array:
    """The window after the sample x: the oldest sample out, x in as the newest."""
    return np.concatenate([window[1:], x[None, :]], axis=0)
