"""Rewards that degenerate in float64, found before they reach a learner, and said so.

The step reward is exp(beta (x - c)) (F) or -exp(-beta (x - c)) (G), x = rb (1A) or min_d rho
clipped to [low, high] (2A). In float64 it degenerates four ways, each an `StlcWarning`:

- unbounded   rho of phi has no finite bounds (undeclared signal ranges): the raw reward can
              be infinite, or exactly 0 for all rho past some value;
- infinite    the bounds are finite, but exp overflows at one end (normalize='none');
- range       beta * (high - low) exceeds float64's exponent range (~709): no offset keeps
              every reward finite and normal;
- collapse    distinct values of rb, or of min_d rho on a grid across its range, give the
              same float64 reward: exp underflows to 0 (or to equal subnormals) below some
              rho, or beta is too small to tell rewards near 1 apart.

`findings32` finds the same once the rewards are stored as float32 (a learner's buffers).
The rewards are computed by `runtime.step_rewards`, the code every plug-in runs; the warnings
are `stlc.errors.StlcWarning`s, and the normalisation they are about is
`stlc.compiler.normalize`.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from stlc.compiler import runtime
from stlc.compiler.normalize import EPS32, bounds_hint
from stlc.errors import Location, StlcWarning

#: ln of the largest float64: exp overflows to inf above it.
LOG_MAX = math.log(sys.float_info.max)
#: Smallest normal float64; a reward below it in magnitude has lost precision (or is 0).
TINY = sys.float_info.min
#: Grid points across the range of min_d rho on which rewards must stay distinct.
GRID = 4097
#: Beyond this |beta (x - c)|, every float64 reward is 0 or infinite: the grid stops there.
SATURATED = 800.0


@dataclass(frozen=True)
class RewardShape:
    """What fixes the float64 values of a step reward (fields of a `RewardHeader`)."""

    name: str
    problem: str
    outer: str
    beta: float
    low: float
    high: float
    offset: float
    normalization: str

    @property
    def what(self) -> str:
        return "rb" if self.problem == "1A" else "min_d rho"

    @property
    def prefix(self) -> str:
        return f"Problem {self.problem} reward of '{self.name}' (beta = {self.beta:g})"

    def rewards(self, x: np.ndarray) -> np.ndarray:
        args = (self.problem, self.outer, self.beta, self.low, self.high, self.offset)
        return runtime.step_rewards(np.asarray(x, dtype=np.float64), *args)

    def reward_range(self) -> tuple[float, float]:
        args = (self.problem, self.outer, self.beta, self.low, self.high, self.offset)
        return runtime.reward_range(*args)

    def overflow_at(self) -> float:
        """The argument past which exp overflows: above it for F, below it for G."""
        sign = 1.0 if self.outer == "F" else -1.0
        return self.offset + sign * LOG_MAX / self.beta


def findings(
    shape: RewardShape,
    unranged: tuple[str, ...] = (),
    requested: str = "",
    location: Location | None = None,
) -> list[StlcWarning]:
    """Every way `shape`'s rewards degenerate; `unranged` names the signals without a declared
    range, `requested` the normalisation asked for ('auto' in `stlc check`), `location` where
    the formula is written."""
    if not (math.isfinite(shape.low) and math.isfinite(shape.high)):
        out = [_unbounded(shape, unranged, requested)]
    else:
        out = [f for f in (_infinite(shape), _range(shape), _collapse(shape)) if f is not None]
    for w in out:
        w.location = location
    return out


def _num(x: float) -> str:
    return f"{x:.4g}"


def _down(x: float) -> str:
    """x > 0 rounded down to 3 significant digits, so that a bound printed from it holds."""
    if not (x > TINY and math.isfinite(x)):
        return f"{x:.3g}"
    step = 10.0 ** (math.floor(math.log10(x)) - 2)
    return f"{math.floor(x / step) * step:.3g}"


def _unbounded(shape: RewardShape, unranged: tuple[str, ...], requested: str) -> StlcWarning:
    which = f"no range declared for {', '.join(unranged)}" if unranged else "unbounded ranges"
    consequences = []
    low, high = shape.reward_range()
    if math.isinf(low) or math.isinf(high):
        consequences.append(f"rewards can be infinite ({_overflow(shape)})")
    collapse = _collapse(shape)
    if collapse is not None:
        consequences.append(collapse.detail)
    message = (
        f"{shape.prefix}: rho of phi is unbounded ([{shape.low:g}, {shape.high:g}]; {which}): "
        + "; ".join(consequences or ["exp(beta * rho) is not normalised"])
    )
    if requested == "auto":
        message += "; `stlc compile` refuses it unless --normalize none asks for raw rewards"
    return StlcWarning(message, bounds_hint(unranged))


def _overflow(shape: RewardShape) -> str:
    """Where the reward is infinite: '+inf for min_d rho above 14.2', '+inf for rb = 1'."""
    if shape.problem == "1A":
        return f"{'+' if shape.outer == 'F' else '-'}inf for rb = {int(shape.outer == 'F')}"
    side, sign = ("above", "+inf") if shape.outer == "F" else ("below", "-inf")
    return f"{sign} for {shape.what} {side} {_num(shape.overflow_at())}"


def _infinite(shape: RewardShape) -> StlcWarning | None:
    low, high = shape.reward_range()
    if math.isfinite(low) and math.isfinite(high):
        return None
    return StlcWarning(
        f"{shape.prefix}: rewards can be infinite: exp overflows and the reward is "
        f"{_overflow(shape)} "
        f"(normalization {shape.normalization!r}, {shape.what} in "
        f"[{shape.low:g}, {shape.high:g}])",
        "use --normalize shift (or auto) to keep rewards in [-1, 1], or a smaller beta",
    )


def _range(shape: RewardShape) -> StlcWarning | None:
    width = shape.high - shape.low  # inf for bounds such as [-1e308, 1e308]
    if shape.beta * width <= LOG_MAX:
        return None
    half = shape.high / 2 - shape.low / 2  # finite where width overflowed
    fix = f"use beta <= {_down((LOG_MAX / 2) / half)}"
    product, width_text = f"{shape.beta * width:.4g}", f"{width:g}"
    if math.isinf(width):
        product = width_text = f"more than {sys.float_info.max:.4g}"
    if shape.problem == "2A":
        fix = f"declare tighter signal ranges, pass tighter --rho-bounds LOW HIGH, or {fix}"
    return StlcWarning(
        f"{shape.prefix}: beta x (high - low) = {shape.beta:g} x {width_text} = "
        f"{product} exceeds float64's exponent range (about {LOG_MAX:.2f}): "
        f"no normalisation keeps every reward of {shape.what} in [{shape.low:g}, "
        f"{shape.high:g}] finite and nonzero",
        fix,
    )


def _grid(shape: RewardShape) -> np.ndarray:
    """Values of the argument that must get distinct rewards: rb in {low, high} (1A), else a
    grid across [low, high], cut where every reward is already 0 or infinite."""
    if shape.problem == "1A" or shape.low == shape.high:
        return np.array([shape.low, shape.high])
    reach = SATURATED / shape.beta
    a = min(max(shape.low, shape.offset - reach), shape.offset + reach)
    b = max(min(shape.high, shape.offset + reach), shape.offset - reach)
    if a >= b:  # the whole range is saturated: two points of it show it
        a, b = max(shape.low, b - 1.0), min(shape.high, a + 1.0)
    return np.linspace(a, b, GRID)


def _collapse(shape: RewardShape) -> StlcWarning | None:
    xs = _grid(shape)
    r = shape.rewards(xs)
    same = (r[:-1] == r[1:]) & np.isfinite(r[:-1]) & (xs[:-1] != xs[1:])
    if not same.any():
        return None
    hits = np.flatnonzero(same)
    first, last = int(hits[0]), int(hits[-1]) + 1
    whole = first == 0 and last == xs.size - 1
    if whole:
        where, k = f"over the whole range [{shape.low:g}, {shape.high:g}]", int(hits[-1])
    elif first == 0:
        where, k = f"at and below {shape.what} = {_num(xs[last])}", int(hits[-1])
    elif last == xs.size - 1:
        where, k = f"at and above {shape.what} = {_num(xs[first])}", int(hits[0])
    else:
        where, k = f"in [{_num(xs[first])}, {_num(xs[last])}]", int(hits[0])
    example = f"{shape.what} = {xs[k]:.6g} and {xs[k + 1]:.6g} both give {r[k]:.6g}"
    if abs(r[k]) < TINY:
        fix = "declare tighter signal ranges, pass --rho-bounds LOW HIGH, or use a smaller beta"
        if shape.problem == "1A" or shape.normalization == "none":
            fix = "use --normalize shift (or auto), or a smaller beta"
        cause = f"exp underflows there (below {TINY:.3g})"
    else:
        fix, cause = "use a larger beta", f"beta = {shape.beta:g} is too small to tell them apart"
    detail = f"distinct values of {shape.what} map to the same float64 reward {where}"
    found = StlcWarning(f"{shape.prefix}: {detail}: {example}; {cause}", fix)
    found.detail = detail
    return found


# ---- float32: where the consumer stores rewards in float32 (SB3's buffers, the gym wrapper)

#: float32's smallest normal number.
TINY32 = float(np.finfo(np.float32).tiny)


def findings32(shape: RewardShape, steps: int = 1) -> list[StlcWarning]:
    """Every way `shape`'s rewards degenerate once stored as float32 (a learner's buffers):
    rewards that overflow to inf, nonzero rewards that underflow to 0 or to a subnormal,
    distinct float64 rewards of the grid (see `_grid`) that become one float32, and rewards
    too small to change a float32 return of `steps` of the largest ones (below eps32 * steps
    times the largest magnitude). Empty for unbounded shapes: `findings` already reports
    those."""
    if not (math.isfinite(shape.low) and math.isfinite(shape.high)):
        return []
    xs = _grid(shape)
    r64 = shape.rewards(xs)
    with np.errstate(over="ignore", under="ignore"):
        r32 = r64.astype(np.float32)
    out = []
    over = np.isfinite(r64) & ~np.isfinite(r32)
    if over.any():
        k = int(np.argmax(over))
        out.append(f"{shape.what} = {xs[k]:.6g} gives {r64[k]:.6g}, which is inf in float32")
    tiny = (r64 != 0) & (np.abs(r32) < TINY32)
    if tiny.any():
        k = int(np.argmax(tiny))
        out.append(
            f"{shape.what} = {xs[k]:.6g} gives {r64[k]:.6g}, below float32's smallest normal "
            f"{TINY32:.3g} (stored as {float(r32[k]):.3g})"
        )
    same = (r32[:-1] == r32[1:]) & (r64[:-1] != r64[1:]) & np.isfinite(r32[:-1])
    if same.any() and not tiny.any():
        k = int(np.argmax(same))
        out.append(
            f"{shape.what} = {xs[k]:.6g} and {xs[k + 1]:.6g} give distinct float64 rewards "
            f"but the same float32 reward {float(r32[k]):.6g}"
        )
    top = float(np.max(np.abs(r64)))
    lost = (np.abs(r64) < EPS32 * max(steps, 1) * top) & (np.abs(r32) >= TINY32)
    if lost.any() and not tiny.any():
        k = int(np.argmax(lost))
        out.append(
            f"{shape.what} = {xs[k]:.6g} gives {r64[k]:.3g}, too small to change a float32 "
            f"return of {steps} rewards of up to {top:.3g} (below {EPS32:.3g} x {steps} x "
            f"{top:.3g})"
        )
    if not out:
        return []
    fix = "use beta='auto'"
    if shape.normalization == "none":
        fix = "use normalize='shift' and beta='auto'"
    message = f"{shape.prefix}: rewards degenerate in float32 (a learner's buffers): "
    return [StlcWarning(message + "; ".join(out), fix)]
