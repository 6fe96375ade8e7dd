"""The public semantics: rho, satisfaction, theta-/theta+ and rho_delta of a formula on a trace.

Formulas are given as text, AST or a checked `SpecFormula`; traces as a mapping from signal
name to samples. Arrays may carry leading batch axes in the `*_batch` functions (time last).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, TypeAlias

import numpy as np
from numpy.typing import NDArray

from stlc.errors import StlcError, TraceError
from stlc.semantics.robustness import rho_signal, sat_signal
from stlc.semantics.temporal import chi, theta_from_chi
from stlc.semantics.trace import as_trace, require_signals, trace_length
from stlc.spec import SpecFormula, loads_spec
from stlc.syntax import ast as A
from stlc.syntax.horizon import hrz
from stlc.syntax.parser import MAX_DEPTH
from stlc.syntax.printer import short_text
from stlc.syntax.transform import rebuild

Array = NDArray[np.float64]
FormulaLike: TypeAlias = "str | A.Formula | SpecFormula"
SIDES = ("left", "right")
VARIANTS = ("definition2", "first_change", "synchronous")


@lru_cache(maxsize=256)
def _parse_cached(text: str) -> A.Formula:
    return loads_spec(text, "<formula>").select().expanded


def as_formula(formula: FormulaLike) -> A.Formula:
    """The formula to evaluate, with named predicates inlined."""
    if isinstance(formula, SpecFormula):
        return formula.expanded
    if isinstance(formula, A.FORMULA_TYPES):
        depth = A.size_and_depth(formula)[1]
        if depth > MAX_DEPTH:  # every recursive pass stays far below Python's stack limit
            raise StlcError(f"the formula is nested {depth} levels deep (the limit is {MAX_DEPTH})")
        return formula
    if isinstance(formula, str):
        return _parse_cached(formula)
    raise StlcError(f"expected a formula (text, AST or SpecFormula), got {type(formula).__name__}")


def formula_hrz(formula: FormulaLike) -> int:
    """hrz of a formula given as text, AST or SpecFormula (samples it reads per instant)."""
    return hrz(as_formula(formula))


def _columns(phi: A.Formula, trace: Mapping[str, Any]) -> dict[str, Array]:
    cols = as_trace(trace, batched=True)
    atoms, variables = A.names(phi)
    needed = sorted(atoms | variables)
    require_signals(cols, needed)
    if not needed:  # a formula over constants only still needs the trace's length
        first = next(iter(cols))
        return {first: cols[first]}
    return {name: cols[name] for name in needed}


def _check_time(phi: A.Formula, n: int, t: int) -> int:
    if isinstance(t, bool) or not isinstance(t, int | np.integer):
        raise TraceError(f"the time t must be an integer sample index, got {t!r}")
    t = int(t)
    h = hrz(phi)
    if not 0 <= t < n:
        raise TraceError(f"time t = {t} is outside the trace (samples 0..{n - 1})")
    if t + h > n:
        raise TraceError(
            f"the trace is too short: '{short_text(phi)}' reads hrz = {h} samples from t = {t}, "
            f"so it needs at least {t + h}, but the trace has {n}"
        )
    return t


def _pad_front(cols: Mapping[str, Array], count: int, zero: bool) -> dict[str, Array]:
    """Prepend `count` samples: copies of the first (hold) or zeros."""
    if count == 0:
        return dict(cols)
    out = {}
    for name, x in cols.items():
        head = np.zeros((*x.shape[:-1], count)) if zero else np.repeat(x[..., :1], count, axis=-1)
        out[name] = np.concatenate([head, x], axis=-1)
    return out


def _pad_back_zeros(cols: Mapping[str, Array], count: int) -> dict[str, Array]:
    return {
        n: np.concatenate([x, np.zeros((*x.shape[:-1], count))], axis=-1) for n, x in cols.items()
    }


# ---------------------------------------------------------------- rho and satisfaction


def robustness_signal(formula: FormulaLike, trace: Mapping[str, Any]) -> Array:
    """rho at every sample; windows past the end hold the last sample (Remark 1)."""
    phi = as_formula(formula)
    cols = _columns(phi, trace)
    _check_time(phi, trace_length(cols), 0)
    return rho_signal(phi, cols)


def robustness_batch(formula: FormulaLike, trace: Mapping[str, Any], t: int = 0) -> Array:
    phi = as_formula(formula)
    cols = _columns(phi, trace)
    t = _check_time(phi, trace_length(cols), t)
    return rho_signal(phi, cols)[..., t]


def robustness(formula: FormulaLike, trace: Mapping[str, Any], t: int = 0) -> float:
    """Spatial robustness rho(formula, trace, t)."""
    return float(robustness_batch(formula, as_trace(trace), t))


def satisfied_batch(
    formula: FormulaLike, trace: Mapping[str, Any], t: int = 0
) -> NDArray[np.bool_]:
    phi = as_formula(formula)
    cols = _columns(phi, trace)
    t = _check_time(phi, trace_length(cols), t)
    return sat_signal(phi, cols)[..., t]


def satisfied_signal(formula: FormulaLike, trace: Mapping[str, Any]) -> NDArray[np.bool_]:
    """Boolean satisfaction at every sample (hold padding past the end)."""
    phi = as_formula(formula)
    cols = _columns(phi, trace)
    _check_time(phi, trace_length(cols), 0)
    return sat_signal(phi, cols)


def satisfied(formula: FormulaLike, trace: Mapping[str, Any], t: int = 0) -> bool:
    """Boolean satisfaction (qualitative semantics; agrees with rho > 0 wherever rho != 0)."""
    return bool(satisfied_batch(formula, as_trace(trace), t))


# ---------------------------------------------------------------- temporal robustness


def _theta_signal(
    phi: A.Formula, cols: Mapping[str, Array], side: str, first_change: bool
) -> Array:
    """theta at every sample of the trace (time on the last axis)."""
    # chi is constant before t' = 1 - hrz (hold: every window reads only s_0) or before
    # t' = -hrz (zero padding: every window reads only zeros); prepend just that much.
    pad = hrz(phi) - (0 if first_change else 1)
    if side == "left":
        ext = _pad_front(cols, pad, zero=first_change)
        return theta_from_chi(chi(sat_signal(phi, ext)), "left", first_change)[..., pad:]
    n = trace_length(cols)
    ext = _pad_back_zeros(cols, pad) if first_change else dict(cols)
    return theta_from_chi(chi(sat_signal(phi, ext)), "right", first_change)[..., :n]


def _synchronous_signal(phi: A.Formula, cols: Mapping[str, Array], side: str) -> Array:
    """The recursive (synchronous) time robustness of Rodionova et al.: every atomic
    predicate is replaced by its own Definition 2 value (the run length of its chi), then the
    spatial recursion (not, min, max, windowed max/min, until) combines them. It differs from
    Definition 2 applied to the whole formula, which shifts the formula's verdict as one."""
    n = trace_length(cols)
    extra = hrz(phi) - 1  # evaluate on the trace extended by holding its last sample
    hold = {k: np.repeat(v[..., -1:], extra, axis=-1) for k, v in cols.items()}
    ext = {k: np.concatenate([v, hold[k]], axis=-1) for k, v in cols.items()}
    leaves: dict[str, Array] = {}
    names: dict[A.Formula, str] = {}

    def leaf(node: A.Formula) -> A.Formula | None:
        if not isinstance(node, A.Compare | A.Atom):
            return None
        if node not in names:
            names[node] = f" leaf{len(names)}"  # a space: never a user's signal name
            leaves[names[node]] = _theta_signal(node, ext, side, False)
        return A.Atom(names[node])

    shape = next(iter(ext.values())).shape
    return rho_signal(rebuild(phi, leaf), leaves, shape)[..., :n]


