"""Vectorised O(n) kernels over the last axis of numpy arrays; this module owns end-of-trace.

End of trace: a sample past the end holds the last value (the paper's Remark 1). Holding the
last *signal* value is the same as holding the last value of every robustness signal, because
the robustness of any bounded future formula at t >= n-1 reads only the last sample; so every
kernel pads its input by repeating the last entry. The past-time kernels (once, historically,
since) mirror them: they hold the *first* entry before the start. Where a formula mixes past and
future operators, the callers first extend the signals by held samples at both ends
(stlc.syntax.horizon.settle), so that both paddings are exact.

This module imports nothing but numpy: `stlc compile` embeds its source in reward plug-ins.
"""

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Pair = tuple[Array, Array]


def hold_shift(x: Array, k: int) -> Array:
    """y[..., t] = x[..., t + k] for k >= 0, holding the last entry past the end."""
    if k == 0:
        return x
    n = x.shape[-1]
    if k >= n:
        return np.repeat(x[..., -1:], n, axis=-1)
    tail = np.repeat(x[..., -1:], k, axis=-1)
    return np.concatenate([x[..., k:], tail], axis=-1)


def _scan(z: Array, ufunc: np.ufunc, reverse: bool) -> Array:
    """Inclusive scan along the last axis with one vectorised binary ufunc call per column,
    across all rows at once: SIMD-friendly, unlike ufunc.accumulate along short rows."""
    out = np.empty_like(z)
    cols = range(z.shape[-1] - 1, -1, -1) if reverse else range(z.shape[-1])
    prev = -1
    for k in cols:
        if prev < 0:
            out[..., k] = z[..., k]
        else:
            ufunc(out[..., prev], z[..., k], out=out[..., k])
        prev = k
    return out


