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
distinguishable as long as beta * (hi - lo) < ~700. `beta="auto"` takes the largest beta for
which every reward over [lo, hi] is a normal, finite float32 (what a deep-RL learner's buffers
hold) that still changes a float32 return of an episode's T = H + h - 2 rewards, and (2A) for
which a window on the satisfaction boundary (rho = 0) pays at least 1/100 of the largest
reward: under "shift" beta = min((ln(2^23) - ln T) / (hi - lo), ln 100 / |c|), rounded down
to 3 digits (1A: ln(2^23) - ln T). The bounds
come from `rho_bounds` (given) or from signal ranges by interval arithmetic (compiler.bounds);
the normalisation is compiler.normalize. Without finite bounds "auto" refuses 2A rather than
fall back to the raw rewards, and rewards that degenerate in float64 are reported as warnings
(compiler.degeneracy). A `Reward` is its header (compiler.header) with the window functions.

The computation itself is stlc.compiler.runtime, the code every plug-in embeds: a `Reward`
hands it phi evaluated by stlc's semantics, a plug-in its generated straight-line phi, so the
two agree by construction.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array
from stlc.compiler import degeneracy, runtime
from stlc.compiler.bounds import Bounds
from stlc.compiler.header import RewardHeader
from stlc.compiler.normalize import auto_beta, normalise
from stlc.errors import ArgumentError, StlcError, require, warn
from stlc.semantics.forms import real, shown
from stlc.semantics.robustness import evaluate
from stlc.spec import Fragment, Spec, SpecFormula, check_delta, load_spec, loads_spec
from stlc.syntax.printer import to_text

PROBLEMS = ("1A", "2A")


def single_window(window: Any) -> Array:
    """One window (TAU, len(SIGNALS)) as a float array: a batch of one, (1, TAU, ...)."""
    w = _numbers(window, "window")
    if w.ndim != 2:
        raise StlcError(f"a single window has 2 axes (TAU, len(SIGNALS)), got shape {w.shape}")
    return w[None]


def _numbers(value: Any, what: str) -> Array:
    """`value` as a float array, if it is an array of real numbers: a complex one is refused, not
    cast (which would drop its imaginary part), and so is text."""
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "cSUV":
            return np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError):
        raw = None
    if raw is not None and raw.dtype.kind == "c":
        raise ArgumentError(f"{what} must hold real numbers, got complex values ({_short(value)})")
    raise ArgumentError(f"{what} must be an array of numbers, got {_short(value)}")


def _short(value: Any, width: int = 60) -> str:
    """A short description of a bad argument: its type and, briefly, its value."""
    if isinstance(value, np.ndarray):
        return f"an array of dtype {value.dtype} and shape {value.shape}"
    text = repr(value)
    text = text if len(text) <= width else text[: width - 3] + "..."
    return f"{type(value).__name__} {text}"


class OneWindow:
    """reward / rb / rho_delayed of one window (TAU, len(SIGNALS)) from the batched forms, for
    a `Reward` and a loaded plug-in alike."""

    def reward_batch(self, windows: Any) -> Array:
        raise NotImplementedError

    def rb_batch(self, windows: Any) -> NDArray[np.int64]:
        raise NotImplementedError

    def rho_delayed_batch(self, windows: Any) -> Array:
        raise NotImplementedError

    def reward(self, window: Any) -> float:
        return float(self.reward_batch(single_window(window))[0])

    def rb(self, window: Any) -> int:
        return int(self.rb_batch(single_window(window))[0])

    def rho_delayed(self, window: Any) -> float:
        return float(self.rho_delayed_batch(single_window(window))[0])


@dataclass(frozen=True)
class Reward(RewardHeader, OneWindow):
    """A compiled step reward of Problem 1A or 2A over tau-windows of the signals: its header
    and the window functions, batched (`*_batch`, windows (n, tau, len(signals))) and of one
    window (tau, len(signals))."""

    def windows(self, windows: Any) -> Array:
        """`windows` as a float array of shape (n, tau, len(signals)), validated."""
        array = _numbers(windows, "windows")
        try:
            return runtime.check_windows(array, self.tau, len(self.signals))
        except (TypeError, ValueError) as exc:
            raise StlcError(str(exc)) from None

    def _phi(self, columns: list[Any], shape: tuple[int, ...], boolean: bool) -> Array:
        return evaluate(self.inner, dict(zip(self.signals, columns, strict=True)), boolean, shape)

    def _sizes(self) -> tuple[int, int, int]:
        return self.tau, self.hrz_inner, self.delta

    def _run(self, fn: Any, windows: Any, *args: Any) -> Any:
        try:
            return fn(self._phi, self.windows(windows), *args)
        except ValueError as exc:  # NaN from a predicate undefined on the window
            raise StlcError(str(exc)) from None

    def rho_by_delay(self, windows: Any) -> Array:
        """rho of phi on the sub-window of each delay d = 0..delta: shape (n, delta + 1)."""
        out: Array = self._run(runtime.by_delay, windows, *self._sizes(), False)
        return out

    def sat_by_delay(self, windows: Any) -> NDArray[np.bool_]:
        """sat(phi, window, d) for d = 0..delta: shape (n, delta + 1)."""
        values = self._run(runtime.by_delay, windows, *self._sizes(), True)
        return np.asarray(values > 0)

    def rb_batch(self, windows: Any) -> NDArray[np.int64]:
        out: NDArray[np.int64] = self._run(runtime.rb_values, windows, *self._sizes())
        return out

    def rho_delayed_batch(self, windows: Any) -> Array:
        out: Array = self._run(runtime.rho_delayed_values, windows, *self._sizes())
        return out

    def reward_batch(self, windows: Any) -> Array:
        """The step reward of each window: shape (n,)."""
        x = self._run(runtime.argument_values, windows, self.problem, *self._sizes())
        return self.reward_of(x)

    def reward_of(self, argument: Array) -> Array:
        """Step rewards from the argument: rb (1A), or min_d rho (2A, clipped to its bounds)."""
        return runtime.step_rewards(
            argument, self.problem, self.outer, self.beta, self.rho_low, self.rho_high, self.offset
        )