def _check_theta_options(side: str, variant: str, max_shift: int | None) -> None:
    if side not in SIDES:
        raise StlcError(f"side must be 'left' or 'right', got {side!r}")
    if variant not in VARIANTS:
        raise StlcError(f"variant must be one of {', '.join(VARIANTS)}, got {variant!r}")
    if max_shift is not None and (
        isinstance(max_shift, bool) or not isinstance(max_shift, int) or max_shift < 0
    ):
        raise StlcError(f"max_shift must be None or an integer >= 0, got {max_shift!r}")


def _cap(theta: Array, max_shift: int | None) -> Array:
    if max_shift is None:
        return theta
    capped: Array = np.sign(theta) * np.minimum(np.abs(theta), max_shift) + 0.0
    return capped


def _theta(
    formula: FormulaLike,
    trace: Mapping[str, Any],
    t: int,
    side: str = "left",
    max_shift: int | None = None,
    variant: str = "definition2",
) -> tuple[Array, int]:
    _check_theta_options(side, variant, max_shift)
    phi = as_formula(formula)
    cols = _columns(phi, trace)
    t = _check_time(phi, trace_length(cols), t)
    if variant == "synchronous":
        return _cap(_synchronous_signal(phi, cols, side), max_shift), t
    return _cap(_theta_signal(phi, cols, side, variant == "first_change"), max_shift), t