def _running(x: Array, w: int, ufunc: np.ufunc) -> Array:
    """y[..., t] = ufunc.reduce(x[..., t : t + w]) with hold padding (van Herk / Gil-Werman).

    The padded signal is cut into blocks of w samples; a window meets at most two blocks, so
    y is ufunc(suffix scan of its first block, prefix scan of its second): O(n) whatever w.
    The scans run column by column across all blocks of all batch rows (w vectorised steps)
    while blocks are many and short, and with ufunc.accumulate along the rows once rows are
    longer than they are many or at least 64 samples long (measured faster there): at most
    ~sqrt(n) Python-level steps either way.
    """
    n = x.shape[-1]
    w = min(w, max(n, 1))  # a window past the end holds x[n - 1]: as wide as the trace
    if w == 1:
        return x
    batch = x.shape[:-1]
    blocks = -(-(n + w - 1) // w)
    pad = blocks * w - n
    z = np.concatenate([x, np.repeat(x[..., -1:], pad, axis=-1)], axis=-1)
    z = z.reshape(*batch, blocks, w)
    rows = blocks * int(np.prod(batch))
    if w > rows or w >= 64:
        prefix = ufunc.accumulate(z, axis=-1)
        suffix = ufunc.accumulate(z[..., ::-1], axis=-1)[..., ::-1]
    else:
        prefix, suffix = _scan(z, ufunc, False), _scan(z, ufunc, True)
    prefix = prefix.reshape(*batch, blocks * w)
    suffix = suffix.reshape(*batch, blocks * w)
    out: Array = ufunc(suffix[..., :n], prefix[..., w - 1 : w - 1 + n])
    return out


def window_max(x: Array, a: int, b: int) -> Array:
    """y[..., t] = max of x over [t + a, t + b), hold padding; cost independent of b - a."""
    return _running(hold_shift(x, a), b - a, np.maximum)


def window_min(x: Array, a: int, b: int) -> Array:
    """y[..., t] = min of x over [t + a, t + b), hold padding; cost independent of b - a."""
    return _running(hold_shift(x, a), b - a, np.minimum)


def _until_join(first: Pair, second: Pair, w1: int) -> Pair:
    """Concatenate two until windows: `first` covers [s, s + w1), `second` the ones after."""
    u1, m1 = first
    u2, m2 = second
    u = np.maximum(u1, np.minimum(m1, hold_shift(u2, w1)))
    m = np.minimum(m1, hold_shift(m2, w1))
    return u, m


def until(left: Array, right: Array, a: int, b: int) -> Array:
    """rho of `left U[a,b) right`, the paper's strict until.

    At t: max over t' in [t + a, t + b) of min(right(t'), min of left over [t, t')). It equals
    min(G[0,a) left, U0(t + a)) with U0 the same until over [s, s + b - a) started at s; U0 is
    built by doubling, joining windows of 1, 2, 4, ... samples: O(n log(b - a)).
    """
    w = b - a
    power = (right, left)
    acc: Pair | None = None
    acc_w = 0
    size = 1
    while w:
        if w & 1:
            acc = power if acc is None else _until_join(acc, power, acc_w)
            acc_w += size
        w >>= 1
        if w:
            power = _until_join(power, power, size)
            size *= 2
    if acc is None:
        raise ValueError(f"until needs a < b, got [{a},{b})")
    u = hold_shift(acc[0], a)
    if a == 0:
        return u
    return np.minimum(window_min(left, 0, a), u)


# ---------------------------------------------------------------- past-time operators


def _reverse(x: Array) -> Array:
    return x[..., ::-1]


def once_window(x: Array, a: int, b: int) -> Array:
    """y[..., t] = max of x over [t - b + 1, t - a], holding the first entry before the start."""
    return _reverse(window_max(_reverse(x), a, b))


def historically_window(x: Array, a: int, b: int) -> Array:
    """y[..., t] = min of x over [t - b + 1, t - a], holding the first entry before the start."""
    return _reverse(window_min(_reverse(x), a, b))


def since(left: Array, right: Array, a: int, b: int) -> Array:
    """rho of `left S[a,b) right`, the mirror of `until`: at t, the max over t' in
    [t - b + 1, t - a] of min(right(t'), min of left over (t', t])."""
    return _reverse(until(_reverse(left), _reverse(right), a, b))


def once_all(x: Array) -> Array:
    """y[..., t] = max of x over [0, t] (the unbounded once)."""
    out: Array = np.maximum.accumulate(x, axis=-1)
    return out


def historically_all(x: Array) -> Array:
    """y[..., t] = min of x over [0, t] (the unbounded historically)."""
    out: Array = np.minimum.accumulate(x, axis=-1)
    return out


def since_all(left: Array, right: Array) -> Array:
    """rho of the unbounded `left S right`: `since` over a window as long as the trace."""
    return since(left, right, 0, left.shape[-1] + 1)


# ---------------------------------------------------------------- atoms and connectives

_HOLDS = {">": np.greater, ">=": np.greater_equal, "<": np.less, "<=": np.less_equal}


def atom(x: Array, boolean: bool) -> Array:
    """A bare atom: its value as robustness, or +-1 (value > 0) in the Boolean semantics."""
    return np.where(x > 0, 1.0, -1.0) if boolean else x


def compare(
    values: list[Array], ops: tuple[str, ...], boolean: bool, shape: tuple[int, ...]
) -> Array:
    """The chain v0 op0 v1 op1 v2 ...: min of its margins (lhs - rhs for >, rhs - lhs for <),
    or in the Boolean semantics +1 where every comparison holds; NaN where undefined: where a
    margin is NaN (0 / 0) or infinite (the values are finite but their arithmetic overflowed
    float64 or divided by zero; one check per array). The result has `shape` even when every
    value is a constant."""
    margins = []
    for op, lhs, rhs in zip(ops, values, values[1:], strict=False):
        with np.errstate(all="ignore"):
            margin = lhs - rhs if op in (">", ">=") else rhs - lhs
            if boolean:
                holds = np.where(_HOLDS[op](lhs, rhs), 1.0, -1.0)
                margin = np.where(np.isfinite(margin), holds, np.nan)
            elif not np.all(np.isfinite(margin)):
                margin = np.where(np.isinf(margin), np.nan, margin)
        margins.append(margin)
    out: Array = margins[0]
    for margin in margins[1:]:
        out = np.minimum(out, margin)
    if np.shape(out) != shape:
        out = np.broadcast_to(out, shape) + 0.0
    return out


def iff(x: Array, y: Array) -> Array:
    """rho(a <-> b) = max(min(a, b), min(-a, -b))."""
    return np.maximum(np.minimum(x, y), np.minimum(-x, -y))


def exp_reward(x: Array, outer: str, beta: float, offset: float) -> Array:
    """The paper's step reward exp(beta (x - offset)) for F, -exp(-beta (x - offset)) for G."""
    sign = 1.0 if outer == "F" else -1.0
    with np.errstate(over="ignore", invalid="ignore"):
        return sign * np.exp(sign * beta * (x - offset))
