"""The reward's normalisation, in one place: the bounds of what it exponentiates, the offset c,
and beta="auto".

The step reward is exp(beta (x - c)) for F and -exp(-beta (x - c)) for G, with x = rb (1A) or
min_d rho clipped to its bounds [low, high] (2A). `normalise` fixes low, high and c for a
formula and a problem:

- the bounds are rb in [0, 1] (1A), or phi's rho from `rho_bounds=(low, high)` or from the
  signal ranges by interval arithmetic (`stlc.compiler.bounds`, 2A);
- 'shift' takes c = high for F and c = low for G: a positive factor e^(-beta c) on every step,
  which leaves the optimal policy unchanged and keeps every reward in [-1, 1];
- 'none' takes c = 0 (the paper's raw rewards); 'auto' is 'shift', and refused (never a silent
  'none') when a bound is infinite.

`auto_beta` picks the largest beta whose rewards are normal, finite float32 numbers that still
change a float32 return and (2A) whose satisfaction-boundary window pays at least 1/100 of the
largest reward. `compile_reward` and `stlc check` both normalise through here.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from stlc.compiler.bounds import Bounds, rho_bounds
from stlc.errors import ArgumentError, SpecError, StlcError, did_you_mean, require
from stlc.semantics.forms import fits_float64, is_number, shown
from stlc.spec import SpecFormula

NORMALIZATIONS = ("auto", "shift", "none")

BOUNDS_HINT = "declare signal ranges (signal NAME in [LOW, HIGH]) or pass --rho-bounds LOW HIGH"

#: ln of float32's smallest normal and largest finite number: a reward exp(u) is a normal,
#: finite float32 exactly when LOG_TINY32 <= u <= LOG_MAX32.
LOG_TINY32 = math.log(float(np.finfo(np.float32).tiny))
LOG_MAX32 = math.log(float(np.finfo(np.float32).max))
#: float32's machine epsilon: 1 + EPS32 is the next float32 after 1.
EPS32 = float(np.finfo(np.float32).eps)
#: ln 100: under beta="auto" a 2A window on the satisfaction boundary (min_d rho = 0) pays at
#: least 1/100 of the largest reward's magnitude (the worst window's for G, the best's for F).
LOG_BOUNDARY = math.log(100.0)


@dataclass(frozen=True)
class Normalised:
    """What the normalisation fixed: the bounds of the reward's argument, the normalisation
    used, the offset c, and the signals read without a declared range."""

    rho_low: float
    rho_high: float
    normalization: str
    offset: float
    unranged: tuple[str, ...] = ()


def normalise(
    f: SpecFormula,
    problem: str,
    requested: str,
    rho_bounds: Bounds | None = None,
    signal_ranges: Mapping[str, Bounds] | None = None,
    refuse: bool = True,
) -> Normalised:
    """The normalisation of `f`'s Problem `problem` reward. `signal_ranges` adds to the ranges
    the spec declares; `rho_bounds` (2A) gives phi's bounds directly. With `refuse` False,
    'auto' on unbounded rho gives the raw rewards ('none') instead of the error, as `stlc
    check` reports them."""
    if requested not in NORMALIZATIONS:
        raise StlcError(f"normalize must be one of {', '.join(NORMALIZATIONS)}, got {requested!r}")
    ranges = {**f.signal_ranges(), **check_bounds(signal_ranges or {}, "signal_ranges", f.signals)}
    unranged: tuple[str, ...] = ()
    if problem == "2A" and rho_bounds is not None:
        lo, hi = check_bounds({"rho_bounds": rho_bounds}, "rho_bounds")["rho_bounds"]
    else:
        lo, hi = argument_bounds(f, problem, ranges)
        unranged = tuple(s for s in f.signals if s not in ranges)
    finite = math.isfinite(lo) and math.isfinite(hi)
    if requested == "auto" and not finite and not refuse:
        requested = "none"
    norm = normalization_for(lo, hi, requested, f.name, unranged)
    outer = f.require_fragment().outer
    offset = (hi if outer == "F" else lo) if norm == "shift" else 0.0
    return Normalised(lo, hi, norm, offset, unranged)


def argument_bounds(f: SpecFormula, problem: str, ranges: Mapping[str, Bounds]) -> Bounds:
    """Bounds of what the reward exponentiates: rb in {0, 1} (1A) or min_d rho of phi (2A);
    bounds that come out undefined (inf - inf in the interval arithmetic) are an error at the
    formula."""
    if problem == "1A":
        return (0.0, 1.0)
    lo, hi = rho_bounds(f.require_fragment().inner_expanded, ranges)
    if math.isnan(lo) or math.isnan(hi):
        raise SpecError(
            f"the bounds of rho for '{f.name}' are undefined (inf - inf): the declared signal "
            "ranges are too large for its arithmetic",
            f.location,
            hint="declare tighter signal ranges, or give the bounds: --rho-bounds LOW HIGH",
        )
    return lo, hi


def normalization_for(
    lo: float, hi: float, requested: str, name: str = "", unranged: tuple[str, ...] = ()
) -> str:
    """The normalisation used: `auto` is `shift`, and refused (never a silent `none`) when a
    bound is infinite; `name` and `unranged` (signals without a range) go into that error."""
    finite = math.isfinite(lo) and math.isfinite(hi)
    if requested == "auto":
        if not finite:
            raise refusal(name, lo, hi, unranged)
        return "shift"
    if requested == "shift" and not finite:
        raise StlcError(
            f"normalize='shift' needs finite bounds of rho, got [{lo}, {hi}]",
            hint="declare signal ranges (signal NAME in [LOW, HIGH]) or pass rho_bounds=(lo, hi)",
        )
    return requested


def bounds_hint(unranged: tuple[str, ...] = ()) -> str:
    """What to do about unbounded rho, naming a signal without a range when there is one."""
    if not unranged:
        return BOUNDS_HINT
    return BOUNDS_HINT.replace("signal NAME in", f"signal {unranged[0]} in")


def refusal(name: str, low: float, high: float, unranged: tuple[str, ...]) -> StlcError:
    """The error for normalize='auto' on a 2A reward whose rho has no finite bounds."""
    if unranged:
        which, fix = f"no range declared for {', '.join(unranged)}", bounds_hint(unranged)
    else:  # every signal has a range: the bounds given are what is infinite
        which, fix = "the rho bounds given are not finite", "pass finite --rho-bounds LOW HIGH"
    return StlcError(
        f"cannot normalise the Problem 2A reward of '{name}': rho of phi is unbounded "
        f"([{low:g}, {high:g}]; {which}), so exp(beta * rho) can be infinite and a plug-in "
        "would return +-inf",
        hint=f"{fix} (rho_bounds=(low, high) in Python), or ask for the raw, possibly "
        "infinite rewards with --normalize none (normalize='none')",
    )


def check_bounds(
    bounds: Mapping[str, Any], what: str, names: tuple[str, ...] | None = None
) -> dict[str, Bounds]:
    """User-given (low, high) pairs as floats, each a pair of numbers with low <= high. With
    `names` (a formula's signals), each key must be one of them and the pairs finite, as a
    declared range is (`signal x in [lo, hi]`)."""
    require(bounds, Mapping, what, StlcError, "a mapping of names to (low, high)")
    out: dict[str, Bounds] = {}
    for name, pair in bounds.items():
        label = what if name == what else f"{what}: {name!r}"
        if names is not None:
            _check_name(name, what, names)
        try:
            if isinstance(pair, str) or any(isinstance(v, bool) or not is_number(v) for v in pair):
                raise TypeError
            lo, hi = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise StlcError(f"{label} needs (low, high) numbers, got {pair!r:.80}") from None
        except OverflowError:
            big = next(shown(v) for v in pair if not fits_float64(v))
            raise StlcError(f"{label} holds a number too large for float64: {big}") from None
        if math.isnan(lo) or math.isnan(hi):
            raise StlcError(f"{label} needs numbers, got NaN in [{lo}, {hi}]")
        if not lo <= hi:
            raise StlcError(f"{label} needs low <= high, got [{lo}, {hi}]")
        if names is not None and not (math.isfinite(lo) and math.isfinite(hi)):
            raise StlcError(
                f"{label} needs a finite range, got [{lo}, {hi}]",
                hint="leave an unbounded signal out; a signal without a range is unbounded",
            )
        out[str(name)] = (lo, hi)
    return out


def _check_name(name: object, what: str, names: tuple[str, ...]) -> None:
    if isinstance(name, str) and name in names:
        return
    known = ", ".join(names) or "none"
    if not isinstance(name, str):
        raise ArgumentError(
            f"{what} must map signal names (str) to (low, high), got the key "
            f"{type(name).__name__} {name!r} (the formula reads: {known})"
        )
    raise StlcError(
        f"{what}: the formula reads no signal {name!r} (it reads: {known})",
        hint=did_you_mean(name, names),
    )


# ---- beta="auto": where the consumer stores rewards in float32 (SB3's buffers, the gym wrapper)


def exponent_range(
    problem: str, outer: str, low: float, high: float, offset: float
) -> tuple[float, float]:
    """[umin, umax] of the exponent u = s (x - c) of the reward's magnitude exp(beta u), over
    x in [low, high] (x = rb in {0, 1} for 1A): s = 1 for F, -1 for G."""
    if problem == "1A":
        low, high = 0.0, 1.0
    sign = 1.0 if outer == "F" else -1.0
    ends = (sign * (low - offset), sign * (high - offset))
    return min(ends), max(ends)


def auto_beta(
    problem: str, outer: str, low: float, high: float, offset: float, steps: int = 1
) -> float:
    """The largest beta, rounded down to 3 significant digits, for which the step rewards over
    [low, high] stay finite, normal and distinct in float32 in a return of `steps` of them,
    and (2A) a window on the satisfaction boundary still counts:

        beta * umax <= ln(float32 max / steps)            the return stays finite
        beta * umin >= ln(float32 smallest normal)        no reward underflows
        beta * (umax - umin) <= ln(1 / (eps32 * steps))   the smallest reward still changes a
                                                          float32 sum of `steps` largest ones
        beta * (umax - u0) <= ln 100                      (2A, low < 0 < high) the reward at
                                                          min_d rho = 0 is >= 1/100 of the
                                                          largest magnitude

    for the exponent range [umin, umax] of `exponent_range` and u0 the exponent at x = 0
    (eps32 = 2^-23, float32's machine epsilon). Under the 'shift' normalisation that is
    beta = min((15.94 - ln steps) / (high - low), 4.61 / |c|), c = high (F) or low (G); 1A:
    (15.94 - ln steps). With a single value (low = high) every beta gives one reward: beta = 1."""
    if not (math.isfinite(low) and math.isfinite(high)):
        raise StlcError(
            f"beta='auto' needs finite bounds of {'rb' if problem == '1A' else 'min_d rho'}, "
            f"got [{low:g}, {high:g}]",
            hint=BOUNDS_HINT + ", or give a number for beta",
        )
    steps = max(int(steps), 1)
    umin, umax = exponent_range(problem, outer, low, high, offset)
    limits = [(LOG_MAX32 - math.log(steps)) / umax] if umax > 0 else []
    limits += [LOG_TINY32 / umin] if umin < 0 else []
    if umax > umin and EPS32 * steps < 1:
        limits.append(-math.log(EPS32 * steps) / 2 / (umax / 2 - umin / 2))  # no overflow
    if problem == "2A" and low < 0 < high:
        u0 = exponent_range(problem, outer, 0.0, 0.0, offset)[0]
        limits.append(LOG_BOUNDARY / (umax - u0))
    if not limits:
        return 1.0
    beta = min(min(limits), sys.float_info.max)  # a range so narrow no finite beta is too large
    if not beta > 0:  # x - c overflowed float64 (umin = -inf): every beta > 0 breaks a rule
        what = "rb" if problem == "1A" else "min_d rho"
        raise StlcError(
            f"beta='auto' finds no beta > 0 for {what} in [{low:g}, {high:g}]: the shifted "
            f"argument x - c (c = {offset:g}) overflows float64 on it",
            hint="give narrower bounds (--rho-bounds LOW HIGH), or give a number for beta",
        )
    step = 10.0 ** (math.floor(math.log10(beta)) - 2)
    return float(f"{math.floor(beta / step) * step:.3g}")
