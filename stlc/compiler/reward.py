"""Problems 1A and 2A of the paper as step rewards over tau-windows.

For Phi = F[0,H) phi or G[0,H) phi, h = hrz(phi) and tau = h + delta, a window holds the last
tau samples, newest last (at the start of an episode it is padded with s0, as the paper does).

    sat(phi, w, d)  phi holds on the h samples that end d steps before the newest (Def. 3)
    rb(phi, w, delta) = 1 if sat(phi, w, d) for every d in 0..delta else 0       (Def. 4)
    rho_delayed(w)  = min over d in 0..delta of rho(phi) on that same sub-window
    1A:  x = rb           2A:  x = rho_delayed, clipped to its bounds [lo, hi]
    reward = exp(beta * (x - c)) for F,   -exp(-beta * (x - c)) for G

With c = 0 ("none") this is the paper's reward verbatim. With beta = 50 it overflows for F
(e^(50 rho)) and loses the signal for G, so the default normalisation "shift" takes c = hi for F
and c = lo for G: a positive scale factor (e^(-beta c)) on every step, which leaves the optimal
policy of the finite-horizon objective unchanged and keeps every reward in [-1, 1], finite and
distinguishable as long as beta * (hi - lo) < ~700. The bounds come from `rho_bounds` (given)
or from signal ranges by interval arithmetic (compiler.bounds).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlc.spec import Spec, SpecFormula, load_spec, loads_spec
from stlc.compiler import runtime
from stlc.compiler.bounds import Bounds, reward_argument_bounds
from stlc.errors import StlcError
from stlc.semantics import kernels as K
from stlc.semantics.robustness import rho_signal, sat_signal
from stlc.syntax import ast as A
from stlc.syntax.printer import to_text

Array = NDArray[np.float64]
PROBLEMS = ("1A", "2A")
NORMALIZATIONS = ("auto", "shift", "none")


def normalization_for(lo: float, hi: float, requested: str) -> str:
    if requested not in NORMALIZATIONS:
        raise StlcError(f"normalize must be one of {', '.join(NORMALIZATIONS)}, got {requested!r}")
    finite = math.isfinite(lo) and math.isfinite(hi)
    if requested == "auto":
        return "shift" if finite else "none"
    if requested == "shift" and not finite:
        raise StlcError(
            f"normalize='shift' needs finite bounds of rho, got [{lo}, {hi}]",
            hint="declare signal ranges (signal x in [0, 6]) or pass rho_bounds=(low, high)",
        )
    return requested


class SingleWindow:
    """reward / rb / rho_delayed of one window (TAU, len(SIGNALS)), from the batched forms."""

    def reward_batch(self, windows: Any) -> Array:
        raise NotImplementedError

    def rb_batch(self, windows: Any) -> NDArray[np.int64]:
        raise NotImplementedError

    def rho_delayed_batch(self, windows: Any) -> Array:
        raise NotImplementedError

    def reward(self, window: Any) -> float:
        return float(self.reward_batch(_one(window))[0])

    def rb(self, window: Any) -> int:
        return int(self.rb_batch(_one(window))[0])

    def rho_delayed(self, window: Any) -> float:
        return float(self.rho_delayed_batch(_one(window))[0])


def _one(window: Any) -> Array:
    w = np.asarray(window, dtype=np.float64)
    if w.ndim != 2:
        raise StlcError(f"a single window has 2 axes (TAU, len(SIGNALS)), got shape {w.shape}")
    return w


@dataclass(frozen=True)
class Reward(SingleWindow):
    """A compiled step reward of Problem 1A or 2A over tau-windows of the signals."""

    problem: str
    name: str
    formula: str
    inner: A.Formula
    outer: str
    H: int
    hrz_inner: int
    tau: int
    delta: int
    beta: float
    signals: tuple[str, ...]
    rho_low: float
    rho_high: float
    normalization: str
    offset: float

    # ---- windows

    def windows(self, windows: Any) -> Array:
        """`windows` as a float array of shape (n, tau, len(signals)), validated."""
        try:
            return runtime.check_windows(windows, self.tau, len(self.signals))
        except ValueError as exc:
            raise StlcError(str(exc)) from None

    def _sub_windows(self) -> list[int]:
        # start index, within the window, of the h samples ending d steps before the newest
        return [self.tau - self.hrz_inner - d for d in range(self.delta + 1)]

    def _columns(self, w: Array) -> dict[str, Array]:
        return {name: w[:, :, j] for j, name in enumerate(self.signals)}

    def rho_by_delay(self, windows: Any) -> Array:
        """rho of phi on the sub-window of each delay d = 0..delta: shape (n, delta + 1)."""
        w = self.windows(windows)
        return rho_signal(self.inner, self._columns(w), w.shape[:2])[:, self._sub_windows()]

    def sat_by_delay(self, windows: Any) -> NDArray[np.bool_]:
        """sat(phi, window, d) for d = 0..delta: shape (n, delta + 1)."""
        w = self.windows(windows)
        return sat_signal(self.inner, self._columns(w), w.shape[:2])[:, self._sub_windows()]

    # ---- the paper's quantities, batched

    def rb_batch(self, windows: Any) -> NDArray[np.int64]:
        return np.all(self.sat_by_delay(windows), axis=1).astype(np.int64)

    def rho_delayed_batch(self, windows: Any) -> Array:
        return np.min(self.rho_by_delay(windows), axis=1)

    def argument_batch(self, windows: Any) -> Array:
        """What the reward exponentiates: rb (1A) or rho_delayed (2A, clipped by reward_of)."""
        if self.problem == "1A":
            return self.rb_batch(windows).astype(np.float64)
        return self.rho_delayed_batch(windows)

    def reward_batch(self, windows: Any) -> Array:
        """The step reward of each window: shape (n,)."""
        return self.reward_of(self.argument_batch(windows))

    def reward_of(self, argument: Array) -> Array:
        """Step rewards from the argument: rb (1A), or min_d rho (2A, clipped to its bounds)."""
        if self.problem == "2A":
            argument = np.clip(argument, self.rho_low, self.rho_high)
        return K.exp_reward(argument, self.outer, self.beta, self.offset)

    def reward_range(self) -> Bounds:
        """[low, high] of the step reward."""
        ends = K.exp_reward(
            np.array([self.rho_low, self.rho_high]), self.outer, self.beta, self.offset
        )
        return (float(np.min(ends)), float(np.max(ends)))

    def metadata(self) -> dict[str, Any]:
        return {
            "PROBLEM": self.problem,
            "NAME": self.name,
            "FORMULA": self.formula,
            "INNER": to_text(self.inner),
            "OUTER": self.outer,
            "H": self.H,
            "HRZ_INNER": self.hrz_inner,
            "TAU": self.tau,
            "DELTA": self.delta,
            "BETA": self.beta,
            "SIGNALS": self.signals,
            "RHO_LOW": self.rho_low,
            "RHO_HIGH": self.rho_high,
            "NORMALIZATION": self.normalization,
            "OFFSET": self.offset,
        }


SpecLike = Spec | SpecFormula | str | Path


def spec_formula(spec: SpecLike, name: str | None = None) -> SpecFormula:
    """The named (or only) formula of a spec given as Spec, SpecFormula, text or path."""
    if isinstance(spec, SpecFormula):
        return spec
    if isinstance(spec, Path):
        spec = load_spec(spec)
    elif isinstance(spec, str):
        spec = loads_spec(spec)
    if not isinstance(spec, Spec):
        raise StlcError(
            f"expected a spec (Spec, SpecFormula, text or path), got {type(spec).__name__}"
        )
    return spec.select(name)


@dataclass(frozen=True)
class Fragment:
    """A checked formula of the fragment F[0,H) phi / G[0,H) phi, with delta validated."""

    formula: SpecFormula
    outer: str
    H: int
    hrz_inner: int
    inner: A.Formula
    tau: int


def fragment(spec: SpecLike, delta: int, name: str | None = None) -> Fragment:
    """The named (or only) formula, refused with a located error outside the fragment."""
    f = spec_formula(spec, name)
    f.require_fragment()
    tau = f.tau(delta)
    assert f.outer is not None and f.H is not None and f.hrz_inner is not None
    assert f.inner_expanded is not None
    return Fragment(f, f.outer, f.H, f.hrz_inner, f.inner_expanded, tau)


def compile_reward(
    spec: SpecLike,
    problem: str,
    delta: int,
    beta: float = 50.0,
    name: str | None = None,
    normalize: str = "auto",
    rho_bounds: Bounds | None = None,
    signal_ranges: Mapping[str, Bounds] | None = None,
) -> Reward:
    """Compile the step reward of Problem 1A or 2A for a fragment formula F[0,H) phi / G[0,H) phi.

    `signal_ranges` (or the ranges declared in the spec) bound rho by interval arithmetic;
    `rho_bounds` gives the bounds of phi's rho directly. See the module docstring.
    """
    if problem not in PROBLEMS:
        raise StlcError(f"problem must be 1A or 2A, got {problem!r}")
    if isinstance(beta, bool) or not isinstance(beta, int | float) or not (0 < beta < math.inf):
        raise StlcError(f"beta must be a finite number > 0, got {beta!r}")
    frag = fragment(spec, delta, name)
    f = frag.formula
    ranges = {**f.signal_ranges(), **(signal_ranges or {})}
    if problem == "2A" and rho_bounds is not None:
        lo, hi = (float(rho_bounds[0]), float(rho_bounds[1]))
        if not lo <= hi:
            raise StlcError(f"rho_bounds needs low <= high, got {rho_bounds}")
    else:
        lo, hi = reward_argument_bounds(f, problem, ranges)
    norm = normalization_for(lo, hi, normalize)
    offset = (hi if frag.outer == "F" else lo) if norm == "shift" else 0.0
    return Reward(
        problem=problem,
        name=f.name,
        formula=to_text(f.formula),
        inner=frag.inner,
        outer=frag.outer,
        H=frag.H,
        hrz_inner=frag.hrz_inner,
        tau=frag.tau,
        delta=delta,
        beta=float(beta),
        signals=f.signals,
        rho_low=lo,
        rho_high=hi,
        normalization=norm,
        offset=offset,
    )
