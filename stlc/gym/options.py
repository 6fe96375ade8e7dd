"""The checked options of `TemporalRobustReward`, and the memory it will need.

Every option is validated before anything is built, with an error that shows the bad value;
`check_wrapper_memory` estimates what the wrapper allocates for a formula and delta (its
tau-window, the observation's bounds, the product state's M_0..M_delta and the offline
verdicts of an episode's label trace) and refuses it through `stlc.limits` before reset would
allocate it.
"""

from __future__ import annotations

import math

from stlc.compiler.reward import check_beta
from stlc.errors import ConfigError, StlcError, require_int
from stlc.limits import check_memory
from stlc.spec import SpecFormula
from stlc.syntax.structure import size_and_depth

PROBLEMS = ("1A", "2A", "rho", "rho-dense")
OBJECTIVES = ("auto", "step", "exact")
ENDS = ("terminated", "truncated")
SHAPINGS = ("none", "rho")


def short(value: object, width: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."


def choice(what: str, value: object, options: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in options:
        raise ConfigError(f"{what} must be one of {', '.join(options)}, got {value!r}")
    return value


def number(what: str, value: object, low: float, high: float, open_low: bool = False) -> float:
    """`value` as a float in [low, high] ((low, high] with `open_low`)."""
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if ok:
        v = float(value)  # type: ignore[arg-type]
        ok = math.isfinite(v) and (v > low if open_low else v >= low) and v <= high
    if not ok:
        interval = f"in {'(' if open_low else '['}{low:g}, {high:g}]"
        if math.isinf(high):
            interval = f"a finite number {'>' if open_low else '>='} {low:g}"
        raise ConfigError(f"{what} must be {interval}, got {short(value)}")
    return float(value)  # type: ignore[arg-type]


def delta_of(value: object) -> int:
    return require_int(value, "delta", 0, ConfigError, short(value))


def beta_of(value: object) -> float | str:
    try:
        check_beta(value)
    except StlcError as exc:
        raise ConfigError(exc.message) from None
    return value  # type: ignore[return-value]


def shaping_of(value: object, problem: str, objective: str) -> str:
    shaping = choice("shaping", value, SHAPINGS)
    if shaping == "rho" and not (problem in ("1A", "2A") and objective == "step"):
        raise ConfigError(
            "shaping='rho' shapes the step rewards of problem 1A or 2A (the exact objective "
            f"has its own shaping); got problem={problem!r}, objective={objective!r}"
        )
    return shaping


#: Float copies of a tau-window, per sample and signal, the wrapper and its reward hold at once
#: (the window, its shifted copy, the flat observation in float64 and float32, the bounds of
#: the observation space in float64 and float32) and of phi's nodes while a window is read.
WINDOW_COPIES = 8
#: Float arrays of delta + 1 entries the product state builds per step (M, the active mask,
#: the update, the clipped copy in the observation, its bounds).
DELAY_COPIES = 8


def check_wrapper_memory(f: SpecFormula, delta: int, observe: str) -> None:
    """Refuse a wrapper whose window, product state or episode verdicts would not fit."""
    nodes = size_and_depth(f.formula, arithmetic=True)[0]
    n = len(f.signals)
    fragment = f.require_fragment()
    samples = fragment.hrz_inner - 1 if observe == "product" else f.tau(delta)
    window = 8 * samples * (WINDOW_COPIES * n + nodes)
    delays = 8 * (delta + 1) * DELAY_COPIES if observe == "product" else 0
    verdicts = 8 * (f.hrz + delta) * (2 * n + 2 * nodes)  # one pass per node over T + delta
    check_memory(
        f"TemporalRobustReward with delta = {delta} (tau = {f.tau(delta)} samples)",
        window + delays + verdicts,
        "use a smaller delta, or a formula with a shorter horizon",
    )


def objective_of(value: object, problem: str, observe: str) -> str:
    """The objective paid: "auto" is "exact" for the product state with 1A/2A, else "step"."""
    objective = choice("objective", value, OBJECTIVES)
    exact_ok = observe == "product" and problem in ("1A", "2A")
    if objective == "auto":
        return "exact" if exact_ok else "step"
    if objective == "exact" and not exact_ok:
        raise ConfigError(
            "objective='exact' pays Problem 1 (problem='1A') or 2 (problem='2A') over the "
            f"product state; it needs observe='product' and problem 1A or 2A, got "
            f"observe={observe!r}, problem={problem!r}"
        )
    return objective


def horizon_of(horizon: object, last: int, observe: str) -> int:
    """The episode's steps: T = hrz(Phi) - 1 (`last`) unless given."""
    if horizon is None:
        return last
    horizon = require_int(horizon, "horizon", 1, ConfigError)
    if observe == "product" and horizon > last:
        raise ConfigError(
            f"observe='product' tracks the formula's {last + 1} samples, so horizon "
            f"must be <= hrz(Phi) - 1 = {last}, got {horizon}"
        )
    return horizon