SpecLike = Spec | SpecFormula | str | Path


def check_beta(beta: object) -> None:
    """beta is "auto" or a finite number > 0."""
    if beta == "auto" and isinstance(beta, str):
        return
    if isinstance(beta, bool) or not isinstance(beta, int | float) or not (0 < beta < math.inf):
        raise StlcError(f"beta must be a finite number > 0 or 'auto', got {shown(beta)}")
    real(beta, "beta")  # an int beyond float64's range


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
    if name is not None:
        require(name, str, "a formula name")
    return spec.select(name, "name=NAME")


def compiled_from(
    spec: SpecLike, delta: int, name: str | None, exact: bool = False
) -> tuple[SpecFormula, Fragment, dict[str, Any]]:
    """The formula, its fragment, and the fields every value compiled from it holds (a
    reward's header, an exact objective): its name and text, phi, the outer operator, H,
    hrz(phi), delta and the signals. The fragment is refused with a located error outside
    F[0,H) / G[0,H), unless `exact`: the exact objectives take any bounded formula as
    G[0,1) Phi."""
    f = spec_formula(spec, name)
    fragment = f.exact_fragment() if exact else f.require_fragment()
    fields = {
        "name": f.name,
        "formula": to_text(f.formula),
        "inner": fragment.inner_expanded,
        "outer": fragment.outer,
        "H": fragment.H,
        "hrz_inner": fragment.hrz_inner,
        "delta": check_delta(delta),
        "signals": f.signals,
    }
    return f, fragment, fields


def compile_reward(
    spec: SpecLike,
    problem: str,
    delta: int,
    beta: float | str = 50.0,
    name: str | None = None,
    normalize: str = "auto",
    rho_bounds: Bounds | None = None,
    signal_ranges: Mapping[str, Bounds] | None = None,
) -> Reward:
    """Compile the step reward of Problem 1A or 2A for a fragment formula F[0,H) phi / G[0,H) phi.

    `signal_ranges` (or the ranges declared in the spec) bound rho by interval arithmetic;
    `rho_bounds` gives the bounds of phi's rho directly. `normalize` is 'shift', 'none' (the
    paper's raw rewards) or 'auto' (shift; for 2A with unbounded rho an StlcError, never a
    silent 'none'). Rewards that degenerate in float64 (infinite, or distinct rb / rho mapping
    to one float) raise a `StlcWarning` (stlc.compiler.degeneracy). `beta="auto"` picks the
    largest beta whose rewards over the bounds are normal, finite float32 numbers that still
    change a float32 return of one episode's rewards and (2A) whose boundary window (rho = 0)
    pays at least 1/100 of the largest reward (`normalize.auto_beta`); the chosen value is the
    Reward's `beta`.
    """
    reward, f, unranged = _compile(
        spec, problem, delta, beta, name, normalize, rho_bounds, signal_ranges
    )
    warn(degeneracy.findings(reward.shape(), unranged, normalize, f.location))
    return reward


def check_rewards(f: SpecFormula, delta: int, beta: float) -> dict[str, Reward]:
    """The rewards of Problems 1A and 2A that `stlc check --delta` reports: those
    `compile_reward` gives with normalize 'auto' (the raw ones where it refuses), with the
    same `StlcWarning`s."""
    out = {}
    for problem in PROBLEMS:
        reward, f, unranged = _compile(f, problem, delta, beta, None, "auto", refuse=False)
        warn(degeneracy.findings(reward.shape(), unranged, "auto", f.location))
        out[problem] = reward
    return out


def _compile(
    spec: SpecLike,
    problem: str,
    delta: int,
    beta: float | str,
    name: str | None,
    normalize: str,
    rho_bounds: Bounds | None = None,
    signal_ranges: Mapping[str, Bounds] | None = None,
    refuse: bool = True,
) -> tuple[Reward, SpecFormula, tuple[str, ...]]:
    """The reward, its formula and the signals it reads without a range: the one compile of
    `compile_reward` and `check_rewards`."""
    if problem not in PROBLEMS:
        raise StlcError(f"problem must be 1A or 2A, got {problem!r}")
    check_beta(beta)
    f, fragment, fields = compiled_from(spec, delta, name)
    n = normalise(f, problem, normalize, rho_bounds, signal_ranges, refuse)
    if beta == "auto":
        steps = fragment.last  # the rewards of one episode
        beta = auto_beta(problem, fragment.outer, n.rho_low, n.rho_high, n.offset, steps)
    reward = Reward(
        problem=problem,
        tau=fragment.tau(fields["delta"]),
        beta=float(beta),
        rho_low=n.rho_low,
        rho_high=n.rho_high,
        normalization=n.normalization,
        offset=n.offset,
        **fields,
    )
    return reward, f, n.unranged
