"""`TemporalRobustReward`: the paper's temporally-robust rewards around any Gymnasium env.

For Phi = F[0,H) phi or G[0,H) phi, h = hrz(phi), tau = h + delta and T = hrz(Phi) - 1, the
wrapper reads one sample of the spec's signals per step (see `stlc.gym.labels`), keeps the
tau-window of the last samples (padded with s0 at reset, as the paper does) and pays

    problem="1A" / "2A"   the compiled step reward of the window, exactly
                          `compile_reward(spec, problem, delta, beta).reward(window)`
    problem="rho"         0 on every step, rho(Phi) of the whole trajectory on the last one
                          (STLGym's sparse reward)
    problem="rho-dense"   rho(phi) of the newest h samples, every step
    objective="exact"     (observe="product") Problem 1's [theta-(Phi) >= delta] (for 1A) or
                          Problem 2's rho_delta(Phi) (for 2A) on the last step, plus the
                          potential-based shaping gamma * P(s') - P(s) of `stlc.mdp.tables`

Episodes end after T steps (`horizon=` overrides), reported as `terminated` by default: the
task is over and its return is complete, so a learner must not bootstrap past it (SB3 does on
`truncated`, and the value estimate then swamps the tiny rewards of 2A). `end="truncated"`
reports a time limit instead. If the env ends the episode before the formula's T + 1 samples
are in, the trace is completed by holding its last sample (the end-of-trace policy, Remark 1).
On the last step `info["stl"]` holds the offline verdicts of the episode's label trace:
"satisfied", "robustness" (rho), "theta" (theta- of Definition 2, +-inf when unbounded) and
"delayed_robustness" (rho_delta).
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
from stlc.compiler.bounds import Bounds
from stlc.compiler.degeneracy import StlcWarning
from stlc.compiler.exact import ExactObjective, ProductTracker, compile_exact
from stlc.compiler.reward import Reward, compile_reward, spec_formula
from stlc.errors import ArgumentError, ConfigError, StlcError
from stlc.gym.labels import LabelsArg, label_source, signal_bounds
from stlc.gym.observe import OBSERVE, Layout
from stlc.semantics.api import delayed_robustness, robustness, satisfied, temporal_robustness
from stlc.spec import Spec, SpecFormula, check_delta

PROBLEMS = ("1A", "2A", "rho", "rho-dense")
OBJECTIVES = ("auto", "step", "exact")
ENDS = ("terminated", "truncated")
Obs = NDArray[np.float32]


def _formula(spec: Spec | SpecFormula | str | Path, name: str | None) -> SpecFormula:
    if isinstance(spec, str) and "\n" not in spec and spec.strip().endswith(".stl"):
        spec = Path(spec.strip())  # a file name, not formula text
    f = spec_formula(spec, name)
    f.require_fragment()
    return f


def _short(value: object, width: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."


def _choice(what: str, value: object, options: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in options:
        raise ConfigError(f"{what} must be one of {', '.join(options)}, got {value!r}")
    return value


class TemporalRobustReward(gym.Wrapper[Obs, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """Temporally-robust STL rewards and an STL-aware observation around any env.

    `spec` is spec text, a path or a (Spec)Formula (`name` picks one formula of a file);
    `labels` maps (obs, info) to the signals: None reads info["labels"], a mapping
    {signal: index} reads a Box observation, a callable returns the values. `observe` is
    "tau", "tau+time" or "product" (`stlc.gym.observe`); `objective` "auto" means "exact"
    for the product state with problem 1A/2A and "step" otherwise. `rho_bounds` bounds
    rho(phi) where the signal ranges (declared, or a Box's) do not, or too loosely: 2A and
    the product state need finite bounds. `shaping_gamma` is the gamma of the exact
    objective's shaping (the learner's discount gives exact policy invariance); `end` is how
    the end of the task is reported ("terminated" or "truncated").
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        spec: Spec | SpecFormula | str | Path,
        labels: LabelsArg = None,
        problem: str = "1A",
        delta: int = 1,
        beta: float = 50.0,
        observe: str = "tau",
        *,
        objective: str = "auto",
        horizon: int | None = None,
        rho_bounds: Bounds | None = None,
        name: str | None = None,
        shaping_gamma: float = 1.0,
        end: str = "terminated",
    ) -> None:
        if not isinstance(env, gym.Env):
            raise ArgumentError(
                f"env must be a gymnasium.Env, got {type(env).__name__} {_short(env)}",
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
            shaping_gamma=shaping_gamma,
            end=end,
        )
        gym.Wrapper.__init__(self, env)
        self.problem = _choice("problem", problem, PROBLEMS)
        self.observe = _choice("observe", observe, OBSERVE)
        self.objective = self._objective(_choice("objective", objective, OBJECTIVES))
        self.end = _choice("end", end, ENDS)
        if isinstance(delta, bool) or not isinstance(delta, int) or delta < 0:
            raise ConfigError(f"delta must be an integer >= 0, got {delta!r}")
        check_delta(delta)  # and at most stlc.limits.MAX_DELTA
        if isinstance(shaping_gamma, bool) or not isinstance(shaping_gamma, int | float):
            raise ConfigError(f"shaping_gamma must be in [0, 1], got {shaping_gamma!r}")
        if not 0 <= shaping_gamma <= 1:
            raise ConfigError(f"shaping_gamma must be in [0, 1], got {shaping_gamma!r}")
        self.shaping_gamma = float(shaping_gamma)
        self.formula = _formula(spec, name)
        self.delta = delta
        self.tau = self.formula.tau(delta)
        self.signals = self.formula.signals
        self.last = self.formula.hrz - 1  # T: the formula reads samples 0..T
        self.horizon = self._horizon(horizon)
        self._source = label_source(labels, env, self.signals)
        bounds = signal_bounds(self._source, self.formula.signal_ranges())
        self._compile(beta, rho_bounds, bounds)
        hrz_inner = self.formula.require_fragment().hrz_inner
        self._layout = Layout(
            self.observe,
            env.observation_space,
            bounds,
            self.tau,
            hrz_inner - 1,
            self._value_bounds,
            delta + 1,
        )
        self.observation_space = self._layout.space
        self._window: Array | None = None
        self._trace: list[Array] = []
        self._monitor: ProductTracker | None = None
        self._potential = 0.0
        self._k = 0
        self._done = False

    # ---- construction

    def _compile(self, beta: float, rho_bounds: Bounds | None, bounds: Array) -> None:
        """The step reward, rho's bounds and the exact objective; `bounds` are the signals'
        ranges (declared, or a Box observation's) for interval arithmetic."""
        ranges = {
            s: (float(lo), float(hi))
            for s, (lo, hi) in zip(self.signals, bounds, strict=True)
            if math.isfinite(lo) and math.isfinite(hi)
        }
        with warnings.catch_warnings():  # read for rho alone: its 2A reward is never paid
            warnings.simplefilter("ignore", StlcWarning)
            self._rho = compile_reward(
                self.formula,
                "2A",
                self.delta,
                beta,
                normalize="none",
                rho_bounds=rho_bounds,
                signal_ranges=ranges,
            )
        self.rho_bounds = (self._rho.rho_low, self._rho.rho_high)
        self.reward_fn: Reward | None = None
        if self.problem in ("1A", "2A") and self.objective == "step":
            self.reward_fn = self._step_reward(beta, rho_bounds, ranges)
        self.exact: ExactObjective | None = None
        self._value_bounds = (-1.0, 1.0)
        if self.observe == "product":
            self.exact = compile_exact(
                self.formula, "1" if self.problem == "1A" else "2", self.delta
            )
            if self.exact.problem == "2":
                self._value_bounds = self._finite_rho_bounds("observe='product'")

    def _objective(self, objective: str) -> str:
        exact_ok = self.observe == "product" and self.problem in ("1A", "2A")
        if objective == "auto":
            return "exact" if exact_ok else "step"
        if objective == "exact" and not exact_ok:
            raise ConfigError(
                "objective='exact' pays Problem 1 (problem='1A') or 2 (problem='2A') over the "
                f"product state; it needs observe='product' and problem 1A or 2A, got "
                f"observe={self.observe!r}, problem={self.problem!r}"
            )
        return objective

    def _horizon(self, horizon: int | None) -> int:
        if horizon is None:
            return self.last
        if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
            raise ConfigError(f"horizon must be an integer >= 1, got {horizon!r}")
        if self.observe == "product" and horizon > self.last:
            raise ConfigError(
                f"observe='product' tracks the formula's {self.last + 1} samples, so horizon "
                f"must be <= hrz(Phi) - 1 = {self.last}, got {horizon}"
            )
        return horizon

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

    def _step_reward(
        self, beta: float, rho_bounds: Bounds | None, ranges: dict[str, Bounds]
    ) -> Reward:
        if self.problem == "2A":
            self._finite_rho_bounds(f"problem='2A' with beta={beta:g} (exp(beta * rho))")
        reward = compile_reward(
            self.formula,
            self.problem,
            self.delta,
            beta,
            rho_bounds=rho_bounds,
            signal_ranges=ranges,
        )
        low, high = reward.reward_range()
        if not (math.isfinite(low) and math.isfinite(high)):
            raise StlcError(
                f"problem={self.problem!r} with beta={beta:g} gives step rewards in "
                f"[{low}, {high}], which are not finite",
                hint="lower beta, or tighten the signal ranges / rho_bounds",
            )
        return reward

    # ---- episode

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Obs, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        s0 = self._source.read(obs, info, 0)
        self._window = np.repeat(s0[None, :], self.tau, axis=0)  # pad with s0 (the paper)
        self._trace = [s0]
        self._k, self._done = 0, False
        self._monitor = None
        if self.exact is not None:
            self._monitor = ProductTracker(self.exact)
            self._monitor.push(s0)
            self._potential = self._potential_of(done=False)
        return self._observation(obs), info

    def step(self, action: Any) -> tuple[Obs, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._window is None:
            raise StlcError("call reset() before step()")
        if self._done:
            raise StlcError("the episode has ended; call reset() before step()")
        obs, _, terminated, truncated, info = self.env.step(action)
        self._k += 1
        x = self._source.read(obs, info, self._k)
        self._trace.append(x)
        self._window = np.concatenate([self._window[1:], x[None, :]], axis=0)
        terminated, truncated = bool(terminated), bool(truncated)
        if self._k >= self.horizon and not terminated:  # the task is over
            terminated, truncated = self.end == "terminated", self.end == "truncated"
        done = terminated or truncated
        if self._monitor is not None:
            self._monitor.push(x)
            while done and self._monitor.k < self.last:  # complete the trace by holding
                self._monitor.push(x)
        verdicts = self.verdicts() if done else None
        reward = self._reward(done, verdicts)
        if verdicts is not None:
            info = {**info, "stl": verdicts}
            self._done = True
        return self._observation(obs), reward, terminated, truncated, info

    def _reward(self, done: bool, verdicts: dict[str, Any] | None) -> float:
        if self.objective == "exact":
            potential = self._potential_of(done)
            r = self.shaping_gamma * potential - self._potential
            self._potential = potential
            if done:
                assert self._monitor is not None
                r += self._monitor.value()
            return float(r)
        assert self._window is not None
        if self.reward_fn is not None:
            return self.reward_fn.reward(self._window)
        if self.problem == "rho-dense":
            return float(self._rho.rho_by_delay(self._window[None])[0, 0])
        return float(verdicts["robustness"]) if verdicts is not None else 0.0

    def _potential_of(self, done: bool) -> float:
        """P(s): the mean over d of M_d clipped to phi's range; 0 once the episode is over."""
        if done or self._monitor is None or self._monitor.m is None:
            return 0.0
        return float(np.mean(np.clip(self._monitor.m, *self._value_bounds)))

    def _observation(self, obs: Any) -> Obs:
        assert self._window is not None
        m = None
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
