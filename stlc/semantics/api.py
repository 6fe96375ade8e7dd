"""The public semantics: rho, satisfaction, theta-/theta+ and rho_delta of a formula on a trace.

Formulas are given as text, AST or a checked `SpecFormula`; traces in any form `as_trace`
takes: a mapping from signal name to samples, a data frame, a structured array, or a 2-D array
with `signals=[names]`. A batch of traces is a mapping of (N, T) arrays (or with more leading
axes; time is last) or an (N, T, d) array with `signals=`: `robustness`, `satisfied`,
`temporal_robustness` and `delayed_robustness` then give an (N,) array and the `_signal` forms
an (N, T) one; a single trace gives Python scalars. Only the signals a formula reads are
converted and checked, and the value at one instant evaluates only the samples it reads.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any, TypeAlias

import numpy as np
from numpy.typing import NDArray

from stlc._arrays import Array
from stlc.errors import StlcError, TraceError, require, require_int
from stlc.limits import check_memory
from stlc.semantics import kernels as K
from stlc.semantics.forms import shown
from stlc.semantics.robustness import rho_signal, sat_signal
from stlc.semantics.temporal import chi, theta_before, theta_from_chi
from stlc.semantics.trace import TraceLike, as_trace, trace_length
from stlc.spec import SpecFormula, check_delta, check_formula, loads_spec
from stlc.syntax import ast as A
from stlc.syntax.horizon import has_past, hrz, past_depth, settle
from stlc.syntax.printer import short_text
from stlc.syntax.transform import rebuild

FormulaLike: TypeAlias = "str | A.Formula | SpecFormula"
Names: TypeAlias = "Sequence[str] | None"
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
        return check_formula(formula)  # its nesting and its size as a tree, linear in its nodes
    if isinstance(formula, str):
        return _parse_cached(formula)
    raise StlcError(f"expected a formula (text, AST or SpecFormula), got {type(formula).__name__}")


def formula_hrz(formula: FormulaLike) -> int:
    """hrz of a formula given as text, AST or SpecFormula (samples it reads per instant)."""
    return hrz(as_formula(formula))


def _columns(
    phi: A.Formula, trace: TraceLike, signals: Names = None, batched: bool = True
) -> dict[str, Array]:
    """The columns `phi` reads (a formula over constants gets one, for the trace's length)."""
    atoms, variables = A.names(phi)
    return as_trace(trace, batched, signals=signals, needed=sorted(atoms | variables))


def _check_time(phi: A.Formula, n: int, t: int) -> int:
    index = "an integer sample index"
    t = int(require(t, (int, np.integer), "the time t", TraceError, index, show=True))
    h = hrz(phi)
    if not 0 <= t < n:
        raise TraceError(f"time t = {shown(t)} is outside the trace (samples 0..{n - 1})")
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


def _pad_back_hold(cols: Mapping[str, Array], count: int) -> dict[str, Array]:
    """Append `count` copies of the last sample."""
    if count == 0:
        return dict(cols)
    return {
        n: np.concatenate([x, np.repeat(x[..., -1:], count, axis=-1)], axis=-1)
        for n, x in cols.items()
    }


def _pad_back_zeros(cols: Mapping[str, Array], count: int) -> dict[str, Array]:
    return {
        n: np.concatenate([x, np.zeros((*x.shape[:-1], count))], axis=-1) for n, x in cols.items()
    }


# ---------------------------------------------------------------- rho and satisfaction


def _prepared(
    formula: FormulaLike, trace: TraceLike, t: int, signals: Names, batched: bool = True
) -> tuple[A.Formula, dict[str, Array], int]:
    phi = as_formula(formula)
    cols = _columns(phi, trace, signals, batched)
    return phi, cols, _check_time(phi, trace_length(cols), t)


def robustness_signal(formula: FormulaLike, trace: TraceLike, *, signals: Names = None) -> Array:
    """rho at every sample; windows past the end hold the last sample (Remark 1)."""
    phi, cols, _ = _prepared(formula, trace, 0, signals)
    return rho_signal(phi, cols)


def _is_batch(trace: TraceLike, signals: Names) -> bool:
    """A mapping of arrays, or an array with signals=, may hold a batch: (N, T) per signal, or
    (N, T, d) with signals= (a data frame holds one trace)."""
    return isinstance(trace, Mapping) or (isinstance(trace, np.ndarray) and signals is not None)


def _window(
    phi: A.Formula, cols: Mapping[str, Array], t: int, before: int = 0
) -> tuple[dict[str, Array], int]:
    """The samples the value at t reads, [t - before - past depth, t + hrz), and t's index in
    them: the value is the same on them (each end holds its sample only where the trace does)."""
    depth = past_depth(phi)
    start = 0 if depth is None else max(0, t - before - depth)
    stop = t + hrz(phi)
    return {k: v[..., start:stop] for k, v in cols.items()}, t - start


def _value(x: NDArray[Any]) -> Any:
    """A single trace's value as a Python scalar, a batch's as an array."""
    return x.item() if x.ndim == 0 else x


def robustness_batch(
    formula: FormulaLike, trace: TraceLike, t: int = 0, *, signals: Names = None
) -> Array:
    """rho at t of every trace of a batch: shape (N,) for (N, T) arrays."""
    phi, cols, t = _prepared(formula, trace, t, signals)
    window, at = _window(phi, cols, t)
    return rho_signal(phi, window)[..., at]


def robustness(
    formula: FormulaLike, trace: TraceLike, t: int = 0, *, signals: Names = None
) -> float | Array:
    """Spatial robustness rho(formula, trace, t); `signals` names a 2-D array's columns.

    A batch of traces, a mapping of (N, T) arrays or an (N, T, d) array with `signals`, gives
    an (N,) array. Only the samples the value at t reads are evaluated (hrz after t, the past
    depth before it)."""
    phi, cols, t = _prepared(formula, trace, t, signals, _is_batch(trace, signals))
    window, at = _window(phi, cols, t)
    return _value(rho_signal(phi, window)[..., at])


def satisfied_batch(
    formula: FormulaLike, trace: TraceLike, t: int = 0, *, signals: Names = None
) -> NDArray[np.bool_]:
    """Boolean satisfaction at t of every trace of a batch: shape (N,) for (N, T) arrays."""
    phi, cols, t = _prepared(formula, trace, t, signals)
    window, at = _window(phi, cols, t)
    return sat_signal(phi, window)[..., at]


def satisfied(
    formula: FormulaLike, trace: TraceLike, t: int = 0, *, signals: Names = None
) -> bool | NDArray[np.bool_]:
    """Boolean satisfaction (qualitative semantics; agrees with rho > 0 wherever rho != 0); an
    (N,) array for a batch, as `robustness`."""
    phi, cols, t = _prepared(formula, trace, t, signals, _is_batch(trace, signals))
    window, at = _window(phi, cols, t)
    return _value(sat_signal(phi, window)[..., at])


def satisfied_signal(
    formula: FormulaLike, trace: TraceLike, *, signals: Names = None
) -> NDArray[np.bool_]:
    """Boolean satisfaction at every sample (hold padding past the end)."""
    phi, cols, _ = _prepared(formula, trace, 0, signals)
    return sat_signal(phi, cols)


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
    # after the end chi is constant from n - 1 + settle on (hold: with past-time operators a
    # formula still reads real samples there), or from n + hrz - 1 + settle (zero padding)
    n, after = trace_length(cols), settle(phi)
    rows = int(np.prod(next(iter(cols.values())).shape[:-1]))
    check_memory(
        f"theta+ of '{short_text(phi)}', whose past-time bounds need the trace held for "
        f"{after} samples past its end,",
        8.0 * rows * (n + after + pad) * (len(cols) + 3),
        "use smaller past-time bounds, or theta- (side='left')",
    )
    if not first_change:
        ext = _pad_back_hold(cols, after)
        return theta_from_chi(chi(sat_signal(phi, ext)), "right", False)[..., :n]
    # zero padding before the trace too: one zero in front, which past-time operators hold
    front = 1 if has_past(phi) else 0
    ext = _pad_front(_pad_back_zeros(cols, pad + after), front, zero=True)
    return theta_from_chi(chi(sat_signal(phi, ext)), "right", True)[..., front : front + n]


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

    tree = rebuild(phi, leaf)
    front = settle(phi) + 1 if side == "right" and has_past(phi) else 0
    if front:  # past-time operators read leaves before the trace, where theta+ is not held
        unbounded, first = past_depth(phi) is None, {k: v[..., :1] for k, v in ext.items()}
        for node, name in names.items():  # chi at the first sample: a theta of 0 has no sign
            sign = chi(sat_signal(node, first))
            leaves[name] = theta_before(leaves[name], sign, front, unbounded)
    base = next(iter(ext.values())).shape
    shape = (*base[:-1], base[-1] + front)
    return rho_signal(tree, leaves, shape)[..., front : front + n]


def _check_theta_options(side: str, variant: str, max_shift: int | None) -> None:
    if side not in SIDES:
        raise StlcError(f"side must be 'left' or 'right', got {side!r}")
    if variant not in VARIANTS:
        raise StlcError(f"variant must be one of {', '.join(VARIANTS)}, got {variant!r}")
    if max_shift is not None:
        require_int(max_shift, "max_shift")


def _cap(theta: Array, max_shift: int | None) -> Array:
    if max_shift is None:
        return theta
    capped: Array = np.sign(theta) * np.minimum(np.abs(theta), max_shift) + 0.0
    return capped


def _theta(
    formula: FormulaLike,
    trace: TraceLike,
    t: int,
    side: str = "left",
    max_shift: int | None = None,
    variant: str = "definition2",
    signals: Names = None,
    batched: bool = True,
) -> tuple[Array, int]:
    _check_theta_options(side, variant, max_shift)
    phi, cols, t = _prepared(formula, trace, t, signals, batched)
    if variant == "synchronous":
        return _cap(_synchronous_signal(phi, cols, side), max_shift), t
    return _cap(_theta_signal(phi, cols, side, variant == "first_change"), max_shift), t


def temporal_robustness_signal(
    formula: FormulaLike,
    trace: TraceLike,
    side: str = "left",
    max_shift: int | None = None,
    variant: str = "definition2",
    *,
    signals: Names = None,
) -> Array:
    """theta- (or theta+) at every sample, in one linear-time pass over the trace."""
    return _theta(formula, trace, 0, side, max_shift, variant, signals)[0]


def temporal_robustness_batch(
    formula: FormulaLike, trace: TraceLike, t: int = 0, **options: Any
) -> Array:
    """theta at t of traces with leading batch axes; options as temporal_robustness's."""
    signal, t = _theta(formula, trace, t, **options)
    return signal[..., t]


def temporal_robustness(
    formula: FormulaLike,
    trace: TraceLike,
    t: int = 0,
    side: str = "left",
    max_shift: int | None = None,
    variant: str = "definition2",
    *,
    signals: Names = None,
) -> float | Array:
    """theta- (side="left") or theta+ (side="right") of Definition 2; +-inf when unbounded; an
    (N,) array for a batch of traces, as `robustness`.

    `max_shift` caps |theta|. `variant="first_change"` is the Table I variant of the authors'
    code (first shift that changes the verdict, zero padding), for comparison only.
    `variant="synchronous"` is the recursive time robustness of Rodionova et al. (each
    predicate's own theta, combined by the robustness recursion): a different quantity.
    """
    batched = _is_batch(trace, signals)
    signal, t = _theta(formula, trace, t, side, max_shift, variant, signals, batched)
    return _value(signal[..., t])


# ---------------------------------------------------------------- delayed robustness


def _delayed(phi: A.Formula, cols: Mapping[str, Array], delta: int) -> Array:
    """rho of the trace with `delta` copies of its first sample prepended: its entry t + delta - d
    is rho at t of the trace delayed by d (hold padding before the start)."""
    return rho_signal(phi, _pad_front(cols, delta, zero=False))


def _enough(delta: int, last: int, h: int) -> int:
    """The largest delay that can change rho_delta at times 0..`last`. Under a delay of
    d >= t + h - 1, the window at t reads only the held first sample, so every larger delay
    gives the same value, and min(delta, last + h - 1) gives the same rho_delta as delta. The
    padding therefore grows with the trace, not with delta."""
    return min(delta, max(last + h - 1, 0))


def _delayed_at(
    formula: FormulaLike, trace: TraceLike, delta: int, t: int, signals: Names, batched: bool
) -> Array:
    delta = check_delta(delta)
    phi, cols, t = _prepared(formula, trace, t, signals, batched)
    delta = _enough(delta, t, hrz(phi))
    window, at = _window(phi, cols, t, before=delta)
    out: Array = np.min(_delayed(phi, window, delta)[..., at : at + delta + 1], axis=-1)
    return out


def delayed_robustness_batch(
    formula: FormulaLike, trace: TraceLike, delta: int, t: int = 0, *, signals: Names = None
) -> Array:
    """rho_delta at t of every trace of a batch: shape (N,) for (N, T) arrays."""
    return _delayed_at(formula, trace, delta, t, signals, True)


def delayed_robustness(
    formula: FormulaLike, trace: TraceLike, delta: int, t: int = 0, *, signals: Names = None
) -> float | Array:
    """rho_delta: the minimum of rho over the trace delayed by d = 0..delta (hold padding); an
    (N,) array for a batch of traces, as `robustness`."""
    value = _delayed_at(formula, trace, delta, t, signals, _is_batch(trace, signals))
    return _value(value)


def delayed_robustness_signal(
    formula: FormulaLike, trace: TraceLike, delta: int, *, signals: Names = None
) -> Array:
    """rho_delta at every sample, in one pass: entry t equals `delayed_robustness(formula,
    trace, delta, t)`, and past the last t that function accepts (t + hrz > n) the windows hold
    the last sample, as `robustness_signal`'s do. Cost: one rho pass over n + delta samples and
    a sliding minimum, whatever delta."""
    delta = check_delta(delta)
    phi, cols, _ = _prepared(formula, trace, 0, signals)
    n = trace_length(cols)
    delta = _enough(delta, n - 1, hrz(phi))
    return K.window_min(_delayed(phi, cols, delta), 0, delta + 1)[..., :n]