def temporal_robustness_signal(
    formula: FormulaLike,
    trace: Mapping[str, Any],
    side: str = "left",
    max_shift: int | None = None,
    variant: str = "definition2",
) -> Array:
    """theta- (or theta+) at every sample, in one linear-time pass over the trace."""
    return _theta(formula, trace, 0, side, max_shift, variant)[0]


def temporal_robustness_batch(
    formula: FormulaLike, trace: Mapping[str, Any], t: int = 0, **options: Any
) -> Array:
    """theta at t of traces with leading batch axes; options as temporal_robustness's."""
    signal, t = _theta(formula, trace, t, **options)
    return signal[..., t]


def temporal_robustness(
    formula: FormulaLike,
    trace: Mapping[str, Any],
    t: int = 0,
    side: str = "left",
    max_shift: int | None = None,
    variant: str = "definition2",
) -> float:
    """theta- (side="left") or theta+ (side="right") of Definition 2; +-inf when unbounded.

    `max_shift` caps |theta|. `variant="first_change"` is the Table I variant of the authors'
    code (first shift that changes the verdict, zero padding), for comparison only.
    `variant="synchronous"` is the recursive time robustness of Rodionova et al. (each
    predicate's own theta, combined by the robustness recursion): a different quantity.
    """
    options = {"side": side, "max_shift": max_shift, "variant": variant}
    return float(temporal_robustness_batch(formula, as_trace(trace), t, **options))


# ---------------------------------------------------------------- delayed robustness


def delayed_robustness_batch(
    formula: FormulaLike, trace: Mapping[str, Any], delta: int, t: int = 0
) -> Array:
    if isinstance(delta, bool) or not isinstance(delta, int | np.integer) or delta < 0:
        raise StlcError(f"delta must be an integer >= 0, got {delta!r}")
    phi = as_formula(formula)
    cols = _columns(phi, trace)
    t = _check_time(phi, trace_length(cols), t)
    rho = rho_signal(phi, _pad_front(cols, int(delta), zero=False))
    return np.min(rho[..., t : t + int(delta) + 1], axis=-1)


def delayed_robustness(
    formula: FormulaLike, trace: Mapping[str, Any], delta: int, t: int = 0
) -> float:
    """rho_delta: the minimum of rho over the trace delayed by d = 0..delta (hold padding)."""
    return float(delayed_robustness_batch(formula, as_trace(trace), delta, t))


@dataclass(frozen=True)
class Measures:
    """Every measure of one formula at one instant, as `stlc monitor` reports them."""

    name: str
    t: int
    satisfied: bool
    robustness: float
    theta_left: float
    theta_right: float
    delayed_robustness: float | None


def measures(f: SpecFormula, trace: Mapping[str, Any], t: int, delta: int | None) -> Measures:
    """Satisfaction (the Boolean semantics), rho, theta- and theta+ (Definition 2) and, with
    `delta`, rho_delta of `f` on `trace` at time t."""
    return Measures(
        name=f.name,
        t=t,
        satisfied=satisfied(f, trace, t),
        robustness=robustness(f, trace, t),
        theta_left=temporal_robustness(f, trace, t),
        theta_right=temporal_robustness(f, trace, t, side="right"),
        delayed_robustness=None if delta is None else delayed_robustness(f, trace, delta, t),
    )
